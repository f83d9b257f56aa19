"""A component whose QP is not solved keeps its last solved outputs and says so (issue 12):
the MPC replaying a recorded problem ProxQP fails on, the contact QP with a law that
answers without an optimum, the EMPC replaying a recorded infeasible problem."""

import numpy as np
import pytest

from controller.contact_qp import ContactResult, grasp_constraints
from fmu.components import BUILTIN
from fmu.components.reference import HORIZON

from ..controller.qp_fixture import FIX, N_EMPC, NOTE, grasp, mpc_qp, solve

Q_ARM = np.array([0.0, 0.26, 3.14, -2.27, 0.0, 0.96, 1.57])
BOX_POSE = np.array([0.3, 0.0, 0.3, 1.0, 0.0, 0.0, 0.0])
HOLD = np.array([0.3, 0.0, 0.3, 0.0, 0.0, 0.0])
MPC_INPUTS = {"x_est": np.array([0.3, 0.0, 0.29, 0.0, 0.0, 0.0]), "f_e": np.zeros(3),
              "box_pose": BOX_POSE, "preview": np.tile(HOLD, HORIZON + 1)}
# The recorded MPC problem ProxQP fails on with the answer farthest from DAQP's.
FAILING = max(np.flatnonzero(FIX["mpc_proxqp_fails"]),
              key=lambda i: np.abs(solve("proxsuite", mpc_qp("mpc", i)).x[:3]
                                   - solve("daqp", mpc_qp("mpc", i)).x[:3]).max())


def component(kind: str, params=None):
    c = BUILTIN[kind]()
    c.setup(params or {})
    c.initialize()
    return c


def step(c, inputs, t=0.0) -> dict:
    c.set_inputs(inputs)
    c.do_step(t, 0.1)
    return {k: np.array(v, float) for k, v in c.get_outputs().items()}


def test_the_mpc_keeps_its_last_solved_command_when_proxqp_fails(monkeypatch):
    c = component("mpc", {"backend": "proxsuite"})
    initial = {k: np.array(v, float) for k, v in c.get_outputs().items()}
    assert initial["unsolved"][0] == 0.0
    failing = mpc_qp("mpc", FAILING)
    wrong = solve("proxsuite", failing).x[:3]
    real = c.condensed
    # At the start: the initial output (gravity compensation) is kept.
    monkeypatch.setattr(c, "condensed", lambda: failing)
    out = step(c, MPC_INPUTS)
    assert out["unsolved"][0] == 1.0 and out["solved"][0] == 0.0
    np.testing.assert_array_equal(out["f_body"], initial["f_body"])
    # A solved step publishes its answer; the next failing one keeps it.
    monkeypatch.setattr(c, "condensed", real)
    good = step(c, MPC_INPUTS, 0.1)
    assert good["unsolved"][0] == 0.0 and good["solved"][0] == 1.0
    assert not np.array_equal(good["f_body"], initial["f_body"])
    monkeypatch.setattr(c, "condensed", lambda: failing)
    out = step(c, MPC_INPUTS, 0.2)
    assert out["unsolved"][0] == 1.0 and out["solved"][0] == 0.0
    np.testing.assert_array_equal(out["f_body"], good["f_body"])
    assert np.abs(out["f_body"] - wrong).max() > 1.0  # ProxQP's answer is not what is published
    np.testing.assert_array_equal(c.mpc.u_prev, good["f_body"])


def test_the_mpc_on_its_default_daqp_solves_the_same_problem_and_publishes_it(monkeypatch):
    c = component("mpc")
    assert c.mpc.p.backend == "daqp"
    failing = mpc_qp("mpc", FAILING)
    monkeypatch.setattr(c, "condensed", lambda: failing)
    out = step(c, MPC_INPUTS)
    assert out["unsolved"][0] == 0.0 and out["solved"][0] == 1.0
    np.testing.assert_array_equal(out["f_body"], solve("daqp", failing).x[:3])


CONTACT_INPUTS = {"f_body": np.array([0.0, 0.5, 2.7468]), "box_pose": BOX_POSE,
                  "q_l": Q_ARM, "q_r": Q_ARM}


def _unsolved(demand, grasp_):
    """What the law returns when neither phase found an optimum: forces not to apply."""
    f = np.full((grasp_.n, 3), 5.0)
    return ContactResult(forces=f, achieved=f.sum(axis=0), saturated=True, residual=1.0,
                         objective=0.0, status="FAILED", solved=False)


