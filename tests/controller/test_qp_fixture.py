"""QP problems recorded from experiment A (see qp_fixture.py), solved standalone: DAQP
solves every feasible one, checked against the KKT conditions evaluated directly and a
linear program; whatever ProxQP does on them (on some machines it stops at its iteration
limit on feasible post-drop MPC problems, issue 12), an answer it reports is applied only
when it is the optimum (Duet's own KKT check, controller.qp.kkt_ok); an unsolved step
leaves the laws' state alone."""

import daqp
import numpy as np
import pytest

from controller.contact_qp import ContactQP, ContactQPParams
from controller.mpc import MPC, MPCParams
from controller.qp import QPResult, kkt_ok, make_solver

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
def test_a_proxqp_answer_is_applied_only_when_it_is_the_optimum(i):
    """Whatever ProxQP does on this machine (it stops at its iteration limit on some of
    these problems, which ones depends on the CPU and the build): what it calls solved is
    DAQP's optimum, and what it does not solve the MPC never applies."""
    qp = mpc_qp("mpc", i)
    d = solve("daqp", qp)
    for max_iter in (5, 1000):  # stopped early, and as the law runs it
        s = make_solver("proxsuite", len(qp["g"]), 0, len(qp["l"]), True, max_iter=max_iter)
        p = s.solve(qp["H"], qp["g"], None, None, qp["C"], qp["l"], qp["u"], qp["lb"],
                    qp["ub"])
        if p.solved:
            np.testing.assert_allclose(p.x, d.x, atol=1e-7)
            assert p.objective == pytest.approx(d.objective, rel=1e-9, abs=1e-8)
    mpc = MPC(MPCParams(horizon=len(qp["g"]) // 3, backend="proxsuite"))
    mpc.u_prev = np.array([1.0, 2.0, 3.0])
    res = mpc.solve_condensed(qp)
    if res.solved:
        np.testing.assert_allclose(mpc.u_prev, d.x[:3], atol=1e-7)
    else:
        np.testing.assert_array_equal(mpc.u_prev, [1.0, 2.0, 3.0])  # not applied


def _daqp_raw(qp):
    """x and multipliers of the recorded MPC problem from DAQP's own call (rows: box, C)."""
    n = len(qp["g"])
    A = np.ascontiguousarray(qp["C"])
    lo, hi = np.r_[qp["lb"], qp["l"]], np.r_[qp["ub"], qp["u"]]
    x, _f, flag, info = daqp.solve(np.ascontiguousarray(qp["H"]), np.ascontiguousarray(qp["g"]),
                                   A, np.clip(hi, -1e20, 1e20), np.clip(lo, -1e20, 1e20),
                                   np.zeros(n + len(A), dtype=np.int32))
    assert flag == 1
    return np.vstack([np.eye(n), A]), lo, hi, np.asarray(x), np.asarray(info["lam"])


@pytest.mark.parametrize("i", range(N_MPC))
def test_duets_kkt_check_agrees_with_an_independent_one(i):
    """controller.qp.kkt_ok accepts DAQP's optimum (which the NNLS check of qp_fixture
    proves optimal) and refuses a point 1e-4 off it, or multipliers on the wrong side."""
    qp = mpc_qp("mpc", i)
    M, lo, hi, x, lam = _daqp_raw(qp)
    assert violation(qp, x) <= VIOLATION and stationarity(qp, x) <= STATIONARITY
    assert kkt_ok(qp["H"], qp["g"], M, lo, hi, x, lam)
    free = np.argmax(np.minimum(qp["ub"] - x, x - qp["lb"]))  # a coordinate off its bounds
    nudged = x.copy()
    nudged[free] += 1e-4
    assert not kkt_ok(qp["H"], qp["g"], M, lo, hi, nudged, lam)
    if np.any(lam != 0):
        assert not kkt_ok(qp["H"], qp["g"], M, lo, hi, x, -lam)
    assert not kkt_ok(qp["H"], qp["g"], M, lo, hi, np.full_like(x, np.nan), lam)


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
        assert not res.solved, res.status  # never applied (DAQP proves it infeasible here)
        assert gap > 1e-3, gap  # the LP agrees: no force plan meets every row
        assert not solve("proxsuite", qp).solved  # never, whatever that solver reports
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
