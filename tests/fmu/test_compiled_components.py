"""The reference, observer and admittance components, each step one compiled casadi call,
replayed on experiment A's recorded inputs (tests/fmu/data, written by ``python
bench/experiment_a_inputs.py tests/fmu/data/experiment_a_inputs.npz --seconds 6 --every 8``)
against readable numpy steps built from the laws' numpy references, not from the
components' casadi functions. Observed: the observer within 2.3e-16 of numpy, the
admittance within 7.2e-15 (f_measured; qdot within 7e-16), the reference bit-equal."""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pytest

from controller.admittance import (
    Admittance,
    AdmittanceParams,
    damped_pinv_velocity,
    sensor_reference_twist,
)
from controller.box_model import GRAVITY
from controller.kinematics import gen3_urdf_path, load_chain
from controller.observer import NESO, ESOParams
from controller.reference import Ramp, RampSum
from controller.spatial import quat_to_matrix
from fmu.components.admittance import AdmittanceComponent
from fmu.components.geometry import ArmModels
from fmu.components.observer import TOOL_MASS, ObserverComponent
from fmu.components.reference import ReferenceComponent

DATA = np.load(Path(__file__).parent / "data" / "experiment_a_inputs.npz")
REF_PARAMS = {"start": [0.30, 0.0, 0.30], "end": [0.72, 0.0, 0.33], "speed": [0.4, 0.0, 0.1],
              "t0": 1.0, "lift": 0.02, "lift_start": 0.3}
CHAIN = load_chain(gen3_urdf_path(), "base_link", "end_effector_link")
TOL = 1e-12


def inputs_of(name: str, i: int) -> dict:
    return {k.split(".", 1)[1]: DATA[k][i] for k in DATA.files if k.startswith(name + ".")}


def component(cls, params=None):
    c = cls()
    c.setup(params or {})
    c.initialize()
    return c


class NumpyObserver:
    """The observer component's step in numpy: release rule (one-sided on the table), known
    force, NESO (eq. 7)."""

    def __init__(self, release_height=0.005):
        self.neso = NESO(ESOParams(mass=0.28 + TOOL_MASS))
        self.z_first, self.released, self.h = None, False, release_height

    def step(self, pose, f_applied):
        y, R = pose[:3], quat_to_matrix(pose[3:])
        if self.z_first is None:
            self.neso.reset(y0=y)
            self.z_first = y[2]
        self.released = self.released or y[2] - self.z_first >= self.h
        f_w = R @ f_applied + 0.28 * GRAVITY
        self.neso.update_reference(y, f_w, self.released)
        if not self.released:  # on the table: at rest, only a downward force is the box's
            self.neso.z[2] = [0.0, 0.0, min(-f_w[2] / self.neso.p.mass, 0.0)]
        return {"f_e": self.neso.force_body(R), "f_e_world": self.neso.force_world,
                "x_est": np.concatenate([self.neso.position, R.T @ self.neso.velocity]),
                "released": np.array([float(self.released)])}


class NumpyAdmittance:
    """Both arms' step in numpy: FK, eq. 22 twist, eq. 23-24, eq. 25, speed limits."""

    def __init__(self, p: AdmittanceParams, bases=None):
        self.p = p
        self.adm = {s: Admittance(p) for s in "lr"}
        self.bases = bases or {s: ArmModels().base[s] for s in "lr"}  # T_wb per arm

    def step(self, inp):
        R_wb = quat_to_matrix(inp["box_pose"][3:])
        p_wb = inp["box_pose"][:3]
        out, f_w = {}, np.zeros(3)
        for s in "lr":
            q = inp[f"q_{s}"]
            T, J = CHAIN.fk(q), CHAIN.jacobian(q)
            T_ws = self.bases[s] @ T
            R_ws, p_ws = T_ws[:3, :3], T_ws[:3, 3]
            f_w -= R_ws @ inp[f"ft_{s}"][:3]
            td = sensor_reference_twist(R_wb.T @ inp["v_ref"], np.zeros(3), R_wb.T @ R_ws,
                                        R_wb.T @ (p_ws - p_wb))
            tw = self.adm[s].step(inp[f"ft_{s}"], inp[f"wrench_des_{s}"], td)
            R_bw = self.bases[s][:3, :3].T  # J is in the arm's base frame: world twist rotated
            qd = damped_pinv_velocity(J, np.concatenate([R_bw @ R_ws @ tw[:3],
                                                         R_bw @ R_ws @ tw[3:]]),
                                      self.p.damping_max, self.p.manipulability_threshold)
            out[f"qd_{s}"] = qd / max(1.0, np.max(np.abs(qd) / self.p.joint_velocity_limits))
        out["f_measured"] = R_wb.T @ f_w
        return out


