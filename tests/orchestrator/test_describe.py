"""``duet describe``: what it lists is what the components declare and the modes wire; a
component made from ``--template`` runs in a built-in one's place."""

import importlib.util
import json
import os
import subprocess
import sys
import tomllib
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from fmu.components import BUILTIN

from .test_config import EXP_A, ROOT


def _duet(*args, cwd=ROOT):
    return subprocess.run([sys.executable, "-m", "orchestrator.cli", *map(str, args)],
                          cwd=cwd, capture_output=True, text=True, timeout=600,
                          env={**os.environ, "PYTHONPATH": str(ROOT)})


@pytest.fixture(scope="module")
def described():
    done = _duet("describe", "--json")
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout)


def test_every_builtin_kind_is_listed_as_it_declares_itself(described):
    assert set(described["kinds"]) == set(BUILTIN)
    for kind, d in described["kinds"].items():
        cls = BUILTIN[kind]
        assert d["period"] == cls.default_period
        mine = [v for v in cls.variables if v.causality != "parameter"]
        assert [(v["name"], v["causality"], v["size"], v["unit"]) for v in d["variables"]] == \
            [(v.name, v.causality, v.size, v.unit) for v in mine]
        params = {p["name"]: p for p in d["parameters"]}
        for v in cls.variables:
            if v.causality == "parameter":
                p = params[v.name]
                default = v.default()
                assert p["default"] == (list(default) if isinstance(default, tuple)
                                        else default), (kind, v.name)
                assert (p["unit"], p["doc"]) == (v.unit, v.description)
        for name in params:  # nothing listed that the kind would refuse
            table, _, sub = name.partition(".")
            if sub:
                assert kind == "empc" and sub in cls.tables()[table]
            else:
                assert name in {v.name for v in cls.variables}


def test_every_mode_is_listed_with_its_files_components_and_header(described):
    files = sorted((ROOT / "configs" / "modes").glob("*.toml"))
    assert set(described["modes"]) == {f.stem for f in files}
    for f in files:
        text = f.read_text()
        data = tomllib.loads(text)
        d = described["modes"][f.stem]
        assert [(c["name"], c["kind"]) for c in d["components"]] == \
            [(n, c["kind"]) for n, c in data["components"].items()]
        first = text.splitlines()[0].lstrip("# ")
        assert d["doc"].startswith(first)


def _main(capsys, *args):
    from orchestrator.cli import main

    code = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


def test_a_kind_a_mode_and_a_configuration_are_described_on_the_terminal(capsys):
    code, out, _ = _main(capsys, "describe", "mpc")
    assert code == 0 and "coupling_damping" in out and "100 ms" in out
    code, out, _ = _main(capsys, "describe", "ac")
    assert code == 0 and "constant_wrenches" in out
    code, out, _ = _main(capsys, "describe", EXP_A)
    assert code == 0
    t0 = next(ln for ln in out.splitlines() if ln.strip().startswith("t0 "))
    assert "1 *" in t0  # experiment A gives the reference's t0 = 1.0 s
    code, _, err = _main(capsys, "describe", "mpcc")
    assert code == 2 and len(err.strip().splitlines()) == 1


@pytest.mark.parametrize("where, field, listed", [
    ("mpc", "horizon", "coupling_damping"),
    ("empc", "foo", "contact"),
    ("empc", "mpc.horizonx", "v_max"),
], ids=["mpc", "empc", "empc.mpc"])
def test_an_unknown_parameter_names_the_kind_and_lists_the_known_ones(where, field, listed,
                                                                       capsys):
    mode = ["--mode", "empc_neso_ac"] if where == "empc" else []
    code, _, err = _main(capsys, "validate", EXP_A, *mode, "--set",
                         f"components.{where}.parameters.{field}=3")
    assert code == 2
    line = err.strip()
    assert len(line.splitlines()) == 1
    assert f"[components.{where}]" in line and f"{where}: unknown parameter(s)" in line
    assert field in line and listed in line and "Component" not in line


