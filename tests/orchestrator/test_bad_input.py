"""Bad input through the command line, as a user meets it (issue 27): each case is exit 2
with one line on stderr naming the file and the field (3 for a failure during the run),
never an internal error (exit 1), a traceback or a silent acceptance; a refused run leaves
no folder behind.

The CLI's ``main`` is called in this process (one Python start-up for the whole table, as
tests/orchestrator/test_sweep.py does); an exception escaping it is what ``duet`` reports
as an internal error, so it fails the row.
"""

import json
import shutil
import zipfile
from pathlib import Path

import pyarrow as pa
import pytest

from orchestrator.cli import main

from .test_config import EXP_A

SHORT = ["--set", "simulation.stop_time=0.05"]
RUN = ["--no-progress", "--no-plots"]


def duet(argv, capsys) -> tuple[int, list[str]]:
    capsys.readouterr()
    code = main([str(a) for a in argv])  # an exception here: an internal error, a bug
    return code, capsys.readouterr().err.strip().splitlines()


_MD = """<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="odd" variableNamingConvention="structured"
    guid="{00000000-0000-0000-0000-000000000027}">
  <CoSimulation modelIdentifier="odd"/>
  <ModelVariables>
    <ScalarVariable name="u" valueReference="0" causality="input" variability="continuous">
      <Real start="START"/></ScalarVariable>
    <ScalarVariable name="y" valueReference="1" causality="output" variability="continuous">
      <Real/></ScalarVariable>
  </ModelVariables>
  <ModelStructure><Outputs><Unknown index="2"/></Outputs></ModelStructure>
</fmiModelDescription>
"""


def _fmu(path: Path, start: str = "0.0", damage: bool = False) -> Path:
    with zipfile.ZipFile(path, "w", zipfile.ZIP_STORED) as z:
        z.writestr("modelDescription.xml", _MD.replace("START", start))
    if damage:  # one byte of the stored description changed: its CRC no longer matches
        data = bytearray(path.read_bytes())
        data[data.index(b"odd")] = ord("x")
        path.write_bytes(bytes(data))
    return path


@pytest.fixture(scope="module")
def ws(tmp_path_factory):
    """The inputs: a completed short run and damaged copies of it, odd FMUs, sweep files."""
    w = tmp_path_factory.mktemp("bad_input")
    assert main(["run", str(EXP_A), *SHORT, "--out", str(w / "good"), *RUN]) == 0
    good = w / "good"
    damaged = {"empty_stream": lambda d: (d / "signals.arrows").write_bytes(b""),
               "cut_table": lambda d: (d / "signals.parquet").write_bytes(
                   (good / "signals.parquet").read_bytes()[:2000]),
               "bad_summary": lambda d: (d / "summary.json").write_text('{"status": '),
               "list_summary": lambda d: (d / "summary.json").write_text("[1, 2]"),
               "bad_config": lambda d: (d / "config.toml").write_text("x = = 1"),
               "rrd_folder": lambda d: (d / "replay.rrd").mkdir(),
               "no_rows": lambda d: (d / "signals.arrows").write_bytes(
                   pa.schema([pa.field("time", pa.float64())]).serialize().to_pybytes())}
    for name, damage in damaged.items():
        d = w / name
        shutil.copytree(good, d)
        if name in ("empty_stream", "no_rows"):
            (d / "signals.parquet").unlink()
        damage(d)
    _fmu(w / "crc.fmu", damage=True)
    _fmu(w / "start.fmu", start="fast")
    text = EXP_A.read_text()
    for name, table in (("dotted", '"a.b"'), ("empty", '""')):
        (w / f"{name}.toml").write_text(text + f"\n[components.{table}]\nkind = \"reference\""
                                        "\nperiod = 0.001\n")
    grid = '[grid]\n"components.plant.parameters.mu" = [0.2]\n'
    sweeps = {"timeout_true": f"timeout = true\n{grid}", "timeout_big": f"timeout = 1e300\n{grid}",
              "metric": f'metrics = ["max_slp_mm"]\n{grid}', "ok": grid,
              "range_inf": '[random]\nsamples = 2\n"components.plant.parameters.mu" = [0.1, inf]',
              "samples_true": '[random]\nsamples = true\n"components.plant.parameters.mu" = '
                              '[0.1, 0.2]'}
    for name, body in sweeps.items():
        (w / f"{name}.toml").write_text(f'[sweep]\nbase = "{EXP_A}"\n{body}\n')
    (w / "base_number.toml").write_text("[sweep]\nbase = 5\n[grid]\nx = [1]\n")
    (w / "latin.toml").write_bytes(b"# caf\xe9\n[sweep]\n")
    (w / "a_file").write_text("mine")
    (w / "results").mkdir()
    (w / "results" / "results.jsonl").write_text("[1, 2]\n")
    return w


