"""Runs with FMUs: identical to in-process, under Duet's master and under libcosim, and clear
errors for FMUs that cannot be used."""

import zipfile
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from orchestrator.cli import main
from orchestrator.config import load
from orchestrator.export import export
from orchestrator.run import run

ROOT = Path(__file__).resolve().parents[2]
EXPERIMENT_A = ROOT / "configs" / "experiment_a.toml"
STOP = "simulation.stop_time=1.5"  # squeeze, lift, and the first half second of transport


def _signals(folder: Path) -> tuple[list[str], np.ndarray]:
    t = pq.read_table(folder / "signals.parquet")
    return t.column_names, np.column_stack([t[c].to_numpy() for c in t.column_names])


@pytest.fixture(scope="module")
def in_process(tmp_path_factory):
    out = tmp_path_factory.mktemp("inproc")
    run(load(EXPERIMENT_A, overrides=[STOP]), out, progress=False)
    return _signals(out)


@pytest.mark.parametrize("variant", ["fmi2", "fmi3", "plant_fmi2", "controllers_fmi3"])
def test_experiment_a_gives_identical_signals_with_fmus(fmus, in_process, tmp_path, variant):
    cfg = load(EXPERIMENT_A, overrides=[STOP],
               fmu_dir=fmus[3 if variant.endswith("3") else 2] if variant[:3] == "fmi"
               else None)
    comps = cfg.data["components"]
    if variant == "plant_fmi2":
        comps["plant"] = {**{k: v for k, v in comps["plant"].items() if k != "kind"},
                          "fmu": str(fmus[2] / "plant.fmu")}
    if variant == "controllers_fmi3":
        for name in ("observer", "mpc", "contact_qp", "admittance"):
            comps[name] = {**{k: v for k, v in comps[name].items() if k != "kind"},
                           "fmu": str(fmus[3] / f"{name}.fmu")}
    n_fmu = sum("fmu" in c for c in comps.values())
    assert n_fmu == {"fmi2": 6, "fmi3": 6, "plant_fmi2": 1, "controllers_fmi3": 4}[variant]
    summary = run(cfg, tmp_path, progress=False)
    names, values = _signals(tmp_path)
    ref_names, ref = in_process
    assert names == ref_names and values.shape == ref.shape and values.shape[0] == 151
    # bit for bit: the FMUs run the same code on the same inputs (and carry the compiled
    # laws the in-process components load, fmu.export.libraries)
    assert values.tobytes() == ref.tobytes()
    assert summary["held"]


@pytest.mark.parametrize("fmt", ["osp", "ssp"])
def test_libcosim_runs_the_exported_system_like_duets_master(fmus, tmp_path, fmt):
    """libcosim (OSP's C++ master) steps all due simulators from the values before the tick:
    Duet's default Jacobi rule, here with mode mpc_neso_ac's Gauss-Seidel order cleared, so
    every component is its own FMU (test_export_interop runs the order through a chain FMU).
    Both keep time in integer nanoseconds and hand the FMUs the same doubles."""
    from .libcosim_run import run_osp

    stop = 1.0
    cfg = load(EXPERIMENT_A, overrides=[f"simulation.stop_time={stop}",
                                        "simulation.order=[]"], fmu_dir=fmus[2])
    warnings = []
    system = export(cfg, fmt, tmp_path / fmt, warn=warnings.append)
    assert warnings == []  # nothing of this configuration is lost in OSP or SSP
    run(cfg, tmp_path / "duet", progress=False)
    names, values = _signals(tmp_path / "duet")
    signals = [n for n in names if n.startswith("plant.") and
               n.split(".")[1].split("[")[0] in ("box_pos", "box_quat", "q_l", "q_r", "ft_l",
                                                 "ft_r")]
    assert len(signals) >= 30
    lc = run_osp(system if fmt == "ssp" else tmp_path / fmt, stop, 0.001, signals,
                 record_every=10)
    t = values[:, names.index("time")]
    rows = np.searchsorted(t, lc["time"])
    np.testing.assert_array_equal(t[rows], lc["time"])
    diff = max(np.max(np.abs(values[rows, names.index(s)] - lc[s])) for s in signals)
    assert diff <= 1e-12  # in practice 0.0
    assert lc["plant.box_pos[3]"][-1] > 0.31  # it did lift the box


def test_export_writes_osp_and_ssp_with_step_sizes_parameters_and_connections(fmus, tmp_path):
    import xml.etree.ElementTree as ET

    cfg = load(EXPERIMENT_A, fmu_dir=fmus[2])
    warnings = []
    osp = export(cfg, "osp", tmp_path / "osp", warn=warnings.append)
    assert warnings == []  # the Gauss-Seidel order is said, by a chain FMU
    root = ET.parse(osp).getroot()
    ns = {"o": root.tag.split("}")[0][1:]}
    sims = {s.get("name"): s for s in root.iterfind("o:Simulators/o:Simulator", ns)}
    assert "mpc" not in sims and float(sims["mpc_contact_qp"].get("stepSize")) == 0.001
    assert float(sims["observer"].get("stepSize")) == 0.001
    assert float(sims["plant"].get("stepSize")) == 0.001
    for s in sims.values():
        assert (tmp_path / "osp" / s.get("source")).exists()
    iv = {e.get("variable"): e[0].get("value")
          for e in sims["plant"].iterfind("o:InitialValues/o:InitialValue", ns)}
    assert iv["seed"] == "1" and iv["box_position[1]"] == "0.3"
    assert '"magnitude": 2.0' in iv["parameters"]  # the scenario's pushes, as JSON
    conns = root.findall("o:Connections/o:VariableConnection", ns)
    # Every scalar of every connection: 7 + 7 joint velocities, 6 + 6 + 6 + 6 wrenches ...,
    # but mpc.f_body -> contact_qp.f_body, inside the chain
    assert len(conns) == sum(_size(cfg, c["to"]) for c in cfg.data["connections"]
                             if c["to"] != "contact_qp.f_body")
    ssp = export(cfg, "ssp", tmp_path / "ssp", warn=lambda *_: None)
    with zipfile.ZipFile(ssp) as z:
        names = z.namelist()
        ssd = ET.fromstring(z.read("SystemStructure.ssd"))
    assert "SystemStructure.ssd" in names and "resources/plant.fmu" in names
    assert len([e for e in ssd.iter() if e.tag.endswith("}Connection")]) == len(conns)
    pvals = [e for e in ssd.iter() if e.tag.endswith("}Parameter")]
    assert any(p.get("name") == "seed" for p in pvals)


