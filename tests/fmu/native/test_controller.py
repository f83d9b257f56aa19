"""controller.fmu from outside: its variables are mode mpc_neso_ac's plant signals, commands
and member parameters (the placement once); FMI 2 and 3 valid, free of Python and giving the
same numbers; a saved state repeats the ticks bit for bit; what it cannot hold refused.
(Its closed loop against Duet's runs: tests/orchestrator/test_controller_fmu.py.)"""

from __future__ import annotations

import subprocess
import tomllib
import zipfile
from pathlib import Path

import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu

from fixtures.fmi_host import Host
from fmu.components.placement import NAMES as PLACEMENT
from fmu.native.catalog import native_law
from fmu.native.controller import controller_law

from .controller_fmus import controller_fmu

MODE = Path(__file__).resolve().parents[3] / "configs" / "modes" / "mpc_neso_ac.toml"
KINDS = ("reference", "observer", "admittance", "mpc", "contact_qp")


@pytest.fixture(scope="module", params=[2, 3])
def fmu(request, tmp_path_factory):
    return controller_fmu(tmp_path_factory, request.param)


def _mode() -> dict:
    with open(MODE, "rb") as f:
        return tomllib.load(f)


def _start_text(v, x) -> str:
    """A start value as the model description writes it (FMI's true/false for booleans)."""
    if v.type == "boolean":
        return "true" if x else "false"
    return str(x) if v.type == "string" else repr(float(x))


def test_its_variables_are_the_plant_s_signals_commands_and_member_parameters(fmu):
    """Inputs: the plant outputs the mode connects; outputs: the plant inputs it drives, and
    every other member output as KIND.NAME; parameters: the four placement numbers once, the
    others as KIND.NAME with the component's start; 1 ms steps."""
    md = read_model_description(str(fmu))
    scalars = {v.name: v for v in md.modelVariables if v.name != "time"}
    by = {c: {n.split("[")[0] for n, v in scalars.items() if v.causality == c}
          for c in ("input", "output", "parameter")}
    conns = [(c["from"].split("."), c["to"].split(".")) for c in _mode()["connections"]]
    assert by["input"] == {o for (s, o), (t, _i) in conns if s == "plant" and t != "plant"}
    to_plant = {i for (s, _o), (t, i) in conns if t == "plant"}
    assert to_plant == {"qd_l", "qd_r"} and to_plant <= by["output"]
    params, outputs = set(PLACEMENT), set(to_plant)
    for kind in KINDS:
        for v in native_law(kind).variables:
            name = f"{kind}.{v.name}"
            if v.causality == "output" and name not in ("admittance.qd_l", "admittance.qd_r"):
                outputs.add(name)
            if v.causality == "parameter" and v.name not in PLACEMENT:
                params.add(name)
                starts = [v.start] if v.size == 1 else list(v.start)
                names = [name] if v.size == 1 else [f"{name}[{i + 1}]" for i in range(v.size)]
                for scalar, x in zip(names, starts, strict=True):
                    assert scalars[scalar].start == _start_text(v, x), (scalar, x)
    assert by["parameter"] == params and by["output"] == outputs
    assert md.defaultExperiment.stepSize == "0.001"
    home = native_law("contact_qp").variable("q_l").start
    assert [float(scalars[f"q_l[{i + 1}]"].start) for i in range(7)] == list(home)


def test_valid_and_free_of_python(fmu, tmp_path):
    """fmpy validates it; its library needs libc and libm alone and calls nothing of
    Python's."""
    assert validate_fmu(str(fmu)) == []
    with zipfile.ZipFile(fmu) as z:
        names = [n for n in z.namelist() if n.endswith("/controller.so")]
        assert len(names) == 1
        so = Path(z.extract(names[0], tmp_path))
    dynamic = subprocess.run(["readelf", "--dynamic", "--wide", str(so)], capture_output=True,
                             text=True, check=True).stdout
    needed = {line.split("[")[1].rstrip("]") for line in dynamic.splitlines()
              if "(NEEDED)" in line}
    assert needed <= {"libc.so.6", "libm.so.6"}, needed
    symbols = subprocess.run(["readelf", "--dyn-syms", "--wide", str(so)],
                             capture_output=True, text=True, check=True).stdout
    assert "Py" not in symbols and "python" not in symbols.lower()