def _set(*overrides):
    return sum((["--set", o] for o in overrides), [])


#: (id, the command with {w} for the workspace, exit code, what the one line must name)
CASES = [
    # numbers at the edges of representation
    ("step-below-ns", _set("simulation.base_step=1e-10"), 2, "[simulation] base_step"),
    ("step-not-whole-ns", _set("simulation.base_step=1.5e-9"), 2, "nanoseconds"),
    ("period-1e300", _set("components.mpc.period=1e300"), 2, "[components.mpc] period"),
    ("stop-1e300", _set("simulation.stop_time=1e300"), 2, "[simulation] stop_time"),
    ("latency-1e300", _set("components.mpc.latency=1e300"), 2, "[components.mpc] latency"),
    ("rate-1e-300", _set("record.rate=1e-300"), 2, "[record] rate"),
    ("fault-at-1e300", _set('scenario.events=[{type = "component_fault", component = "mpc", '
                            "start = 1e300}]"), 2, "[scenario] events #1"),
    ("bool-mass", _set("components.plant.parameters.box_mass=true"), 2,
     "[components.plant] parameters.box_mass"),
    ("bool-v-max", _set("components.mpc.parameters.v_max=true"), 2,
     "[components.mpc] parameters.v_max"),
    ("seed-huge", _set("simulation.seed=99999999999999999999"), 2, "[simulation] seed"),
    # events at the edges of the run
    ("camera-lost-from-0", _set('scenario.events=[{type = "camera_loss", start = 0.0, '
                                "duration = 100.0}]"), 2, "[scenario] events: plant event 0"),
    ("force-bool", _set('scenario.events=[{type = "force", direction = [0, 0, 1], '
                        "magnitude = true, start = 1.0, duration = 1.0}]"), 2,
     "[scenario] events: plant event 0: magnitude"),
    # damaged or odd FMUs
    ("fmu-crc", _set('components.extra={fmu = "{w}/crc.fmu", period = 0.001}'), 2,
     "[components.extra] fmu: FMU {w}/crc.fmu"),
    ("fmu-start", _set('components.extra={fmu = "{w}/start.fmu", period = 0.001}'), 2,
     "variable 'u' has a start value"),
    # accepted but wrong
    ("order-twice", _set('simulation.order=["plant", "mpc", "plant"]'), 2,
     "[simulation] order: 'plant' listed more than once"),
    ("recorded-twice", _set('record.signals=["plant.box_pos", "plant.box_pos"]'), 2,
     "[record] signals: 'plant.box_pos'"),
    ("coarse-plant-step", _set("components.plant.parameters.time_step=0.01"), 2,
     "[components.plant] parameters.time_step"),
    ("seed-negative", _set("simulation.seed=-1"), 2, "[simulation] seed"),
    ("mode-empty", _set('simulation.mode=""'), 2, "[simulation] mode ''"),
]
FILE_CASES = [  # a configuration file of the workspace instead of experiment A
    ("name-dotted", "dotted.toml", 2, "[components.a.b]"),
    ("name-empty", "empty.toml", 2, "[components.]"),
]
SWEEP_CASES = [
    ("timeout-true", ["timeout_true.toml"], 2, "[sweep] timeout"),
    ("timeout-1e300", ["timeout_big.toml"], 2, "[sweep] timeout"),
    ("range-inf", ["range_inf.toml"], 2, "[random] 'components.plant.parameters.mu' high"),
    ("samples-true", ["samples_true.toml"], 2, "[random] samples"),
    ("base-number", ["base_number.toml"], 2, "[sweep] base"),
    ("not-utf8", ["latin.toml"], 2, "latin.toml: not a UTF-8 text file"),
    ("metric-misspelled", ["metric.toml"], 2, "[sweep] metrics: unknown 'max_slp_mm'"),
    ("out-a-file", ["ok.toml", "--out", "{w}/a_file"], 2, "--out {w}/a_file"),
    ("results-not-object", ["ok.toml", "--out", "{w}/results"], 2,
     "results.jsonl: line 1 is not a result row"),
]
FOLDER_CASES = [  # (id, command, run folder, what the line names)
    ("plot-empty-stream", "plot", "empty_stream", "empty_stream/signals.arrows"),
    ("plot-cut-table", "plot", "cut_table", "cut_table/signals.parquet"),
    ("plot-bad-summary", "plot", "bad_summary", "bad_summary/summary.json"),
    ("plot-list-summary", "plot", "list_summary", "list_summary/summary.json"),
    ("plot-bad-config", "plot", "bad_config", "bad_config/config.toml"),
    ("plot-no-rows", "plot", "no_rows", "no_rows/signals.arrows: holds no samples"),
    ("replay-empty-stream", "replay", "empty_stream", "empty_stream/signals.arrows"),
    ("replay-cut-table", "replay", "cut_table", "cut_table/signals.parquet"),
    ("replay-bad-config", "replay", "bad_config", "bad_config/config.toml"),
    ("replay-rrd-folder", "replay", "rrd_folder", "rrd_folder/replay.rrd: is a folder"),
    ("replay-no-rows", "replay", "no_rows", "no_rows/signals.arrows: holds no samples"),
]


