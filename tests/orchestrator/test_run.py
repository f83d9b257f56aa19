"""Experiment A with the real components: call counts, results on disk, determinism."""

import json
import subprocess
import sys

import pyarrow.parquet as pq
import pytest

from .test_config import EXP_A, ROOT


@pytest.fixture(scope="module")
def two_runs(tmp_path_factory):
    """Experiment A for 10 s (both pushes) twice, each in a fresh process (as `duet run`
    does).

    (When the box used to drop and tumble, runs occasionally parted in the last bit some
    seconds after the drop, suspected to come from alignment-dependent vectorized sums in
    the native libraries; with the box held the pair is compared whole. A second pair
    without the pushes added nothing the pair with them does not check: it was dropped.)
    """
    outs = [tmp_path_factory.mktemp(f"run{k}") for k in range(2)]
    procs = [subprocess.Popen([sys.executable, "-m", "orchestrator.cli", "run", str(EXP_A),
                               "--set", "simulation.stop_time=10", "--out", str(o),
                               "--no-progress", "--no-plots"], cwd=ROOT,
                              stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
             for o in outs]
    for p in procs:
        _, err = p.communicate(timeout=600)
        assert p.returncode == 0, err.decode()
    return outs


def test_ten_seconds_call_the_mpc_100_times_and_the_admittance_10000(two_runs):
    s = json.loads((two_runs[0] / "summary.json").read_text())
    assert s["components"]["mpc"]["calls"] == 100
    assert s["components"]["admittance"]["calls"] == 10_000
    assert s["components"]["plant"]["period_s"] == 0.001
    for k in ("held", "dropped_at", "max_slip_mm", "rms_tracking_error_mm",
              "max_friction_cone_violation", "rtf"):
        assert k in s
    assert isinstance(s["held"], bool)
    for f in ("config.toml", "events.json", "timing.json", "signals.parquet"):
        assert (two_runs[0] / f).exists()


def test_same_seed_gives_identical_signals(two_runs):
    # With the pushes (the proposed controller holds the box through them): identical.
    c, d = (pq.read_table(o / "signals.parquet") for o in two_runs)
    assert c.num_rows == 1001  # t = 0 .. 10 s every 10 ms
    assert "time" in c.column_names and "plant.ft_l[1]" in c.column_names
    assert json.loads((two_runs[0] / "summary.json").read_text())["held"]
    assert c.equals(d)
    for k in ("min_friction_reserve_n", "rms_disturbance_error_n", "unsolved_qps"):
        assert k in json.loads((two_runs[0] / "summary.json").read_text())


def test_the_observer_finds_a_constant_push_on_the_held_box(tmp_path):
    """Proposed controller, no other event: 1 N pressing down on the held box from 2.5 s; the
    estimate (world frame) is within 0.1 N of it 1 s later, and the box is held. Also: the
    transport starts at t0 = 1 s without a velocity step, so the wrist sensors' channel along
    the transport (sensor x) shows no spike of the tools' inertia (10 N with the step)."""
    from orchestrator.config import load
    from orchestrator.run import run

    push = ('scenario.events=[{type = "force", direction = [0.0, 0.0, -1.0], '
            'magnitude = 1.0, start = 2.5, duration = 10.0, frame = "world"}]')
    cfg = load(EXP_A, "mpc_neso_ac", [push, "simulation.stop_time=3.6", "record.rate=100.0"])
    summary = run(cfg, tmp_path, progress=False)
    t = pq.read_table(tmp_path / "signals.parquet")
    time = t.column("time").to_numpy()
    k = int(abs(time - 3.5).argmin())
    est = [t.column(f"observer.f_e_world[{i}]").to_numpy()[k] for i in (1, 2, 3)]
    assert summary["held"]
    assert abs(est[2] - (-1.0)) < 0.1 and abs(est[0]) < 0.1 and abs(est[1]) < 0.1, est
    start = (time > 0.9) & (time < 1.6)
    for side in ("l", "r"):
        fx = t.column(f"plant.ft_{side}[1]").to_numpy()
        assert abs(fx[start] - fx[int(abs(time - 0.95).argmin())]).max() < 1.5


def _mismatch(mode, overrides):
    from orchestrator.config import load
    from orchestrator.mismatch import model_mismatch
    from orchestrator.plan import resolve
    from orchestrator.run import build_master

    plan = resolve(load(EXP_A, mode, overrides))
    return model_mismatch(plan, {n: s.component for n, s in build_master(plan).slots.items()})


def test_the_default_models_agree_with_the_plant():
    assert _mismatch("mpc_neso_ac", []) == {}
    assert _mismatch("empc_neso_ac", ["scene.base_pitch=0.15"]) == {}


def test_a_changed_plant_mass_and_mu_are_named_with_every_model_that_differs():
    got = _mismatch("mpc_neso_ac", ["components.plant.parameters.box_mass=0.45",
                                    "components.plant.parameters.mu=0.14"])
    assert got == {"box_mass_kg": {"plant": 0.45, "controller": {
                       "observer": 0.28, "mpc": 0.28, "contact_qp": 0.28}},
                   "mu": {"plant": 0.14, "controller": {"contact_qp": 0.18}}}
    got = _mismatch("empc_neso_ac", ["components.plant.parameters.box_mass=0.45",
                                     "components.empc.parameters.contact.mass=0.45",
                                     "components.empc.parameters.contact.mu=0.2"])
    assert got == {"box_mass_kg": {"plant": 0.45, "controller": {
                       "observer": 0.28, "empc.mpc": 0.28}},
                   "mu": {"plant": 0.18, "controller": {"empc.contact": 0.2}}}


def test_a_components_own_wrong_base_shows_under_arm_bases():
    got = _mismatch("mpc_neso_ac", ["scene.base_pitch=0.15",
                                    "components.admittance.parameters.base_pitch=0.0",
                                    "components.admittance.parameters.base_offset=0.41"])
    scene = {"base_offset": 0.40, "base_x": 0.0, "base_z": 0.10, "base_pitch": 0.15}
    assert got == {"arm_bases": {"plant": scene, "controller": {
        "admittance": {**scene, "base_pitch": 0.0, "base_offset": 0.41}}}}


def test_duet_run_prints_the_mismatch_before_the_verdict(tmp_path):
    p = subprocess.run([sys.executable, "-m", "orchestrator.cli", "run", str(EXP_A),
                        "--set", "simulation.stop_time=0.05", "--set",
                        "components.plant.parameters.box_mass=0.45", "--out",
                        str(tmp_path / "r"), "--no-progress", "--no-plots"], cwd=ROOT,
                       capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr
    lines = p.stdout.strip().splitlines()
    assert "box held" in lines[-1]
    assert lines[-2].startswith("model mismatch") and "box_mass_kg plant 0.45" in lines[-2]
    summary = json.loads((tmp_path / "r" / "summary.json").read_text())
    assert set(summary["model_mismatch"]) == {"box_mass_kg"}


def test_a_run_can_end_soon_after_the_drop(tmp_path):
    """``stop_after_drop``: admittance alone drops the box while lifting; the run ends
    0.2 s later (to the tick), completed, with the drop and the figures up to it."""
    from orchestrator.config import load
    from orchestrator.run import run

    cfg = load(EXP_A, "ac", ["simulation.stop_time=5.0", "simulation.stop_after_drop=0.2",
                             "record.rate=100.0"])
    s = run(cfg, tmp_path, progress=False)
    assert s["status"] == "completed" and not s["held"] and s["stopped_after_drop"]
    assert s["time_reached_s"] == pytest.approx(s["dropped_at"] + 0.2, abs=1e-9)
    t = pq.read_table(tmp_path / "signals.parquet").column("time").to_numpy()
    assert t[-1] <= s["time_reached_s"] + 1e-9