#: a plant standing still with the box between the pads: pose, and 1.4 N of squeeze per pad
INPUTS = {"box_pose_cam": [0.30, 0.0, 0.30, 1.0, 0.0, 0.0, 0.0],
          "ft_l": [0.0, -1.4, 0.0, 0.0, 0.0, 0.0], "ft_r": [0.0, 1.4, 0.0, 0.0, 0.0, 0.0]}


def _ticks(host: Host, outs: list[str], first: int, last: int) -> list[list[float]]:
    got = []
    for n in range(first, last):
        host.step(n * 1e-3, 1e-3)
        got.append(host.get(outs))
    return got


def _started(path: Path) -> tuple[Host, list[str]]:
    host = Host(path)
    host.initialize(**{f"{n}[{i + 1}]": x for n, v in INPUTS.items() for i, x in enumerate(v)})
    outs = [v.name for v in host.md.modelVariables if v.causality == "output"]
    return host, outs


def test_a_restored_state_repeats_the_ticks_bit_for_bit(fmu):
    """Saved at tick 150 (mid-period of the MPC), ticks 150..249 (the MPC and the contact QP
    due at 200) repeat after a restore and after a serialized round trip."""
    host, outs = _started(fmu)
    _ticks(host, outs, 0, 150)
    saved = host.get_state()
    first = _ticks(host, outs, 150, 250)
    host.set_state(saved)
    assert _ticks(host, outs, 150, 250) == first
    host.set_state(host.deserialize(host.serialize(saved)))
    assert _ticks(host, outs, 150, 250) == first
    assert first[0] != first[-1]
    host.free()


def test_fmi2_and_fmi3_give_the_same_numbers(tmp_path_factory):
    got = []
    for version in (2, 3):
        host, outs = _started(controller_fmu(tmp_path_factory, version))
        got.append((outs, _ticks(host, outs, 0, 250)))
        host.free()
    assert got[0] == got[1]


def _tables(**changes) -> dict:
    t = _mode()
    for where, value in changes.items():
        section, name, key = where.split("__")
        t[section][name][key] = value
    return t


@pytest.mark.parametrize("tables, says", [
    (_tables(components__contact_qp__latency=0.02), "contact_qp has a latency"),
    (_tables(components__observer__period=0.1), "shows its outputs later than the next tick"),
    ({**_mode(), "connections": [{"from": "plant.q_l", "to": "admittance.q_l",
                                  "delay": 0.002}]}, "has a delay"),
    ({**_mode(), "simulation": {"order": ["mpc", "empc"]}}, "order names empc"),
    (_tables(components__mpc__period=0.1005), "not a whole multiple"),
])
def test_what_the_native_controller_cannot_hold_is_refused(tables, says):
    with pytest.raises(ValueError, match=says):
        controller_law(tables)


def test_a_bad_plant_signal_is_refused_in_the_member_s_words(fmu):
    """A camera pose that is no unit quaternion: the first member reading it (the observer,
    every tick) refuses the step, naming itself and showing the controller's input."""
    from fmpy.fmi1 import FMICallException

    host, _outs = _started(fmu)
    host.step(0.0, 1e-3)
    host.set({f"box_pose_cam[{i + 1}]": x for i, x in enumerate([0.3, 0, 0.3, 1.1, 0, 0, 0])})
    host.log.clear()
    with pytest.raises(FMICallException):
        host.step(1e-3, 1e-3)
    assert ("controller: observer: input box_pose must be a position and a unit quaternion "
            "(w, x, y, z), got [0.3, 0, 0.3, 1.1, 0, 0, 0]") in host.messages()
    host.free()


def test_duet_build_fmus_native_kind_controller_builds_it_alone(tmp_path, capsys):
    from fmpy import read_model_description

    from orchestrator.cli import main

    assert main(["build-fmus", "--native", "--kind", "controller", "--fmi", "2", "--out",
                 str(tmp_path)]) == 0
    assert [p.name for p in tmp_path.iterdir()] == ["controller.fmu"]
    d = read_model_description(str(tmp_path / "controller.fmu")).defaultExperiment
    assert (float(d.startTime), float(d.stopTime), float(d.stepSize)) == (0.0, 12.0, 0.001)
    assert "1 native FMUs" in capsys.readouterr().out
