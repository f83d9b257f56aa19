"""QP problems recorded from experiment A (see qp_fixture.py), solved standalone: DAQP
solves every feasible one, checked against the KKT conditions evaluated directly and a
linear program; ProxQP's failures on feasible MPC problems after the drop (issue 12) are
reported as not solved; an unsolved step leaves the laws' state alone."""

import numpy as np
import pytest

from controller.contact_qp import ContactQP, ContactQPParams
from controller.mpc import MPC
from controller.qp import QPResult

from .qp_fixture import (
    FIX,
    N_CQP,
    N_EMPC,
    N_MPC,
    NOTE,
    STATIONARITY,
    VIOLATION,
    empc_law,
    grasp,
    least_violation,
    mpc_qp,
    solve,
    stationarity,
    violation,
)

EMPC_LAW = empc_law()


def test_the_fixture_holds_what_the_note_says():
    assert N_MPC == len(NOTE["mpc"]) and N_EMPC == len(NOTE["empc"])
    assert N_CQP == len(NOTE["contact_qp"])
    post = FIX["mpc_post_drop"]
    assert post.any() and (~post).any()
    assert [r["post_drop"] for r in NOTE["mpc"]] == list(post)
    # Every MPC problem ProxQP did not solve in the run is recorded, and all are post-drop.
    for mode, run in NOTE["runs"].items():
        recorded = sum(not r["status_in_run"].endswith("SOLVED") for r in NOTE["mpc"]
                       if r["mode"] == mode)
        assert recorded == run["unsolved_in_run"]["mpc"], mode
    assert all(r["post_drop"] for r in NOTE["mpc"] if r["status_in_run"] != "PROXQP_SOLVED")


@pytest.mark.parametrize("i", range(N_MPC))
def test_daqp_solves_every_recorded_mpc_problem_to_its_kkt_conditions(i):
    qp = mpc_qp("mpc", i)
    res = solve("daqp", qp)
    assert res.solved, (NOTE["mpc"][i], res.status)
    assert violation(qp, res.x) <= VIOLATION
    assert stationarity(qp, res.x) <= STATIONARITY


@pytest.mark.parametrize("i", range(N_MPC))
def test_proxqp_agrees_where_it_solves_and_says_so_where_it_fails(i):
    qp = mpc_qp("mpc", i)
    d, p = solve("daqp", qp), solve("proxsuite", qp)
    assert p.solved == (not FIX["mpc_proxqp_fails"][i]), (NOTE["mpc"][i], p.status)
    if p.solved:
        np.testing.assert_allclose(p.x, d.x, atol=1e-7)
        assert p.objective == pytest.approx(d.objective, rel=1e-9, abs=1e-8)


def test_proxqp_fails_on_feasible_post_drop_problems_with_answers_far_off():
    fails = np.flatnonzero(FIX["mpc_proxqp_fails"])
    assert len(fails) >= 6 and FIX["mpc_post_drop"][fails].all()
    off = []
    for i in fails:
        qp = mpc_qp("mpc", i)
        p, d = solve("proxsuite", qp), solve("daqp", qp)
        assert not p.solved
        if p.infeasible:  # wrongly: DAQP's answer is feasible and optimal
            assert violation(qp, d.x) <= VIOLATION and stationarity(qp, d.x) <= STATIONARITY
            assert stationarity(qp, p.x) > 1e-3 or violation(qp, p.x) > 1e-3
        off.append(np.abs(p.x[:3] - d.x[:3]).max())
    assert max(off) > 10.0  # N: what the MPC component used to publish as its command


@pytest.mark.parametrize("i", range(N_EMPC))
def test_daqp_solves_every_feasible_recorded_empc_problem_and_proves_the_others(i):
    qp = EMPC_LAW.stacked(mpc_qp("empc", i), grasp("empc", i))
    res = solve("daqp", qp)
    gap = least_violation(qp)
    if res.solved:
        assert gap <= 1e-9
        assert violation(qp, res.x) <= VIOLATION
        assert stationarity(qp, res.x) <= STATIONARITY
    else:
        assert res.infeasible, res.status
        assert gap > 1e-3, gap  # the LP agrees: no force plan meets every row
        assert solve("proxsuite", qp).infeasible
    assert res.solved == (NOTE["empc"][i]["status_in_run"] != "PROXQP_PRIMAL_INFEASIBLE")


