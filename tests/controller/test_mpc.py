"""MPC (eq. 11-17): closed form, a second solver, bounds, and closed-loop behaviour."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from controller.box_model import BoxParams, linearize
from controller.closed_loop import LoopConfig, run_closed_loop
from controller.codegen import library_name
from controller.mpc import MPC, MPCParams, build_condensed_qp
from controller.reference import Ramp
from controller.spatial import rot_axis

REF = Ramp((0.0, 0.3, 0.0), (0.0, 0.8, 0.05), (0.0, 0.1, 0.02))
FREE = MPCParams(model="free_mass")


def condensed_by_stacking(p: MPCParams, x0, xref, fe, R, u_prev):
    """Independent construction: stack the casadi linearization of box_model (eq. 9-10)."""
    N = p.horizon
    lm = linearize(x0, np.zeros(3), R, np.zeros(3), BoxParams(mass=p.mass, gravity=p.gravity),
                   p.ts)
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
    prm = FREE
    m = MPC(prm)
    R = rot_axis((0.2, 0.3, 1.0), ang)
    x0 = np.concatenate([p0, v0])
    xref = REF.preview(1.3, prm.horizon, prm.ts, R)
    u_prev = np.array([0.1, -0.2, 2.5])
    qp = m.condensed(x0, xref, np.asarray(fe), R, u_prev)
    H, g = condensed_by_stacking(prm, x0, xref, np.asarray(fe), R, u_prev)
    np.testing.assert_allclose(qp["H"], H, atol=1e-9)
    np.testing.assert_allclose(qp["g"], g, atol=1e-9)


def test_one_qp_function_serves_other_parameter_values():
    """Weights, mass, Ts and gravity are inputs of the generated QP: the same library, and
    the QP it gives for other values is the stacked linearization's (H, g, and the velocity
    rows of eq. 16 under the free-mass model: the velocity rows of the stacked Gamma)."""
    prm = MPCParams(model="free_mass", mass=0.5, ts=0.05, q=(1.0, 2.0, 3.0, 0.5, 0.7, 0.9),
                    r=(0.01, 0.02, 0.03), p=(0.001, 0.002, 0.003), gravity=(0.1, -0.2, -9.7))
    assert library_name(build_condensed_qp(prm)) == library_name(build_condensed_qp(FREE))
    R = rot_axis((0.2, 0.3, 1.0), 0.3)
    x0 = np.array([0.1, 0.2, 0.3, 0.05, -0.02, 0.1])
    xref = REF.preview(1.3, prm.horizon, prm.ts, R)
    u_prev = np.array([0.1, -0.2, 2.5])
    fe = np.array([0.3, -0.1, 0.2])
    qp = MPC(prm).condensed(x0, xref, fe, R, u_prev)
    H, g = condensed_by_stacking(prm, x0, xref, fe, R, u_prev)
    np.testing.assert_allclose(qp["H"], H, atol=1e-9)
    np.testing.assert_allclose(qp["g"], g, atol=1e-9)
    lm = linearize(x0, np.zeros(3), R, np.zeros(3), BoxParams(mass=prm.mass), prm.ts)
    N = prm.horizon
    Gam, Gk = [], np.zeros((6, 3 * N))
    for i in range(N):
        Gk = lm.A @ Gk
        Gk[:, 3 * i:3 * i + 3] = lm.B
        Gam.append(Gk[3:].copy())
    np.testing.assert_allclose(qp["C"], np.vstack(Gam), atol=1e-12)


def test_unconstrained_optimum_equals_kkt_solve():
    prm = MPCParams(v_max=100.0, a_max=1000.0, model="free_mass")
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
    a = MPC(MPCParams(backend="proxsuite", model="free_mass")).solve(x0, xref, np.asarray(fe))
    b = MPC(MPCParams(backend="daqp", model="free_mass")).solve(x0, xref, np.asarray(fe))
    assert b.solved  # ProxQP reports some of these feasible problems infeasible (mpc.py)
    if a.solved:
        np.testing.assert_allclose(a.plan, b.plan, atol=1e-6)
    U, qp = b.plan.ravel(), b.qp
    assert np.all(U >= qp["lb"] - 1e-8) and np.all(U <= qp["ub"] + 1e-8)
    cu = qp["C"] @ U
    assert np.all(cu >= qp["l"] - 1e-8) and np.all(cu <= qp["u"] + 1e-8)


def test_constraints_are_active_when_the_state_is_far_off():
    x0 = np.array([0.3, 0.0, -0.2, 0.0, 0.0, 0.0])
    res = MPC(FREE).solve(x0, REF.preview(0.0, 10, 0.1))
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


def admittance_cost(p: MPCParams, x0, xref, fe, R, u_prev, U):
    """Eq. 11 under the admittance model, by simulating it stage by stage (independent)."""
    N, ts, bt = p.horizon, p.ts, p.coupling_damping
    a = fe + R.T @ (p.mass * np.asarray(p.gravity))
    pos, J, up = x0[:3].copy(), 0.0, u_prev
    for i in range(N):
        u = U[3 * i:3 * i + 3]
        v = xref[i, 3:] + (u + a) / bt
        pos = pos + ts * R @ v
        e = pos - xref[i + 1, :3]
        J += e @ np.diag(p.q[:3]) @ e + (v - xref[i, 3:]) @ np.diag(p.q[3:]) @ (v - xref[i, 3:])
        J += (u + a) @ np.diag(p.r) @ (u + a) + (u - up) @ np.diag(p.p) @ (u - up)
        up = u
    return J


@settings(max_examples=20, deadline=None)
@given(states)
def test_admittance_model_qp_equals_the_simulated_cost(s):
    """H and g of the condensed QP reproduce the cost of the model simulated step by step."""
    p0, v0, fe, ang = s
    prm = MPCParams()
    R = rot_axis((0.2, 0.3, 1.0), ang)
    x0 = np.concatenate([p0, v0])
    xref = REF.preview(1.3, prm.horizon, prm.ts, R)
    u_prev = np.array([0.1, -0.2, 2.5])
    fe = np.asarray(fe)
    qp = MPC(prm).condensed(x0, xref, fe, R, u_prev)
    rng = np.random.default_rng(0)
    J0 = admittance_cost(prm, x0, xref, fe, R, u_prev, np.zeros(3 * prm.horizon))
    for _ in range(5):
        U = rng.normal(0.0, 3.0, 3 * prm.horizon)
        J = admittance_cost(prm, x0, xref, fe, R, u_prev, U)
        quad = 0.5 * U @ qp["H"] @ U + qp["g"] @ U
        assert quad == pytest.approx(J - J0, rel=1e-9, abs=1e-9)


def test_admittance_model_bounds_are_the_velocity_and_its_change():
    """lb <= U <= ub is |v_i| <= v_max and the rows are |v_i - v_{i-1}| <= a_max Ts."""
    prm = MPCParams()
    bt, N = prm.coupling_damping, prm.horizon
    x0 = np.array([0.3, 0.0, 0.3, 0.7, -0.1, 0.0])  # 0.7 m/s: above v_max, clamped
    xref = REF.preview(0.2, N, prm.ts)
    fe = np.array([0.3, 0.0, -0.4])
    qp = MPC(prm).condensed(x0, xref, fe)
    a = fe + prm.mass * np.asarray(prm.gravity)
    rng = np.random.default_rng(1)
    for _ in range(200):
        U = rng.normal(np.tile(-a, N), 40.0)
        v = xref[:N, 3:] + (U.reshape(N, 3) + a) / bt
        box = (U >= qp["lb"]) & (U <= qp["ub"])
        assert np.array_equal(box, (np.abs(v) <= prm.v_max).ravel())
        prev = np.vstack([np.clip(x0[3:], -prm.v_max, prm.v_max), v[:-1]])
        cu = qp["C"] @ U
        rows = (cu >= qp["l"] - 1e-12) & (cu <= qp["u"] + 1e-12)
        assert np.array_equal(rows, (np.abs(v - prev) <= prm.a_max * prm.ts + 1e-12).ravel())


def test_admittance_model_feasible_from_any_state():
    for v0 in (0.0, 0.5, 3.0, -20.0):
        x0 = np.array([0.0, 0.3, 0.0, v0, v0, -v0])
        res = MPC().solve(x0, REF.preview(0.0, 10, 0.1), np.array([0.0, 0.0, -2.0]))
        assert res.solved, (v0, res.status)


def test_admittance_model_compensates_a_known_force_without_creep():
    """With f_e known and the box on the reference, u = -(m g + f_e): no creep (v = v_ref)."""
    prm = MPCParams()
    xref = REF.preview(3.0, prm.horizon, prm.ts)
    x0 = xref[0].copy()
    fe = np.array([0.5, -0.3, -1.5])
    res = MPC(prm).solve(x0, xref, fe, u_prev=-(fe + prm.mass * np.asarray(prm.gravity)))
    np.testing.assert_allclose(res.u, -(fe + prm.mass * np.asarray(prm.gravity)), atol=1e-6)
