"""MPC (eq. 11-17): closed form, a second solver, bounds, and closed-loop behaviour."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from controller.box_model import BoxParams, linearize
from controller.closed_loop import LoopConfig, run_closed_loop
from controller.mpc import MPC, MPCParams
from controller.reference import Ramp
from controller.spatial import rot_axis

REF = Ramp((0.0, 0.3, 0.0), (0.0, 0.8, 0.05), (0.0, 0.1, 0.02))


def condensed_by_stacking(p: MPCParams, x0, xref, fe, R, u_prev):
    """Independent construction: stack the casadi linearization of box_model (eq. 9-10)."""
    N = p.horizon
    lm = linearize(x0, np.zeros(3), R, np.zeros(3), BoxParams(mass=p.mass), p.ts)
    A, B = lm.A, lm.B
    c = lm.c + lm.E @ fe
    Phi, Gam, w = [], [], []
    Ak, wk, Gk = np.eye(6), np.zeros(6), np.zeros((6, 3 * N))
    for i in range(N):
        Ak, wk = A @ Ak, A @ wk + c
        Gk = A @ Gk
        Gk[:, 3 * i:3 * i + 3] = B
        Phi.append(Ak)
        w.append(wk)
        Gam.append(Gk.copy())
    Phi, Gam, w = np.vstack(Phi), np.vstack(Gam), np.concatenate(w)
    Q = np.kron(np.eye(N), np.diag(p.q))
    Rw = np.kron(np.eye(N), np.diag(p.r))
    Pw = np.kron(np.eye(N), np.diag(p.p))
    D = np.eye(3 * N) - np.eye(3 * N, k=-3)
    d0 = np.concatenate([u_prev, np.zeros(3 * (N - 1))])
    gw = R.T @ (p.mass * np.asarray(p.gravity))
    uref = np.concatenate([p.mass * (xref[i + 1, 3:] - xref[i, 3:]) / p.ts - gw - fe
                           for i in range(N)])
    e0 = Phi @ x0 + w - xref[1:].ravel()
    H = 2 * (Gam.T @ Q @ Gam + Rw + D.T @ Pw @ D)
    g = 2 * (Gam.T @ Q @ e0 - Rw @ uref - D.T @ Pw @ d0)
    return H, g


states = st.tuples(st.lists(st.floats(-0.5, 0.5), min_size=3, max_size=3),
                   st.lists(st.floats(-0.3, 0.3), min_size=3, max_size=3),
                   st.lists(st.floats(-2.0, 2.0), min_size=3, max_size=3),
                   st.floats(-0.5, 0.5))


@settings(max_examples=30, deadline=None)
@given(states)
def test_condensed_qp_equals_stacked_linearization(s):
    p0, v0, fe, ang = s
    prm = MPCParams()
    m = MPC(prm)
    R = rot_axis((0.2, 0.3, 1.0), ang)
    x0 = np.concatenate([p0, v0])
    xref = REF.preview(1.3, prm.horizon, prm.ts, R)
    u_prev = np.array([0.1, -0.2, 2.5])
    qp = m.condensed(x0, xref, np.asarray(fe), R, u_prev)
    H, g = condensed_by_stacking(prm, x0, xref, np.asarray(fe), R, u_prev)
    np.testing.assert_allclose(qp["H"], H, atol=1e-9)
    np.testing.assert_allclose(qp["g"], g, atol=1e-9)


def test_unconstrained_optimum_equals_kkt_solve():
    prm = MPCParams(v_max=100.0, a_max=1000.0)
    m = MPC(prm)
    x0 = np.array([0.01, 0.29, -0.01, 0.0, 0.05, 0.0])
    xref = REF.preview(2.0, prm.horizon, prm.ts)
    res = m.solve(x0, xref, np.array([0.0, 0.1, -0.3]))
    assert res.solved and res.active_constraints() == 0
    U = np.linalg.solve(res.qp["H"], -res.qp["g"])
    np.testing.assert_allclose(res.plan.ravel(), U, atol=1e-6)


@settings(max_examples=25, deadline=None)
@given(states)
def test_constrained_optimum_equals_daqp_and_keeps_every_bound(s):
    p0, v0, fe, _ = s
    x0 = np.concatenate([np.asarray(p0) + [0.0, 0.3, 0.0], v0])
    xref = REF.preview(0.5, 10, 0.1)
    a = MPC(MPCParams(backend="proxsuite")).solve(x0, xref, np.asarray(fe))
    b = MPC(MPCParams(backend="daqp")).solve(x0, xref, np.asarray(fe))
    assert a.solved and b.solved
    np.testing.assert_allclose(a.plan, b.plan, atol=1e-6)
    U, qp = a.plan.ravel(), a.qp
    assert np.all(U >= qp["lb"] - 1e-8) and np.all(U <= qp["ub"] + 1e-8)
    cu = qp["C"] @ U
    assert np.all(cu >= qp["l"] - 1e-8) and np.all(cu <= qp["u"] + 1e-8)


def test_constraints_are_active_when_the_state_is_far_off():
    x0 = np.array([0.3, 0.0, -0.2, 0.0, 0.0, 0.0])
    res = MPC().solve(x0, REF.preview(0.0, 10, 0.1))
    assert res.active_constraints() > 0
    acc = (res.u + MPCParams().mass * np.asarray(MPCParams().gravity)) / MPCParams().mass
    assert np.all(np.abs(acc) <= 2.0 + 1e-8)


def test_ramp_tracking_needs_the_disturbance_estimate():
    def push(t):
        return np.array([0.0, 0.0, -0.5]) if t >= 1.0 else np.zeros(3)

    errs = {}
    for use in (True, False):
        log = run_closed_loop(LoopConfig(duration=12.0, reference=REF, disturbance=push,
                                         use_estimate=use, contact=None))
        tail = log.t > 10.0
        errs[use] = np.abs(log.p[tail] - log.p_ref[tail]).max()
    assert errs[False] >= 5 * errs[True], errs
    assert errs[True] < 2e-4


def test_bad_inputs_are_named():
    with pytest.raises(ValueError, match="horizon"):
        MPCParams(horizon=0)
    with pytest.raises(ValueError, match="reference preview|xref"):
        MPC().solve(np.zeros(6), np.zeros((5, 6)))
    with pytest.raises(ValueError, match="non-finite"):
        MPC().solve(np.full(6, np.nan), np.zeros((11, 6)))