def _close(got, want, what):
    for k, v in want.items():
        np.testing.assert_allclose(got[k], v, rtol=0, atol=TOL, err_msg=f"{what}: {k}")


def test_the_observer_step_equals_numpy_on_experiment_a():
    c, ref = component(ObserverComponent), NumpyObserver()
    for i in range(len(DATA["t"])):
        inp = inputs_of("observer", i)
        c.set_inputs(inp)
        c.do_step(DATA["t"][i], 1e-3)
        _close(c.get_outputs(), ref.step(inp["box_pose"], inp["f_applied"]), f"step {i}")
    assert c.get_outputs()["released"][0] == 1.0  # the replay crosses the lift-off


def test_the_admittance_step_equals_numpy_on_experiment_a():
    c = component(AdmittanceComponent)
    ref = NumpyAdmittance(AdmittanceParams(joint_velocity_limits=tuple(CHAIN.velocity_limits)))
    for i in range(len(DATA["t"])):
        inp = inputs_of("admittance", i)
        c.set_inputs(inp)
        c.do_step(DATA["t"][i], 1e-3)
        _close(c.get_outputs(), ref.step(inp), f"step {i}")
        if i == 300:  # a tuned damping: a new input value, the law's memory kept
            c.tune({"B": [150.0] * 6})
            for a in ref.adm.values():
                a._B = np.full(6, 150.0)


def test_the_admittance_step_with_pitched_bases_equals_numpy():
    """A placement with a pitch: the bases' rotation enters the forward kinematics, the
    measured force and the pseudo-inverse's twist (the numpy path rotates world twists back
    into each base frame)."""
    scene = {"base_offset": 0.42, "base_x": 0.02, "base_z": 0.12, "base_pitch": 0.15}
    c = component(AdmittanceComponent, scene)
    a = scene["base_pitch"]
    bases = {}
    for s, y in (("l", 0.42), ("r", -0.42)):
        T = np.eye(4)
        T[:3, :3] = [[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]]
        T[:3, 3] = (0.02, y, 0.12)
        bases[s] = T
    ref = NumpyAdmittance(AdmittanceParams(joint_velocity_limits=tuple(CHAIN.velocity_limits)),
                          bases)
    flat = component(AdmittanceComponent)
    moved = False
    for i in range(0, 400):
        inp = inputs_of("admittance", i)
        for comp in (c, flat):
            comp.set_inputs(inp)
            comp.do_step(DATA["t"][i], 1e-3)
        _close(c.get_outputs(), ref.step(inp), f"step {i}")
        moved |= np.max(np.abs(c.get_outputs()["qd_l"] - flat.get_outputs()["qd_l"])) > 1e-6
    assert moved  # the pitch changes the commands


def test_the_reference_equals_the_numpy_ramps():
    c = component(ReferenceComponent, REF_PARAMS)
    a, T, D = 1.0, 0.7, 0.02  # the lift: 2 cm over 0.3-1 s, its cruise speed to end at t0
    rise = Ramp((0, 0, 0), (0, 0, D), (0, 0, (a * T - np.sqrt((a * T) ** 2 - 4 * a * D)) / 2),
                0.3, a)
    ramp = RampSum((0.30, 0.0, 0.30), (rise, Ramp((0.30, 0.0, 0.30), (0.72, 0.0, 0.33),
                                                  (0.4, 0.0, 0.1), 1.0, a)))
    for t in DATA["t"][::5]:
        c.do_step(t, 1e-3)
        out = c.get_outputs()
        p, v = ramp.sample(t + 1e-3)
        _close(out, {"p_ref": p, "v_ref": v,
                     "preview": ramp.preview(t + 1e-3, 10, 0.1).reshape(-1)}, f"t = {t}")