def test_osp_export_refuses_fmi3_fmus_with_the_reason(fmus, tmp_path, capsys):
    cfg = tmp_path / "a.toml"
    cfg.write_text(EXPERIMENT_A.read_text())
    code = main(["export", str(cfg), "--format", "osp", "--out", str(tmp_path / "osp"),
                 "--set", f'components.plant.fmu="{fmus[3] / "plant.fmu"}"',
                 "--set", 'simulation.mode="mpc_neso_ac"'])
    err = capsys.readouterr().err
    assert code == 2 and "FMI 1.0 and 2.0" in err


def _size(cfg, endpoint: str) -> int:
    from orchestrator.config import variables_of

    comp, var = endpoint.split(".")
    return variables_of(cfg.data["components"][comp])[var].size


# -- bad input --------------------------------------------------------------------------------


def _config(tmp_path: Path, fmu: str, extra: str = "") -> Path:
    p = tmp_path / "bad.toml"
    p.write_text(f"""
[simulation]
stop_time = 0.01
base_step = 0.001
[components.thing]
fmu = "{fmu}"
period = 0.001
{extra}
""")
    return p


def _zip(path: Path, members: dict) -> Path:
    with zipfile.ZipFile(path, "w") as z:
        for name, data in members.items():
            z.writestr(name, data)
    return path


_FMI1 = ('<?xml version="1.0"?><fmiModelDescription fmiVersion="1.0" modelName="m" '
         'modelIdentifier="m" guid="{1}" numberOfContinuousStates="0" '
         'numberOfEventIndicators="0"><ModelVariables/></fmiModelDescription>')


@pytest.mark.parametrize("case, message", [
    ("missing", "does not exist"),
    ("not_zip", "not a zip archive"),
    ("dotdot", "would be extracted outside its folder"),
    ("absolute", "would be extracted outside its folder"),
    ("bad_xml", "modelDescription.xml does not parse"),
    ("fmi1", "FMI version 1.0 cannot be run"),
    ("no_description", "no modelDescription.xml"),
])
def test_a_bad_fmu_file_is_a_clear_error_with_exit_code_2(tmp_path, capsys, case, message):
    fmu = tmp_path / f"{case}.fmu"
    if case == "not_zip":
        fmu.write_text("hello")
    elif case == "dotdot":
        _zip(fmu, {"modelDescription.xml": _FMI1, "../escaped.txt": "x"})
    elif case == "absolute":
        _zip(fmu, {"modelDescription.xml": _FMI1, "/tmp/duet_absolute_escape.txt": "x"})
    elif case == "bad_xml":
        _zip(fmu, {"modelDescription.xml": "<fmiModelDescription"})
    elif case == "fmi1":
        _zip(fmu, {"modelDescription.xml": _FMI1})
    elif case == "no_description":
        _zip(fmu, {"resources/x.txt": "x"})
    cfg = _config(tmp_path, str(fmu))
    before = set(tmp_path.parent.iterdir())
    code = main(["run", str(cfg), "--out", str(tmp_path / "out"), "--no-plots"])
    err = capsys.readouterr().err
    assert code == 2
    assert message in err and str(fmu) in err and "Traceback" not in err
    assert set(tmp_path.parent.iterdir()) == before  # nothing written next to the run folder
    assert not Path("/tmp/duet_absolute_escape.txt").exists()


def test_a_connection_to_a_variable_the_fmu_lacks_names_it(fmus, tmp_path, capsys):
    ref = fmus[2] / "reference.fmu"
    cfg = _config(tmp_path, str(ref), f"""
[components.sink]
fmu = "{ref}"
period = 0.001
[[connections]]
from = "thing.p_reff"
to = "sink.nothing"
""")
    assert main(["validate", str(cfg)]) == 2
    err = capsys.readouterr().err
    assert "thing (FMU" in err and "no output 'p_reff'" in err and "p_ref" in err


def test_an_fmu_that_fails_to_set_up_is_rejected_with_its_log(fmus, tmp_path, capsys):
    """Rejected before anything ran (exit 2): its message, no traceback, and no half run left
    in the folder (so the next run goes there without --overwrite)."""
    ref = fmus[2] / "reference.fmu"
    cfg = _config(tmp_path, str(ref), "parameters = { t0 = 1.0, lift = 0.02, "
                                      "lift_start = 5.0 }")
    out = tmp_path / "out"
    assert main(["run", str(cfg), "--out", str(out), "--no-plots"]) == 2
    err = capsys.readouterr().err
    assert "lift_start must be in [0, t0), got 5.0" in err and "Traceback" not in err
    assert not (out / "config.toml").exists() and not (out / "summary.json").exists()