def recorded_rows(monkeypatch, c, g):
    """The contact-QP component's rows are those of the recorded grasp ``g``, its read-out
    that of its inputs."""
    real = c.grasp_rows

    def rows():
        G, _, _, _, W, _ = real()
        return (G, *grasp_constraints(g, c.qp.p), W, None)

    monkeypatch.setattr(c, "grasp_rows", rows)


def test_the_contact_qp_keeps_its_last_solved_wrenches_when_no_phase_solves(monkeypatch):
    c = component("contact_qp")
    recorded_rows(monkeypatch, c, grasp("cqp", 0))  # experiment A's grasp at t = 0
    with monkeypatch.context() as m:
        m.setattr(c.qp, "solve_constraints", lambda d, *rows: _unsolved(d, grasp("cqp", 0)))
        out = step(c, CONTACT_INPUTS)  # at the start: the initial zeros are kept
    assert out["unsolved"][0] == 1.0 and out["saturated"][0] == 0.0
    for s in ("l", "r"):
        np.testing.assert_array_equal(out[f"wrench_des_{s}"], np.zeros(6))
    good = step(c, CONTACT_INPUTS, 0.1)
    assert good["unsolved"][0] == 0.0 and good["saturated"][0] == 0.0
    assert np.abs(good["wrench_des_l"]).max() > 0.1
    # A demand out of reach: a saturated least-squares optimum is solved and published.
    far = step(c, {**CONTACT_INPUTS, "f_body": np.array([0.0, 0.0, 60.0])}, 0.2)
    assert far["unsolved"][0] == 0.0 and far["saturated"][0] == 1.0
    assert not np.array_equal(far["wrench_des_l"], good["wrench_des_l"])
    monkeypatch.setattr(c.qp, "solve_constraints", lambda d, *rows: _unsolved(d, grasp("cqp", 0)))
    out = step(c, CONTACT_INPUTS, 0.3)
    assert out["unsolved"][0] == 1.0 and out["saturated"][0] == 0.0
    for s in ("l", "r"):
        np.testing.assert_array_equal(out[f"wrench_des_{s}"], far[f"wrench_des_{s}"])


@pytest.fixture
def empc_replay(monkeypatch):
    """Make an EMPC component solve recorded problem i (condensed MPC QP and grasp), its
    read-out W that of its inputs."""

    def replay(c, i):
        def qp_data():
            W = np.array(type(c).qp_data(c)[1])
            return c.empc.stacked(mpc_qp("empc", i), grasp("empc", i)), W

        monkeypatch.setattr(c, "qp_data", qp_data)

    return replay


def test_the_empc_keeps_its_last_solved_outputs_on_an_infeasible_problem(empc_replay):
    feasible = next(i for i in range(N_EMPC) if NOTE["empc"][i]["post_drop"] and
                    NOTE["empc"][i]["status_in_run"] == "PROXQP_SOLVED")
    infeasible = next(i for i in range(N_EMPC) if NOTE["empc"][i]["status_in_run"] ==
                      "PROXQP_PRIMAL_INFEASIBLE")
    inputs = {**{k: v for k, v in MPC_INPUTS.items()}, "q_l": Q_ARM, "q_r": Q_ARM}
    c = component("empc")
    assert c.empc._solver.__class__.__name__ == "DAQPSolver"  # the MPC's default backend
    initial = {k: np.array(v, float) for k, v in c.get_outputs().items()}
    empc_replay(c, infeasible)
    out = step(c, inputs)  # at the start: the initial outputs are kept
    assert out["unsolved"][0] == 1.0 and out["solved"][0] == 0.0
    for k in ("f_body", "wrench_des_l", "wrench_des_r"):
        np.testing.assert_array_equal(out[k], initial[k])
    empc_replay(c, feasible)
    good = step(c, inputs, 0.1)
    assert good["unsolved"][0] == 0.0 and good["solved"][0] == 1.0
    assert np.abs(good["wrench_des_l"]).max() > 0.1
    empc_replay(c, infeasible)
    out = step(c, inputs, 0.2)
    assert out["unsolved"][0] == 1.0 and out["solved"][0] == 0.0
    for k in ("f_body", "wrench_des_l", "wrench_des_r"):
        np.testing.assert_array_equal(out[k], good[k])
    np.testing.assert_array_equal(c.empc.mpc.u_prev, good["f_body"])