def test_the_preview_is_computed_only_when_read_and_for_its_own_step():
    c = component(ReferenceComponent, REF_PARAMS)
    calls = []
    real = c._preview_at
    c._preview_at = lambda t: calls.append(t) or real(t)
    c.do_step(1.0, 1e-3)
    first = c.get_outputs()
    for k in range(1, 50):
        c.do_step(1.0 + k * 1e-3, 1e-3)
    assert calls == []  # fifty steps, nobody read the preview
    want = c.ramp.preview(1.001, 10, 0.1).reshape(-1)
    np.testing.assert_allclose(first["preview"], want, rtol=0, atol=TOL)  # its step's time
    assert calls == [1.001]
    first["preview"]
    assert len(calls) == 1  # computed once
    assert set(first) == {"p_ref", "v_ref", "preview"} and len(first) == 3
    saved = copy.deepcopy(first)
    assert isinstance(saved, dict) and set(saved) == {"p_ref", "v_ref", "preview"}


def _replay(c, name, steps, out_key):
    got = []
    for i in steps:
        c.set_inputs(inputs_of(name, i))
        c.do_step(DATA["t"][i], 1e-3)
        got.append(np.array(c.get_outputs()[out_key]))
    return np.array(got)


@pytest.mark.parametrize("cls,name,key", [(ObserverComponent, "observer", "f_e"),
                                          (AdmittanceComponent, "admittance", "qd_l")])
def test_outputs_are_never_changed_by_later_steps(cls, name, key):
    c = component(cls)
    c.set_inputs(inputs_of(name, 100))
    c.do_step(0.0, 1e-3)
    out = c.get_outputs()
    kept = {k: np.array(v) for k, v in out.items()}
    _replay(c, name, range(101, 110), key)
    for k, v in kept.items():
        np.testing.assert_array_equal(out[k], v)


@pytest.mark.parametrize("cls,name,key", [(ObserverComponent, "observer", "x_est"),
                                          (AdmittanceComponent, "admittance", "qd_r")])
def test_a_restored_state_repeats_the_steps(cls, name, key):
    c = component(cls)
    _replay(c, name, range(0, 200), key)
    s = c.get_state()
    first = _replay(c, name, range(200, 260), key)
    c.set_state(s)
    np.testing.assert_array_equal(_replay(c, name, range(200, 260), key), first)
    fresh = component(cls)
    fresh.set_state(s)
    np.testing.assert_array_equal(_replay(fresh, name, range(200, 260), key), first)


@pytest.mark.parametrize("h", [2e-3, 5e-3])
def test_a_long_step_takes_h_over_period_updates_with_the_inputs_held(h):
    n = round(h / 1e-3)
    a, b = component(ObserverComponent), component(ObserverComponent)
    c, d = component(AdmittanceComponent), component(AdmittanceComponent)
    for i in range(0, 300, 7):
        for comp, name in ((a, "observer"), (c, "admittance")):
            comp.set_inputs(inputs_of(name, i))
            comp.do_step(0.0, h)
        for comp, name in ((b, "observer"), (d, "admittance")):
            comp.set_inputs(inputs_of(name, i))
            for _ in range(n):
                comp.do_step(0.0, 1e-3)
        np.testing.assert_array_equal(a.get_outputs()["x_est"], b.get_outputs()["x_est"])
        np.testing.assert_array_equal(c.get_outputs()["qd_l"], d.get_outputs()["qd_l"])


@pytest.mark.parametrize("cls,name", [(ObserverComponent, "observer"),
                                      (AdmittanceComponent, "admittance")])
@pytest.mark.parametrize("pose", [[0.3, 0, 0.3, 1.0, 0.1, 0, 0], [np.nan, 0, 0.3, 1, 0, 0, 0],
                                  [0.3, 0, np.inf, 1, 0, 0, 0]])