def test_the_kkt_check_rejects_points_that_are_not_the_optimum():
    qp = mpc_qp("mpc", int(np.flatnonzero(FIX["mpc_post_drop"])[0]))
    x = solve("daqp", qp).x
    assert stationarity(qp, x) <= STATIONARITY
    nudged = x.copy()
    nudged[np.argmax(np.minimum(qp["ub"] - x, x - qp["lb"]))] += 1e-3  # a free coordinate
    assert violation(qp, nudged) <= VIOLATION and stationarity(qp, nudged) > 1e-6


@pytest.mark.parametrize("backend", ["daqp", "proxsuite"])
def test_recorded_contact_qp_problems_are_solved_by_both_backends(backend):
    prm = {k: float(FIX[f"cqp_{k}"]) for k in
           ("mu", "margin", "f_lower", "f_upper", "ls_regularization", "tolerance")}
    qp = ContactQP(ContactQPParams(**prm, backend=backend, fallback=None))
    ref = ContactQP(ContactQPParams(**prm, backend="daqp", fallback=None))
    for i in range(N_CQP):
        d, g = FIX["cqp_demand"][i], grasp("cqp", i)
        res = qp.solve(d, g)
        assert res.solved and res.saturated == FIX["cqp_saturated_in_run"][i], NOTE[
            "contact_qp"][i]
        assert (res.residual > prm["tolerance"]) == res.saturated
        np.testing.assert_allclose(res.forces, ref.solve(d, g).forces,
                                   atol=1e-6 if res.saturated else 1e-9)


class _Failing:
    """A solver that answers garbage without an optimum (ProxQP's max_iter, say)."""

    def solve(self, H, g, *args):
        return QPResult(np.full(len(g), 9.0), 0.0, False, "FAILED", 1000)


def test_an_unsolved_mpc_step_leaves_u_prev_at_the_last_solved_input():
    m = MPC()
    xref = np.tile([0.3, 0.0, 0.3, 0.0, 0.0, 0.0], (m.p.horizon + 1, 1))
    x0 = np.array([0.3, 0.0, 0.29, 0.0, 0.0, 0.0])
    first = m.solve(x0, xref)
    assert first.solved
    np.testing.assert_array_equal(m.u_prev, first.u)
    real, m._solver = m._solver, _Failing()
    bad = m.solve(x0, xref)
    assert not bad.solved and np.all(bad.u == 9.0)
    np.testing.assert_array_equal(m.u_prev, first.u)  # not the failed answer
    m._solver = real
    # The next step's rate penalty (eq. 14) is about the input applied, the first one.
    again = m.solve(x0, xref)
    np.testing.assert_array_equal(again.u, MPC().solve(x0, xref, u_prev=first.u).u)


def test_an_unsolved_empc_step_leaves_u_prev_at_the_last_solved_input(monkeypatch):
    law = empc_law()
    feasible = next(i for i in range(N_EMPC) if NOTE["empc"][i]["status_in_run"] ==
                    "PROXQP_SOLVED")
    bad = next(i for i in range(N_EMPC) if NOTE["empc"][i]["status_in_run"] ==
               "PROXQP_PRIMAL_INFEASIBLE")
    x0, xref = np.zeros(6), np.zeros((law.N + 1, 6))  # unused: the QP is the recorded one
    monkeypatch.setattr(law.mpc, "condensed", lambda *a, **k: mpc_qp("empc", feasible))
    ok = law.solve(x0, xref, grasp("empc", feasible))
    assert ok.solved
    np.testing.assert_array_equal(law.mpc.u_prev, ok.u)
    monkeypatch.setattr(law.mpc, "condensed", lambda *a, **k: mpc_qp("empc", bad))
    res = law.solve(x0, xref, grasp("empc", bad))  # DAQP proves it infeasible
    assert not res.solved
    np.testing.assert_array_equal(law.mpc.u_prev, ok.u)
