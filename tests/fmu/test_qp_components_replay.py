"""The MPC and contact-QP components on experiment A's recorded inputs (issue #14: compiled
QP data and geometry, a kept DAQP model): the outputs the components gave before it
(recorded by tools/record_component_inputs.py at the commit in the file), the second
backend ProxQP, the KKT conditions of each MPC QP, the force balance of the desired
readings, bit-identical reruns and restores, and outputs that are never written again."""

import numpy as np
import pytest

from controller.spatial import quat_to_matrix
from fixtures.recorded import component, recorded, replay, stacked
from fmu.components.geometry import ArmModels

from ..controller.qp_fixture import VIOLATION, stationarity, violation


@pytest.mark.parametrize("kind, names, tol", [
    ("mpc", ("f_body",), 1e-9),  # seen: 3.6e-15 N
    ("contact_qp", ("wrench_des_l", "wrench_des_r"), 1e-9),  # seen: 1.5e-13 N
])
def test_the_components_give_what_they_gave_before_issue_14(kind, names, tol):
    inputs, before = recorded(kind)
    outs = replay(component(kind), inputs)
    for name in names:
        np.testing.assert_allclose(stacked(outs, name), before[name], rtol=0, atol=tol)
    for name in set(before) - set(names):  # the flags: solved, unsolved, saturated
        np.testing.assert_array_equal(stacked(outs, name), before[name])


def test_the_mpc_answers_are_the_optimum_of_each_qp():
    """KKT conditions evaluated directly (qp_fixture) at the plan whose first input is the
    published f_body, on each step's QP."""
    inputs, _ = recorded("mpc")
    c = component("mpc")
    worst = []
    for i, x in enumerate(inputs):
        c.set_inputs(x)
        qp = {k: np.array(v) for k, v in c.condensed().items()}
        state = c.mpc.get_state()
        plan = c.mpc.solve_condensed(qp).plan.ravel()
        c.mpc.set_state(state)
        c.do_step(0.1 * i, 0.1)
        np.testing.assert_array_equal(plan[:3], c.get_outputs()["f_body"])
        worst.append((violation(qp, plan), stationarity(qp, plan)))
    assert max(v for v, _ in worst) <= VIOLATION and max(s for _, s in worst) <= 1e-12


@pytest.mark.parametrize("model", ["admittance", "free_mass"])
def test_constrained_mpc_steps_are_solved_by_daqp_and_agree_with_proxqp(model):
    """With 0.8 m/s more velocity in the estimate the rate rows (or the velocity bounds)
    bind: those steps go to DAQP, the others take the unconstrained minimizer; ProxQP, which
    solves every step, publishes the same f_body, and each answer meets the KKT conditions."""
    inputs, _ = recorded("mpc")
    pushed = [{**x, "x_est": x["x_est"] + [0.0, 0.0, 0.0, 0.8, 0.0, 0.0]}
              for x in inputs[::6]]
    c, statuses = component("mpc", {"model": model}), set()
    prox = replay(component("mpc", {"model": model, "backend": "proxsuite"}), pushed)
    for i, (x, p) in enumerate(zip(pushed, prox, strict=True)):
        c.set_inputs(x)
        qp = {k: np.array(v) for k, v in c.condensed().items()}
        state = c.mpc.get_state()
        res = c.mpc.solve_condensed(qp)
        c.mpc.set_state(state)
        c.do_step(0.1 * i, 0.1)
        statuses.add(res.status)
        assert violation(qp, res.plan.ravel()) <= VIOLATION
        assert stationarity(qp, res.plan.ravel()) <= 1e-12
        np.testing.assert_allclose(c.get_outputs()["f_body"], p["f_body"], rtol=0, atol=1e-6)
    assert "DAQP_EXIT_1" in statuses


@pytest.mark.parametrize("kind, names, tol", [
    ("mpc", ("f_body",), 1e-6),
    ("contact_qp", ("wrench_des_l", "wrench_des_r"), 1e-6),
])
def test_proxqp_gives_the_same_outputs(kind, names, tol):
    inputs, _ = recorded(kind)
    daqp = replay(component(kind), inputs)
    prox = replay(component(kind, {"backend": "proxsuite"}), inputs)
    for name in names:
        np.testing.assert_allclose(stacked(prox, name), stacked(daqp, name), rtol=0, atol=tol)


