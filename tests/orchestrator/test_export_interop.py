"""The exported system as other tools see it: libcosim runs what Duet runs (Gauss-Seidel
order, next_tick and latency included, through chain FMUs), the export refuses what it
cannot say, and OSP / SSP / FMI readers find what they expect (stop time, units, parameter
sets, output dependencies)."""

import os
import xml.etree.ElementTree as ET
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


@pytest.fixture(scope="module")
def build_dir(tmp_path_factory):
    """Where the exports of this module build their FMUs (shared, kept up to date)."""
    return tmp_path_factory.mktemp("export_fmus")


def _duet_and_libcosim(cfg, tmp_path, fmt, build_dir, stop):
    from .libcosim_run import run_osp

    warnings = []
    system = export(cfg, fmt, tmp_path / fmt, build_dir=build_dir, warn=warnings.append)
    run(cfg, tmp_path / "duet", progress=False)
    t = pq.read_table(tmp_path / "duet" / "signals.parquet")
    names = t.column_names
    values = np.column_stack([t[c].to_numpy() for c in names])
    signals = [n for n in names if n.startswith("plant.")]
    # to the stop time the system states (OSP EndTime, SSD stopTime)
    lc = run_osp(system if fmt == "ssp" else tmp_path / fmt, None, 0.001, signals,
                 record_every=10)
    assert lc["time"][-1] == stop
    rows = np.searchsorted(values[:, 0], lc["time"])
    np.testing.assert_array_equal(values[rows, 0], lc["time"])
    diff = {s: float(np.max(np.abs(values[rows, names.index(s)] - lc[s]))) for s in signals}
    return diff, lc, warnings


@pytest.mark.parametrize("mode, fmt, extra", [
    ("mpc_neso_ac", "osp", []),  # the headline: order = ["mpc", "contact_qp"]
    # SSP's reading of the same system: libcosim's SSP run is in make test through
    # test_fmu_runs.py (1.5 s); this 2 s one in the slow suite
    pytest.param("mpc_neso_ac", "ssp", [], marks=pytest.mark.slow),
    ("empc_neso_ac", "osp", []),  # visible = "next_tick"
    ("mpc_neso_ac", "osp", ["components.contact_qp.latency=0.02"]),  # latency in the order
    ("empc_neso_ac", "osp", ["components.empc.latency=0.25"]),  # several results in flight
])
def test_libcosim_runs_experiment_a_as_configured_like_duet(tmp_path, build_dir, mode, fmt,
                                                            extra):
    """Experiment A with its mode's timing as Duet runs it (no order cleared), for 2 s (the
    squeeze, the lift, the first second of transport; before the fix libcosim let the box go
    from there on): every plant signal within 1e-12 (in practice bit-identical)."""
    stop = 2.0 if not extra else 1.5
    cfg = load(EXPERIMENT_A, overrides=[f"simulation.stop_time={stop}",
                                        f'simulation.mode="{mode}"', *extra])
    diff, lc, warnings = _duet_and_libcosim(cfg, tmp_path, fmt, build_dir, stop)
    assert len(diff) >= 70
    worst = max(diff, key=diff.get)
    assert diff[worst] <= 1e-12, (worst, diff[worst])  # in practice 0.0
    assert lc["plant.dropped"][-1] == 0 and lc["plant.box_pos[3]"][-1] > 0.31
    assert warnings == []  # nothing of the configuration lost


def test_an_export_that_cannot_say_a_delay_fails_unless_allowed(tmp_path, capsys):
    """A connection delay has no form in OSP or SSP: exit 2 naming it, nothing written;
    with --allow-lossy the system is written and the loss is a warning."""
    mode = (ROOT / "configs" / "modes" / "ac.toml").read_text()
    assert mode.count('to = "plant.qd_l"') == 1
    cfg = tmp_path / "delayed.toml"
    cfg.write_text("[simulation]\nstop_time = 1.0\nbase_step = 0.001\n\n"
                   + mode.replace('to = "plant.qd_l"', 'to = "plant.qd_l"\ndelay = 0.002'))
    args = ["export", str(cfg), "--format", "osp", "--out", str(tmp_path / "osp")]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert "admittance.qd_l -> plant.qd_l delay = 0.002" in err and "--allow-lossy" in err
    assert not (tmp_path / "osp").exists()
    assert main([*args, "--allow-lossy"]) == 0
    err = capsys.readouterr().err
    assert "dropped: connection admittance.qd_l -> plant.qd_l delay" in err
    assert (tmp_path / "osp" / "OspSystemStructure.xml").exists()


def test_what_no_chain_can_carry_is_named(fmus, tmp_path):
    """A foreign FMU in the order cannot go into a chain FMU; a component key the export
    does not know (say, an injected fault of a later version) is not silently dropped."""
    import copy

    from orchestrator.config import RunConfig
    from orchestrator.export import plan_chains

    foreign = tmp_path / "mpc.fmu"
    with zipfile.ZipFile(fmus[2] / "mpc.fmu") as src, zipfile.ZipFile(foreign, "w") as dst:
        for item in src.infolist():
            if not item.filename.endswith("duet_bundle.json"):
                dst.writestr(item, src.read(item))
    cfg = load(EXPERIMENT_A, overrides=[f'components.mpc.fmu="{foreign}"'])
    chains, notes = plan_chains(cfg)
    assert chains == [] and len(notes) == 1
    assert "order ['mpc', 'contact_qp']: mpc is not a Duet component" in notes[0]
    data = copy.deepcopy(load(EXPERIMENT_A).data)
    data["components"]["plant"]["fault"] = {"at": 1.0}
    chains, notes = plan_chains(RunConfig(data, "x.toml"))
    assert [c.name for c in chains] == ["mpc_contact_qp"]
    assert notes == ["[components.plant] fault (not said by the exported system)"]


