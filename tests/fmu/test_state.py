"""Issue 13, defect 5: state save and restore (getFMUstate / setFMUstate, serialization;
Component.get_state / set_state in-process).

Save, step, restore, step again: the controllers repeat their outputs bit for bit; the
plant repeats them to round-off (its FCL broad phase keeps a history that no API reads,
plant_dart.Plant.get_state), within 1e-9 over 1 s of the held box, and two restores of one
state repeat each other bit for bit.
"""

import copy

import numpy as np
import pytest

from fixtures.fmi_host import Host
from fmu.components import BUILTIN
from fmu.export.build import KINDS
from orchestrator.config import load
from orchestrator.run import build_master

from .test_export import ROOT

PLANT_TOL = 1e-9


def _inputs(md, k: int) -> dict:
    """Deterministic, slowly varying inputs: each input's start plus a small wave (pose
    inputs only in their position, so they stay poses)."""
    out = {}
    for i, v in enumerate(md.modelVariables):
        if v.causality != "input":
            continue
        start = float(v.start)
        quat = v.name.startswith("box_pose[") and int(v.name[9:-1]) > 3
        out[v.name] = start if quat else start + 1e-2 * np.sin(0.05 * k + 0.7 * i)
    return out


def _run(host: Host, k0: int, n: int, h: float, outs: list) -> list:
    rows = []
    for k in range(k0, k0 + n):
        host.set(_inputs(host.md, k))
        host.step(k * h, h)
        rows.append(host.get(outs))
    return rows


def _steps(kind: str) -> tuple[int, int]:
    """(steps before the save, steps after it)."""
    return {"plant": (200, 1000), "mpc": (10, 20), "contact_qp": (10, 20),
            "empc": (5, 10)}.get(kind, (50, 100))


#: FMI 3 of the kinds whose steps are heavy (DART, the QPs) in the slow suite; the FMI 3
#: state path runs in make test with the other kinds and the held-box test below
HEAVY = ("plant", "mpc", "contact_qp", "empc")


@pytest.mark.parametrize("kind, version", [
    (k, v) if v == 2 or k not in HEAVY else pytest.param(k, v, marks=pytest.mark.slow)
    for k in KINDS for v in (2, 3)])
def test_save_step_restore_step_repeats_the_run(fmus, version, kind):
    path = fmus[version] / f"{kind}.fmu"
    host = Host(path, "saved")
    outs = [v.name for v in host.md.modelVariables
            if v.causality == "output" and v.type in ("Real", "Float64")]
    h = BUILTIN[kind].default_period
    k0, n = _steps(kind)
    host.initialize()
    _run(host, 0, k0, h, outs)
    state = host.get_state()
    at_save = host.get(outs)
    first = np.array(_run(host, k0, n, h, outs))
    host.set_state(state)
    again = np.array(_run(host, k0, n, h, outs))
    blob = host.serialize(state)
    host.set_state(host.deserialize(blob))
    third = np.array(_run(host, k0, n, h, outs))
    # An uninterrupted instance, and another instance that takes the serialized state.
    plain = Host(path, "plain")
    plain.initialize()
    uninterrupted = np.array(_run(plain, 0, k0 + n, h, outs)[k0:])
    other = Host(path, "other")  # restored before anything was computed
    other.enter_initialization()
    other.set_state(other.deserialize(blob))
    other.fmu.exitInitializationMode()
    assert other.get(outs) == at_save  # the outputs of the saved point, not initial ones
    moved = np.array(_run(other, k0, n, h, outs))
    for x in (host, plain, other):
        x.free()
    assert np.all(np.isfinite(first))
    np.testing.assert_array_equal(first, uninterrupted)  # saving changes nothing
    if kind == "plant":
        err = np.max(np.abs(again - first))
        assert err <= PLANT_TOL
        np.testing.assert_array_equal(third, again)  # one state, two restores
        np.testing.assert_array_equal(moved, again)
    else:
        np.testing.assert_array_equal(again, first)
        np.testing.assert_array_equal(third, first)
        np.testing.assert_array_equal(moved, first)
    if kind not in ("contact_qp", "estimator", "reference"):  # (memoryless; estimator: window 0)
        assert not np.array_equal(first[0], first[-1])  # the run went somewhere
    caps = host.capabilities()  # and the model description says so
    assert caps["get_set"] and caps["serialize"]


@pytest.mark.parametrize("version", [2, 3])
def test_a_state_restores_parameters_before_initialization_ends(fmus, version):
    """A state saved in initialization mode (nothing computed yet) brings back the
    parameter values it had."""
    host = Host(fmus[version] / "observer.fmu")
    host.enter_initialization()
    host.set({"release_height": 0.0})
    state = host.get_state()
    host.set({"release_height": 0.5})
    host.set_state(state)
    host.fmu.exitInitializationMode()
    assert host.get(["release_height"]) == [0.0]
    host.free()