def test_the_desired_readings_balance_the_demand():
    """Minus each reading's force, rotated into {b} by the sensor pose (numpy kinematics),
    is what that pad pushes on the box; both together are the MPC's f_body."""
    inputs, _ = recorded("contact_qp")
    arms = ArmModels()
    outs = replay(component("contact_qp"), inputs)
    for x, out in zip(inputs, outs, strict=True):
        R_wb = quat_to_matrix(x["box_pose"][3:])
        total = sum(R_wb.T @ arms.sensor(s, x[f"q_{s}"])[:3, :3] @ -out[f"wrench_des_{s}"][:3]
                    for s in ("l", "r"))
        np.testing.assert_allclose(total, x["f_body"], rtol=0, atol=1e-9)


@pytest.mark.parametrize("kind", ["mpc", "contact_qp"])
def test_reruns_and_restores_are_bit_identical(kind):
    inputs, _ = recorded(kind)
    first = replay(component(kind), inputs)
    again = replay(component(kind), inputs)
    c = component(kind)
    replay(c, inputs[:60])
    saved = c.get_state()
    tail = replay(c, inputs, 60)
    restored = component(kind)
    restored.set_state(saved)
    for a, b in zip(first, again, strict=True):
        assert all(np.array_equal(a[k], b[k]) for k in a)
    for a, b in zip(tail, replay(restored, inputs, 60), strict=True):
        assert all(np.array_equal(a[k], b[k]) for k in a)
    for a, b in zip(first[60:], tail, strict=True):
        assert all(np.array_equal(a[k], b[k]) for k in a)


@pytest.mark.parametrize("kind", ["mpc", "contact_qp"])
def test_outputs_are_never_written_after_they_are_returned(kind):
    inputs, _ = recorded(kind)
    c = component(kind)
    kept, copies = [], []
    for i, x in enumerate(inputs[:30]):
        c.set_inputs(x)
        c.do_step(0.1 * i, 0.1)
        kept.append(c.get_outputs())
        copies.append({k: np.array(v, copy=True) for k, v in kept[-1].items()})
    for a, b in zip(kept, copies, strict=True):
        assert all(np.array_equal(a[k], b[k]) for k in b)


def test_one_compiled_grasp_function_serves_tuned_friction():
    """New mu and bounds reach the compiled rows as inputs: the component's wrenches equal
    the law solving the grasp the numpy geometry finds (grasp_in_box) with those values."""
    from controller.contact_qp import ContactQP, ContactQPParams
    from fmu.components.geometry import desired_readings, grasp_in_box

    inputs, _ = recorded("contact_qp")
    c = component("contact_qp")
    fn = c._grasp.f
    c.tune({"mu": 0.3, "f_upper": 9.0, "margin": 0.8})
    assert c._grasp.f is fn  # the same library
    law = ContactQP(ContactQPParams(mu=0.3, f_upper=9.0, margin=0.8))
    for x in inputs[::15]:
        c.set_inputs(x)
        c.do_step(0.0, 0.1)
        g, sensors = grasp_in_box(c.arms, x["box_pose"], x["q_l"], x["q_r"], c.pad_size)
        want = desired_readings(g, law.solve(x["f_body"], g).forces, sensors)
        for s in ("l", "r"):
            np.testing.assert_allclose(c.get_outputs()[f"wrench_des_{s}"],
                                       want[f"wrench_des_{s}"], rtol=0, atol=1e-9)


@pytest.mark.parametrize("kind, name, value, message", [
    ("mpc", "box_pose", [0.3, 0.0, 0.3, 1.1, 0.0, 0.0, 0.0], "unit quaternion"),
    ("mpc", "x_est", [np.nan, 0, 0, 0, 0, 0], "non-finite value in x_est"),
    ("contact_qp", "box_pose", [np.inf, 0.0, 0.3, 1.0, 0.0, 0.0, 0.0], "unit quaternion"),
    ("contact_qp", "q_l", [0, 0, np.nan, 0, 0, 0, 0], "non-finite value in f_body, q_l"),
])
def test_bad_inputs_are_named(kind, name, value, message):
    inputs, _ = recorded(kind)
    c = component(kind)
    c.set_inputs({**inputs[0], name: np.array(value, float)})
    with pytest.raises(ValueError, match=message):
        c.do_step(0.0, 0.1)