def test_osp_structure_has_the_stop_time(tmp_path, build_dir):
    cfg = load(EXPERIMENT_A, overrides=["simulation.stop_time=3.5"])
    root = ET.parse(export(cfg, "osp", tmp_path, build_dir=build_dir)).getroot()
    ns = {"o": root.tag.split("}")[0][1:]}
    assert [e.tag.split("}")[1] for e in root][:4] == ["StartTime", "EndTime",
                                                        "BaseStepSize", "Algorithm"]
    assert float(root.find("o:EndTime", ns).text) == 3.5
    from .libcosim_run import system_stop_time

    assert system_stop_time(tmp_path) == 3.5


def _schema(name: str):
    import fmpy
    from lxml import etree

    d = Path(fmpy.__file__).parent / "ssp" / "schema"
    return etree.XMLSchema(etree.parse(str(d / name)))


def test_ssp_has_units_parameter_sets_and_nothing_beside_it(tmp_path, build_dir):
    from fmpy import read_model_description
    from lxml import etree

    cfg = load(EXPERIMENT_A)
    ssp = export(cfg, "ssp", tmp_path / "ssp", build_dir=build_dir)
    assert sorted(os.listdir(tmp_path / "ssp")) == ["experiment_a.ssp"]  # no loose FMUs
    ns = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
          "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
          "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues"}
    with zipfile.ZipFile(ssp) as z:
        text = z.read("SystemStructure.ssd")
        ssd = ET.fromstring(text)
        assert _schema("SystemStructureDescription.xsd").validate(etree.fromstring(text))
        units = {u.get("name"): u.find("ssc:BaseUnit", ns).attrib
                 for u in ssd.iterfind("ssd:Units/ssc:Unit", ns)}
        assert units["N"] == {"kg": "1", "m": "1", "s": "-2"} and "rad/s" in units
        comps = {c.get("name"): c for c in ssd.iterfind("ssd:System/ssd:Elements/"
                                                        "ssd:Component", ns)}
        for name, comp in comps.items():
            z.extract(f"resources/{name}.fmu", tmp_path / "x")
            md = read_model_description(str(tmp_path / "x" / "resources" / f"{name}.fmu"))
            want = {v.name: v.unit or (v.declaredType.unit if v.declaredType else None)
                    for v in md.modelVariables}
            for con in comp.iterfind("ssd:Connectors/ssd:Connector", ns):
                got = con.find("ssc:Real", ns).get("unit")
                assert got == want[con.get("name")], (name, con.get("name"))
                if got:
                    assert got in units
            bindings = comp.findall("ssd:ParameterBindings/ssd:ParameterBinding", ns)
            if not bindings:
                continue
            source = bindings[0].get("source")
            assert source == f"resources/{name}.ssv"
            sv_text = z.read(source)
            assert _schema("SystemStructureParameterValues.xsd").validate(
                etree.fromstring(sv_text))
            in_file = {p.get("name"): p[0].get("value")
                       for p in ET.fromstring(sv_text).iterfind("ssv:Parameters/ssv:Parameter",
                                                                 ns)}
            inline = {p.get("name"): p[0].get("value") for p in bindings[1].iterfind(
                "ssd:ParameterValues/ssv:ParameterSet/ssv:Parameters/ssv:Parameter", ns)}
            assert in_file == inline and in_file
        assert {"plant", "reference", "mpc_contact_qp"} <= {
            c for c, e in comps.items() if e.find("ssd:ParameterBindings", ns) is not None}
    from .libcosim_run import system_stop_time

    assert system_stop_time(ssp) == 12.0
    plant = ET.fromstring(zipfile.ZipFile(ssp).read("resources/plant.ssv"))
    vals = {p.get("name"): p[0].get("value") for p in plant.iter(f"{{{ns['ssv']}}}Parameter")}
    assert vals["seed"] == "1" and vals["box_position[1]"] == "0.3"


def test_ssp_export_refuses_fmi3_fmus_with_the_reason(fmus, tmp_path, capsys):
    code = main(["export", str(EXPERIMENT_A), "--format", "ssp", "--out", str(tmp_path),
                 "--set", f'components.plant.fmu="{fmus[3] / "plant.fmu"}"'])
    err = capsys.readouterr().err
    assert code == 2 and "FMI 1.0 and 2.0" in err and "plant" in err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("version", [2, 3])
def test_every_model_description_says_no_output_depends_directly_on_an_input(fmus, version):
    from fmpy.validation import validate_fmu

    files = sorted(fmus[version].glob("*.fmu"))
    for f in files:
        assert validate_fmu(str(f)) == [], f.name
        with zipfile.ZipFile(f) as z:
            root = ET.fromstring(z.read("modelDescription.xml"))
        variables = list(root.find("ModelVariables"))
        if version == 2:
            outputs = [str(i + 1) for i, v in enumerate(variables)
                       if v.get("causality") == "output"]
            listed = root.findall("ModelStructure/Outputs/Unknown")
            assert [u.get("index") for u in listed] == outputs, f.name
        else:
            outputs = [v.get("valueReference") for v in variables
                       if v.get("causality") == "output"]
            listed = root.findall("ModelStructure/Output")
            assert [u.get("valueReference") for u in listed] == outputs, f.name
        assert outputs and all(u.get("dependencies") == "" for u in listed), f.name
        assert all(u.get("dependenciesKind") is None for u in listed), f.name
    assert {"chain__mpc__contact_qp.fmu", "chain__empc.fmu", "plant.fmu"} <= \
        {f.name for f in files}
