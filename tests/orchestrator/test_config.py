"""Configuration errors: each gets a short message naming the file and the field."""

import subprocess
import sys
from pathlib import Path

import pytest

from orchestrator.config import ConfigError, load

ROOT = Path(__file__).resolve().parents[2]
EXP_A = ROOT / "configs" / "experiment_a.toml"


def write(tmp_path, text, name="run.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def exp_a_with(tmp_path, old, new):
    text = EXP_A.read_text()
    assert old in text
    return write(tmp_path, text.replace(old, new))


def test_shipped_configurations_are_valid_and_mode_merged():
    for mode in ("ac", "mpc_ac", "mpc_neso_ac", "empc_neso_ac"):
        load(ROOT / "configs" / "experiment_b.toml", mode=mode)
    cfg = load(EXP_A)
    assert cfg.sim["mode"] == "mpc_neso_ac"
    assert set(cfg.data["components"]) == {"plant", "reference", "observer", "mpc",
                                           "contact_qp", "admittance"}


@pytest.mark.parametrize("old, new, match", [
    ("stop_time = 12.0", "stop_time = 12.0 x", "TOML syntax error"),
    ("[scenario]", "[scenery]", r"unknown section \[scenery\]"),
    ("seed = 1", "seed = 1\nspeed = 2", r"\[simulation\]: unknown key 'speed'"),
    ("stop_time = 12.0", "stop_time = -1.0", r"stop_time: expected a positive time"),
    ("base_step = 0.001", "base_step = 0.0", r"base_step: expected a positive time"),
    ("stop_time = 12.0", "stop_time = 12.0005", "not a whole multiple of the base step"),
    ('mode = "mpc_neso_ac"', 'mode = "pid"', "mode 'pid' is not one of"),
    ("rate = 100.0", "rate = 95.0", r"\[record\] rate"),
    ("rate = 100.0", 'signals = ["plant.nothing"]', "plant has no output 'nothing'"),
])
def test_bad_fields_are_named(tmp_path, old, new, match):
    with pytest.raises(ConfigError, match=match) as e:
        load(exp_a_with(tmp_path, old, new))
    assert "run.toml" in str(e.value) and len(str(e.value).splitlines()) <= 3


MINI = """
[simulation]
stop_time = 1.0
base_step = 0.001
[components.plant]
kind = "plant"
period = 0.001
[components.admittance]
kind = "admittance"
period = 0.001
"""


def mini(tmp_path, extra=""):
    return write(tmp_path, MINI + extra)


def test_unknown_component_kind(tmp_path):
    with pytest.raises(ConfigError, match="kind: 'pid' is not one of"):
        load(write(tmp_path, MINI + '[components.x]\nkind = "pid"\nperiod = 0.001\n'))


def test_period_not_a_multiple_of_the_base_step(tmp_path):
    text = MINI.replace("period = 0.001\n[components.admittance]",
                        "period = 0.0015\n[components.admittance]")
    with pytest.raises(ConfigError, match=r"\[components.plant\] period: 0.0015 s"):
        load(write(tmp_path, text))


def test_unknown_signal_in_a_connection(tmp_path):
    with pytest.raises(ConfigError, match="plant has no output 'nope'"):
        load(mini(tmp_path, '[[connections]]\nfrom = "plant.nope"\nto = "admittance.q_l"\n'))


def test_size_mismatch_on_a_connection(tmp_path):
    with pytest.raises(ConfigError, match="size mismatch"):
        load(mini(tmp_path, '[[connections]]\nfrom = "plant.q_l"\nto = "admittance.ft_l"\n'))


def test_unit_mismatch_on_a_connection(tmp_path):
    with pytest.raises(ConfigError, match="unit mismatch"):
        load(mini(tmp_path, '[[connections]]\nfrom = "plant.qd_meas_l"\n'
                            'to = "admittance.q_l"\n'))


def test_input_left_unconnected(tmp_path):
    with pytest.raises(ConfigError, match="is not connected"):
        load(mini(tmp_path))


def test_two_sources_for_one_input(tmp_path):
    conn = '[[connections]]\nfrom = "plant.q_l"\nto = "admittance.q_l"\n'
    with pytest.raises(ConfigError, match="already has a source"):
        load(mini(tmp_path, conn + conn))  # a repeated identical connection too


def test_delay_not_a_multiple_of_the_base_step(tmp_path):
    conn = '[[connections]]\nfrom = "plant.q_l"\nto = "admittance.q_l"\ndelay = 0.0004\n'
    with pytest.raises(ConfigError, match="delay: 0.0004 s"):
        load(mini(tmp_path, conn))


def test_missing_fmu_file(tmp_path):
    with pytest.raises(ConfigError, match="does not exist"):
        load(write(tmp_path, MINI + '[components.x]\nfmu = "missing.fmu"\nperiod = 0.001\n'))


def test_override_parsing_and_bad_override():
    cfg = load(EXP_A, overrides=["simulation.stop_time=10", "components.mpc.parameters.v_max=0.4"])
    assert cfg.sim["stop_time"] == 10
    assert cfg.data["components"]["mpc"]["parameters"]["v_max"] == 0.4
    with pytest.raises(ConfigError, match="not a TOML value"):
        load(EXP_A, overrides=["simulation.output=runs/x"])


def test_cli_exit_codes(tmp_path):
    bad = exp_a_with(tmp_path, "stop_time = 12.0", "stop_time = -1.0")
    for cfg, code in ((EXP_A, 0), (bad, 2)):
        r = subprocess.run([sys.executable, "-m", "orchestrator.cli", "validate", str(cfg)],
                           capture_output=True, text=True, cwd=ROOT)
        assert r.returncode == code, r.stderr
        assert "Traceback" not in r.stderr


BAD_SETS = [  # (--set, what the one line must name)
    ("components.mpc.latency=nan", "latency"),
    ("components.mpc.latency=inf", "latency"),
    ("connections.0.delay=nan", "connections"),
    ("connections=5", "connections"),
    ("simulation=5", "[simulation]"),
    ('record.signals="plant.box_pos"', "[record] signals"),
    ('simulation.order="mpc"', "[simulation] order"),
    ("simulation.seed=true", "seed"),
    ('simulation.mode="../experiment_b"', "modes are names, not paths"),
    ("simulation.output=5", "output"),
    ("components.plant.parameters.box_mas=0.5", "box_mas"),
    ("components.plant.parameters.camera_nosie=0.1", "camera_nosie"),
    ("components.plant.parameters.box_mass=-0.28", "box_mass"),
    ("components.plant.parameters.mu=-0.1", "mu"),
    ('components.plant.parameters.box_position="middle"', "box_position"),
    ("scenario.events=5", "events"),
    ('scenario.events=[{type = "forse", start = 1.0}]', "forse"),
    ('scenario.events=[{type = "force", direction = [0, 0, 0], magnitude = 1.0, start = 1.0, '
     'duration = 1.0}]', "direction"),
    ('scenario.events=[{type = "force", direction = [0, 0, 1], magnitude = 1e308, '
     'start = 1.0, duration = 1.0}]', "magnitude"),
    ('scenario.events=[{type = "mass", mass = 500.0, start = 1.0}]', "mass"),
    ('scenario.events=[{type = "mass", mass = 0.1, start = 3.0}, '
     '{type = "mass", mass = -0.2, start = 4.0}]', "plant event 1 (mass -0.2 kg at 4 s)"),
    ("components.mpc.parameters.horizon_x=3", "horizon_x"),
    ("components.reference.parameters.lift_start=5.0", "lift_start"),  # in initialize()
    ("components.mpc.parameters.v_max=-1.0", "v_max"),
    ("components.observer.parameters.delta=0.0", "delta"),
    ("components.contact_qp.parameters.margin=2.0", "margin"),
    ('components.observer.parameters.force_input="sensed"', "force_input"),
    ("components.mpc.parameters.q=[1.0, 2.0]", "weight q"),
    ('scenario.events=[{type = "ft_dropout", side = "up", start = 1.0, duration = 1.0}]',
     "side"),
    ('scenario.events=[{type = "component_fault", component = "mcp", start = 1.0}]', "mcp"),
]


@pytest.mark.parametrize("override, field", BAD_SETS)
def test_bad_input_is_one_line_and_exit_2(tmp_path, override, field):
    """From the command line, as a user meets it: `duet validate` and `duet run` say the
    same one line on stderr naming the file and the field, exit 2, no traceback, nothing
    written."""
    out = tmp_path / "out"
    said = []
    for cmd in (["validate"], ["run", "--out", str(out), "--no-progress", "--no-plots"]):
        p = subprocess.run([sys.executable, "-m", "orchestrator.cli", cmd[0], str(EXP_A),
                            "--set", override, *cmd[1:]],
                           capture_output=True, text=True, cwd=ROOT, timeout=120)
        assert p.returncode == 2, p.stderr
        lines = p.stderr.strip().splitlines()
        assert len(lines) == 1 and field in lines[0] and "experiment_a.toml" in lines[0], \
            p.stderr
        assert "Traceback" not in p.stderr
        said.append(lines[0])
    assert said[0] == said[1] and not out.exists()


def test_a_file_that_is_not_utf8_is_named(tmp_path):
    bad = tmp_path / "latin.toml"
    bad.write_bytes(b"# caf\xe9\n[simulation]\n")
    with pytest.raises(ConfigError, match="latin.toml: not a UTF-8 text file"):
        load(bad)


def test_errors_inside_a_mode_file_name_the_mode_file(tmp_path, monkeypatch):
    import orchestrator.config as config

    modes = tmp_path / "modes"
    modes.mkdir()
    text = (config.MODES_DIR / "mpc_neso_ac.toml").read_text()
    (modes / "broken.toml").write_text(text.replace('to = "mpc.f_e"', 'to = "mpc.f_ee"'))
    monkeypatch.setattr(config, "MODES_DIR", modes)
    with pytest.raises(ConfigError, match=r"broken.toml: \[\[connections\]\] #\d+ to: mpc has "
                                          "no input 'f_ee'"):
        load(EXP_A, mode="broken")


def test_the_scene_places_the_plant_and_every_component_with_kinematics():
    """[scene] once: the plant and each controller component that has kinematics get it;
    a component's own placement parameter wins (a deliberately wrong model)."""
    from orchestrator.config import component_parameters

    cfg = load(EXP_A, mode="empc_neso_ac",
               overrides=["scene.base_pitch=0.15", "scene.base_x=0.01",
                          "components.admittance.parameters.base_pitch=0.0"])
    comps = cfg.data["components"]
    got = {n: component_parameters(cfg, c) for n, c in comps.items()}
    for name in ("plant", "empc"):
        assert got[name]["base_pitch"] == 0.15 and got[name]["base_x"] == 0.01
        assert got[name]["base_offset"] == 0.40 and got[name]["base_z"] == 0.10
    assert got["admittance"]["base_pitch"] == 0.0 and got["admittance"]["base_x"] == 0.01
    for name in ("reference", "observer"):
        assert "base_pitch" not in got[name]
    plain = load(EXP_A)
    assert component_parameters(plain, plain.data["components"]["contact_qp"])[
        "base_pitch"] == 0.0


@pytest.mark.parametrize("override, match", [
    ("components.plant.parameters.base_pitch=0.15",
     r"\[components.plant\] parameters.base_pitch: .*in \[scene\] \(scene.base_pitch\)"),
    ("components.plant.parameters.base_offset=0.5", r"parameters.base_offset: .*\[scene\]"),
    ("scene.base_offset=0.0", r"\[scene\] base_offset must be positive"),
    ("scene.base_z=inf", r"\[scene\] base_z must be a finite number"),
    ('scene.base_x="left"', r"\[scene\] base_x must be a finite number"),
    ("scene.yaw=0.1", r"\[scene\]: unknown key 'yaw'"),
    ("scene=1", r"\[scene\] must be a table"),
])
def test_bad_scene_fields_are_named(override, match):
    with pytest.raises(ConfigError, match=match):
        load(EXP_A, overrides=[override])