def test_a_bad_pose_is_named_and_the_step_discarded(cls, name, pose):
    c = component(cls)
    _replay(c, name, range(0, 20), "f_e" if name == "observer" else "qd_l")
    s = c.get_state()
    c.set_inputs({**inputs_of(name, 20), "box_pose": np.array(pose)})
    with pytest.raises(ValueError, match=f"{name}: input box_pose must be a position and a "
                                         "unit quaternion"):
        c.do_step(0.0, 1e-3)
    _same(c.get_state()["law"], s["law"])  # the failed step changed nothing


def _same(a, b):
    if isinstance(a, dict):
        assert a.keys() == b.keys()
        for k in a:
            _same(a[k], b[k])
    else:
        np.testing.assert_array_equal(a, b)


def test_a_bad_applied_force_is_named():
    c = component(ObserverComponent)
    c.set_inputs({**inputs_of("observer", 0), "f_applied": np.array([0.0, np.nan, 1.0])})
    with pytest.raises(ValueError, match="observer: applied force must be 3 finite values"):
        c.do_step(0.0, 1e-3)


def test_inputs_of_another_shape_or_kind_still_get_the_clear_errors():
    c = component(AdmittanceComponent)
    with pytest.raises(ValueError, match="input 'q_l' needs 7 values, got 6"):
        c.set_inputs({"q_l": np.zeros(6)})
    with pytest.raises(ValueError, match="no variable 'q_x'"):
        c.set_inputs({"q_x": np.zeros(7)})
    c.set_inputs({"q_l": [0.1] * 7})  # a list goes through the general conversion
    np.testing.assert_array_equal(c.inputs["q_l"], np.full(7, 0.1))


def test_tuning_changes_an_input_of_the_same_compiled_function():
    c = component(AdmittanceComponent)
    f = c._f
    c.tune({"M": [2.0] * 6, "K": [10.0] * 6})
    assert c._f is f and c.ctrl["l"].p.M == (2.0,) * 6
    np.testing.assert_array_equal(f.input("M"), np.full(6, 2.0))


@pytest.mark.parametrize("cls,name,key", [(ObserverComponent, "observer", "x_est"),
                                          (AdmittanceComponent, "admittance", "qd_l"),
                                          (ReferenceComponent, "reference", "preview")])
def test_interpreted_components_give_the_compiled_outputs(cls, name, key, monkeypatch):
    steps = range(0, 750, 3)
    compiled = _replay(component(cls, REF_PARAMS if name == "reference" else None), name,
                       steps, key)
    monkeypatch.setenv("DUET_CODEGEN", "interpreted")
    c = component(cls, REF_PARAMS if name == "reference" else None)
    assert all(f.f.class_name() != "External" for f in vars(c).values()
               if hasattr(f, "evaluate"))  # casadi's interpreter evaluates them
    np.testing.assert_array_equal(_replay(c, name, steps, key), compiled)


def test_compiled_components_call_compiled_libraries():
    from controller import codegen
    if codegen.compiler() is None:
        pytest.skip("no C compiler on this machine")
    for cls in (ObserverComponent, AdmittanceComponent, ReferenceComponent):
        c = component(cls)
        assert all(f.f.class_name() == "External" for f in vars(c).values()
                   if hasattr(f, "evaluate"))


def test_inputs_replaced_behind_set_inputs_reach_the_step():
    """An FMU slave writes its input scalars into ``component.inputs`` directly."""
    a, b = component(ObserverComponent), component(ObserverComponent)
    for i in range(0, 200, 5):
        inp = inputs_of("observer", i)
        a.set_inputs(inp)
        b.inputs.update({k: np.array(v) for k, v in inp.items()})
        for c in (a, b):
            c.do_step(0.0, 1e-3)
        np.testing.assert_array_equal(a.get_outputs()["x_est"], b.get_outputs()["x_est"])
    c = component(AdmittanceComponent)
    c.set_inputs({"v_ref": np.array([1, 2, 3])})  # integers: the general conversion
    assert c.inputs["v_ref"].dtype == float and list(c.inputs["v_ref"]) == [1.0, 2.0, 3.0]