class _Recorder:
    """Wraps a component's do_step: the inputs it stepped with and its outputs after."""

    def __init__(self, comp):
        self.comp, self.rows, self._step = comp, [], comp.do_step
        comp.do_step = self

    def __call__(self, t, h):
        inputs = copy.deepcopy(self.comp.inputs)
        self._step(t, h)
        self.rows.append((t, h, inputs, copy.deepcopy(self.comp.get_outputs())))

    def replay(self):
        """Steps with the recorded inputs; the largest difference to the recorded outputs."""
        worst = 0.0
        for t, h, inputs, outputs in self.rows:
            self.comp.set_inputs(inputs)
            self._step(t, h)
            got = self.comp.get_outputs()
            worst = max([worst] + [float(np.max(np.abs(np.asarray(got[k]) - outputs[k])))
                                   for k in outputs])
        return worst


def test_in_process_the_held_box_and_its_controllers_repeat_after_a_restore():
    """Experiment A's closed loop to 1.2 s (the box lifted 2 cm and held), every component's
    state saved, 1 s on; then each component restored and stepped with the inputs it had."""
    cfg = load(ROOT / "configs" / "experiment_a.toml")
    m = build_master(cfg)
    m.initialize()
    m.run(1200)
    plant = m.slots["plant"].component
    z0 = plant.plant.p.box_position[2]
    assert plant.get_outputs()["box_pos"][2] > z0 + 0.015  # lifted
    states = {n: s.component.get_state() for n, s in m.slots.items()}
    rec = {n: _Recorder(s.component) for n, s in m.slots.items()}
    m.run(1000)
    assert plant.get_outputs()["dropped"][0] == 0.0  # held all along
    assert len(rec["plant"].rows) == 1000 and len(rec["mpc"].rows) == 10
    errors = {}
    for name, r in rec.items():
        r.comp.set_state(states[name])
        errors[name] = r.replay()
    assert errors.pop("plant") <= PLANT_TOL
    assert errors == {n: 0.0 for n in errors}  # the controllers: bit for bit
    # one state, two restores: the plant too, bit for bit
    first = [copy.deepcopy(plant.get_outputs())]
    plant.set_state(states["plant"])
    assert rec["plant"].replay() <= PLANT_TOL
    again = plant.get_outputs()
    plant.set_state(states["plant"])
    rec["plant"].replay()
    for k, v in plant.get_outputs().items():
        np.testing.assert_array_equal(v, again[k])
    assert first


def test_a_state_of_another_component_or_other_fixed_parameters_is_refused():
    a = BUILTIN["observer"]()
    a.setup({})
    a.initialize()
    b = BUILTIN["admittance"]()
    b.setup({})
    b.initialize()
    with pytest.raises(ValueError, match="not a state of this component"):
        a.set_state(b.get_state())
    c = BUILTIN["observer"]()
    c.setup({"mass": 0.5})
    c.initialize()
    with pytest.raises(ValueError, match="fixed parameter"):
        c.set_state(a.get_state())
    # tunable ones are taken: the admittance's damping comes back with the state
    b.tune({"B": [100.0] * 6})
    s = b.get_state()
    b.tune({"B": [150.0] * 6})
    b.set_state(s)
    assert b.ctrl["l"].p.B == (100.0,) * 6


@pytest.mark.parametrize("version", [2, 3])
def test_the_plant_fmu_holding_the_box_repeats_after_a_restore(fmus, version):
    """The plant FMU, set up as experiment A's plant and driven by the joint commands of
    experiment A's in-process closed loop: saved at 1.2 s (the box lifted and held), 1 s on,
    restored, the same 1 s again: within 1e-9 of the first second, the box held."""
    import json

    from orchestrator.config import component_parameters

    cfg = load(ROOT / "configs" / "experiment_a.toml")
    m = build_master(cfg)
    m.initialize()
    rec = _Recorder(m.slots["plant"].component)
    m.run(2200)
    params = component_parameters(cfg, cfg.data["components"]["plant"])
    host = Host(fmus[version] / "plant.fmu")
    values = {"seed": params.pop("seed"), "parameters": json.dumps(
        {"events": params.pop("events")})}
    for k, v in params.items():
        if isinstance(v, list):
            values.update({f"{k}[{i + 1}]": x for i, x in enumerate(v)})
        else:
            values[k] = v
    host.enter_initialization()
    host.set(values)
    host.fmu.exitInitializationMode()
    outs = [v.name for v in host.md.modelVariables if v.causality == "output"]

    def run(rows):
        got = []
        for t, h, inputs, _out in rows:
            host.set({f"{n}[{i + 1}]": x for n, v in inputs.items() for i, x in enumerate(v)})
            host.step(t, h)
            got.append(host.get(outs))
        return np.array(got)

    def scalar(o, name):
        var, _, i = name.partition("[")
        return np.ravel(o[var])[int(i[:-1]) - 1 if i else 0]

    before = run(rec.rows[:1200])
    recorded = np.array([[scalar(o, n) for n in outs] for *_x, o in rec.rows[:1200]])
    np.testing.assert_array_equal(before, recorded)  # the FMU is the in-process plant
    state = host.get_state()
    first = run(rec.rows[1200:])
    host.set_state(state)
    again = run(rec.rows[1200:])
    z = outs.index("box_pos[3]")
    assert first[0, z] > 0.30 + 0.015 and first[:, outs.index("dropped")].max() == 0.0
    assert np.max(np.abs(again - first)) <= PLANT_TOL
    host.free()