def _fill(items, w):
    return [str(a).replace("{w}", str(w)) for a in items]


def _one_line(code, lines, want_code, fragment):
    assert code == want_code, lines
    assert len(lines) == 1 and fragment in lines[0], lines


@pytest.mark.parametrize("overrides, code, fragment", [c[1:] for c in CASES],
                         ids=[c[0] for c in CASES])
def test_a_bad_configuration_is_one_line_and_leaves_no_folder(ws, capsys, tmp_path, overrides,
                                                              code, fragment):
    out = tmp_path / "out"
    fragment = fragment.replace("{w}", str(ws))
    got = duet(["run", EXP_A, *_fill(overrides, ws), "--out", out, *RUN], capsys)
    _one_line(*got, code, fragment)
    assert "experiment_a.toml" in got[1][0]
    assert not out.exists()  # nothing half-written that would refuse the next run


@pytest.mark.parametrize("name, code, fragment", [c[1:] for c in FILE_CASES],
                         ids=[c[0] for c in FILE_CASES])
def test_a_component_name_that_cannot_be_wired_is_refused(ws, capsys, name, code, fragment):
    _one_line(*duet(["validate", ws / name], capsys), code, fragment)


@pytest.mark.parametrize("args, code, fragment", [c[1:] for c in SWEEP_CASES],
                         ids=[c[0] for c in SWEEP_CASES])
def test_a_bad_sweep_is_one_line(ws, capsys, tmp_path, args, code, fragment):
    args = _fill(args, ws)
    if "--out" not in args:
        args += ["--out", str(tmp_path / "sweep")]
    _one_line(*duet(["sweep", ws / args[0], *args[1:], "--workers", "1", "--no-plots"],
                    capsys), code, fragment.replace("{w}", str(ws)))
    assert (ws / "a_file").read_text() == "mine"


@pytest.mark.parametrize("command, folder, fragment", [c[1:] for c in FOLDER_CASES],
                         ids=[c[0] for c in FOLDER_CASES])
def test_a_damaged_run_folder_is_named_by_plot_and_replay(ws, capsys, command, folder,
                                                          fragment):
    if command == "replay":
        pytest.importorskip("rerun")
    _one_line(*duet([command, ws / folder], capsys), 2, fragment)


def test_output_paths(ws, capsys, tmp_path, monkeypatch):
    """A name too long, replacing the current folder, a link to a run, ``--out .``."""
    cmd = ["run", EXP_A, *SHORT]
    code, lines = duet([*cmd, "--out", tmp_path / ("x" * 300), *RUN], capsys)
    _one_line(code, lines, 2, "File name too long")
    # a link to a run, replaced: the run goes where the link points, the link stays
    shutil.copytree(ws / "good", tmp_path / "target")
    (tmp_path / "link").symlink_to(tmp_path / "target")
    assert duet([*cmd, "--out", tmp_path / "link", "--overwrite", *RUN], capsys)[0] == 0
    assert (tmp_path / "link").is_symlink() and (tmp_path / "target" / "summary.json").exists()
    assert not (tmp_path / "link.previous").exists()
    assert not (tmp_path / "target.previous").exists()
    # --out . in a run folder with --overwrite: refused, the run there untouched
    before = {p.name: p.read_bytes() for p in (tmp_path / "target").iterdir() if p.is_file()}
    monkeypatch.chdir(tmp_path / "target")
    code, lines = duet([*cmd, "--out", ".", "--overwrite", *RUN], capsys)
    _one_line(code, lines, 2, "is the current folder")
    assert {p.name: p.read_bytes() for p in Path(".").iterdir() if p.is_file()} == before
    # --out . in an empty folder: the run is written there, its lock named after it
    (tmp_path / "empty").mkdir()
    monkeypatch.chdir(tmp_path / "empty")
    assert duet([*cmd, "--out", ".", *RUN], capsys)[0] == 0
    assert Path("summary.json").exists() and not (tmp_path / "..lock").exists()


def test_every_sweep_metric_is_a_figure_of_a_run_summary(ws):
    """The metrics a sweep accepts are what a run's summary.json holds (a misspelled one is
    refused above, not collected as a column of nulls)."""
    from orchestrator.sweep import DEFAULT_METRICS, METRICS

    summary = json.loads((ws / "good" / "summary.json").read_text())
    assert set(METRICS) <= set(summary) and set(DEFAULT_METRICS) <= set(METRICS)