def _load_file(path):
    spec = importlib.util.spec_from_file_location(f"_t_{path.stem}", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_a_template_declares_exactly_its_kinds_variables(tmp_path):
    from orchestrator.template import write_template

    for kind in BUILTIN:
        path, build, use = write_template(kind, tmp_path)
        module = _load_file(path)
        cls = getattr(module, "My" + "".join(p.title() for p in kind.split("_")))
        assert cls.variables == BUILTIN[kind].variables, kind
        assert f"--component {path}" in build and f"my_{kind}.fmu" in use
    again = _duet("describe", "--template", "mpc", "--out", tmp_path)  # never over a file
    assert again.returncode == 2 and "exists already" in again.stderr


#: the constant wrenches law, written in the template's do_step (and its initial outputs)
LAW = '''        m, mu, g = self.param("mass"), self.param("mu"), self.param("gravity")
        w = np.array([0.0, -m * g / 2, -(mu * m * g / 2), 0.0, 0.0, 0.0])
        self._out = {"wrench_des_l": w.copy(), "wrench_des_r": w.copy()}
'''


def test_a_component_from_the_template_runs_in_place_of_the_builtin(tmp_path):
    """The README's path: template, fill the step, build, run in mode ac in place of the
    constant wrenches; the plant moves exactly as with the built-in component."""
    made = _duet("describe", "--template", "constant_wrenches", "--out", tmp_path)
    assert made.returncode == 0, made.stderr
    src = tmp_path / "my_constant_wrenches.py"
    text = src.read_text()
    stub = next(ln for ln in text.splitlines() if "raise NotImplementedError" in ln)
    start = next(ln for ln in text.splitlines() if "v.start_value()" in ln)
    src.write_text(text.replace(stub + "\n", LAW).replace(start + "\n", LAW))
    build = made.stdout.split("build it into an FMU with\n", 1)[1].splitlines()[0].split()
    assert build[:2] == ["duet", "build-fmus"]
    built = _duet(*build[1:])
    assert built.returncode == 0, built.stderr
    fmu = tmp_path / "my_constant_wrenches.fmu"
    assert fmu.is_file()
    short = ["--mode", "ac", "--set", "simulation.stop_time=0.3", "--no-plots",
             "--no-progress"]
    mine = _duet("run", EXP_A, *short, "--set", f'components.desired.fmu="{fmu}"',
                 "--out", tmp_path / "mine")
    assert mine.returncode == 0, mine.stderr
    theirs = _duet("run", EXP_A, *short, "--out", tmp_path / "builtin")
    assert theirs.returncode == 0, theirs.stderr
    a = pq.read_table(tmp_path / "mine" / "signals.parquet")
    b = pq.read_table(tmp_path / "builtin" / "signals.parquet")
    plant = [c for c in b.column_names if c.startswith(("plant.", "desired.", "time"))]
    assert len(plant) > 50 and a.select(plant).equals(b.select(plant))  # bit for bit


def test_a_configurations_execution_time_models_are_shown_as_given():
    from orchestrator import describe
    from orchestrator.config import load

    root = Path(__file__).resolve().parents[2]
    cfg = load(root / "configs" / "experiment_a.toml", "empc_neso_ac",
               ['components.empc.timing.execution={distribution = "uniform", low = 0.05, '
                'high = 0.1}', 'components.empc.timing.overrun="queue"'])
    lines = describe.config_lines(describe.describe_config(cfg))
    i = lines.index(next(x for x in lines if x.startswith("[components.empc]")))
    assert lines[i + 1] == ('  execution time: execution = {distribution = "uniform", '
                            'low = 0.05, high = 0.1}, overrun = "queue"')
    cfg = load(root / "configs" / "experiment_a.toml", None,
               ["simulation.order_timing.execution=0.0764"])
    lines = describe.config_lines(describe.describe_config(cfg))
    assert "[simulation.order_timing] of mpc, contact_qp: execution = 0.0764" in lines
