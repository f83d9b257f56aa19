"""Admittance control with an inner velocity loop (transport paper, Sec. IV-B, eq. 21-25).

Per arm k, in its sensor frame: the wrench error F~ = F - F_d (measured minus desired, both
as the sensor reports them: the wrench the environment exerts on the tool) drives

    xddot^{t-1} = M^-1 (F~_t - B (xdot^{t-1} - xdot_d) - K x~^{t-1})      (eq. 23, xddot_des = 0)
    xdot^t      = xdot^{t-1} + dt xddot^{t-1}                               (eq. 24)
    x~^t        = x~^{t-1} + dt (xdot^t - xdot_d)

and the joint velocities follow from the arm Jacobian (eq. 25): qdot = J# [R v; R w], with
(R the sensor orientation in the arm base) and J# the damped pseudo-inverse
J' (J J' + lambda^2 I)^-1, lambda^2 = lambda_max^2 (1 - (w/w0)^2) for a manipulability
w = sqrt(det J J') below w0 and 0 above it: exact away from singularities, bounded near them.
Joint speeds beyond the limits are scaled down together (the direction is kept).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from .casadi_call import BufferedFunction, dense_function
from .kinematics import SerialChain
from .spatial import twist_transform


@dataclass(frozen=True)
class AdmittanceParams:
    """M, B, K per Table I of the transport paper, the loop period and the pseudo-inverse."""

    M: tuple[float, ...] = (1.0,) * 6
    B: tuple[float, ...] = (200.0,) * 6
    K: tuple[float, ...] = (0.0,) * 6
    period: float = 1e-3
    damping_max: float = 0.05  # lambda_max, m (or rad)
    manipulability_threshold: float = 1e-3  # w0
    joint_velocity_limits: tuple[float, ...] | None = None  # rad/s; None: no scaling

    def __post_init__(self):
        for name in ("M", "B", "K"):
            v = np.asarray(getattr(self, name), float)
            if v.shape != (6,) or not np.all(np.isfinite(v)) or np.any(v < 0):
                raise ValueError(f"admittance {name} must be 6 non-negative values, got {v}")
        if min(self.M) <= 0:
            raise ValueError("admittance M must be positive")
        if not self.period > 0:
            raise ValueError(f"admittance period must be positive, got {self.period}")
        if np.any(np.asarray(self.B) * self.period / np.asarray(self.M) >= 2.0):
            raise ValueError("admittance: B dt / M >= 2 makes the discrete loop unstable")


def sensor_reference_twist(v_ref_b, w_ref_b, R_bs, p_bs) -> np.ndarray:
    """Reference twist of a sensor frame from the box's reference twist (transport paper, eq. 22).

    ``R_bs`` rotates sensor coordinates into {b}, ``p_bs`` is the sensor origin in {b}; the
    result is [v; w] of the sensor origin in sensor coordinates (rigid grasp: L_k^T v_ref).
    """
    R_bs = np.asarray(R_bs, float)
    X_sb = twist_transform(R_bs.T, -R_bs.T @ np.asarray(p_bs, float))
    return X_sb @ np.concatenate([v_ref_b, w_ref_b])


def damped_pinv_velocity(J, twist, damping_max: float, w0: float) -> np.ndarray:
    """qdot = J# twist with manipulability-scheduled damping (transport paper, eq. 25)."""
    JJt = J @ J.T
    # Manipulability w = sqrt(det J J'), with the same 1e-12 shift as the generated code.
    w2 = np.linalg.det(JJt + 1e-12 * np.eye(JJt.shape[0]))
    w = math.sqrt(w2) if w2 > 0 else 0.0
    if w < w0:
        lam2 = damping_max * damping_max * (1.0 - (w / w0) ** 2)
        JJt = JJt + lam2 * np.eye(JJt.shape[0])
    return J.T @ np.linalg.solve(JJt, twist)


class Admittance:
    """The 6-D admittance of one sensor frame (eq. 23-24); state: commanded twist and x~."""

    def __init__(self, params: AdmittanceParams | None = None):
        self.p = params or AdmittanceParams()
        self._Minv = 1.0 / np.asarray(self.p.M, float)
        self._B = np.asarray(self.p.B, float)
        self._K = np.asarray(self.p.K, float)
        self.reset()

    def reset(self, twist=None) -> None:
        self.twist = np.zeros(6) if twist is None else np.asarray(twist, float).copy()
        self.x_err = np.zeros(6)

    def step(self, wrench_meas, wrench_des, twist_des) -> np.ndarray:
        """Advance eq. 23-24 by one period; returns the commanded sensor-frame twist."""
        dt = self.p.period
        err = np.asarray(wrench_meas, float) - np.asarray(wrench_des, float)
        acc = self._Minv * (err - self._B * (self.twist - twist_des) - self._K * self.x_err)
        self.twist = self.twist + dt * acc
        self.x_err = self.x_err + dt * (self.twist - twist_des)
        return self.twist


def _cholesky_sx(A, n: int):
    """Lower Cholesky factor of a symmetric positive-definite casadi SX matrix."""
    L = [[0] * n for _ in range(n)]
    for i in range(n):
        for j in range(i + 1):
            acc = A[i, j] - sum(L[i][k] * L[j][k] for k in range(j))
            L[i][j] = ca.sqrt(acc) if i == j else acc / L[j][j]
    return L


def _chol_solve_sx(L, b, n: int):
    """Solve L L' x = b for x (casadi SX, forward then backward substitution)."""
    y = [0] * n
    for i in range(n):
        y[i] = (b[i] - sum(L[i][k] * y[k] for k in range(i))) / L[i][i]
    x = [0] * n
    for i in reversed(range(n)):
        x[i] = (y[i] - sum(L[k][i] * x[k] for k in range(i + 1, n))) / L[i][i]
    return ca.vertcat(*x)


def admittance_sx(tw, xe, err, twist_des, M, B, K, dt):
    """Eq. 23-24 for one sensor frame: the next commanded twist and integrated error."""
    acc = (1.0 / M) * (err - B * (tw - twist_des) - K * xe)
    tw_new = tw + dt * acc
    return tw_new, xe + dt * (tw_new - twist_des)


def damped_pinv_sx(J, twist, damping_max, w0):
    """qdot = J# twist, manipulability-scheduled damping (eq. 25), and w = sqrt(det J J')."""
    JJt = ca.mtimes(J, J.T)
    # det(J J') from a Cholesky factor; the 1e-12 shift keeps it defined at singular poses.
    L = _cholesky_sx(JJt + 1e-12 * ca.SX.eye(6), 6)
    w = 1
    for i in range(6):
        w = w * L[i][i]
    lam2 = ca.if_else(w < w0, damping_max * damping_max * (1 - (w / w0) ** 2), 0)
    Ld = _cholesky_sx(JJt + lam2 * ca.SX.eye(6), 6)
    return ca.mtimes(J.T, _chol_solve_sx(Ld, twist, 6)), w


def speed_limited_sx(qd, limits):
    """qd / max(1, max_i |qd_i| / limit_i): joint speeds within the limits, direction kept."""
    ratio = ca.mmax(ca.fabs(qd) / limits)
    return qd / ca.fmax(ratio, 1)


def arm_step_function(chain: SerialChain, p: AdmittanceParams) -> ca.Function:
    """casadi Function of one arm's step, eq. 23-25 (same equations as the numpy reference).

    Inputs: q, twist (commanded, previous), x_err, wrench_meas, wrench_des, twist_des.
    Outputs: qdot, twist_next, x_err_next, T (sensor pose), w (manipulability).
    """
    n = chain.dof
    q = ca.SX.sym("q", n)
    tw = ca.SX.sym("twist", 6)
    xe = ca.SX.sym("x_err", 6)
    Fm = ca.SX.sym("wrench_meas", 6)
    Fd = ca.SX.sym("wrench_des", 6)
    td = ca.SX.sym("twist_des", 6)
    M, B, K = (ca.DM(np.asarray(v, float)) for v in (p.M, p.B, p.K))
    tw_new, xe_new = admittance_sx(tw, xe, Fm - Fd, td, M, B, K, p.period)
    T, J = chain.casadi_function()(q)
    R = T[:3, :3]
    twist_b = ca.vertcat(ca.mtimes(R, tw_new[:3]), ca.mtimes(R, tw_new[3:]))
    qd, w = damped_pinv_sx(J, twist_b, p.damping_max, p.manipulability_threshold)
    if p.joint_velocity_limits is not None:
        qd = speed_limited_sx(qd, ca.DM(np.asarray(p.joint_velocity_limits, float)))
    return dense_function("arm_admittance", [q, tw, xe, Fm, Fd, td],
                          [qd, tw_new, xe_new, T, w],
                          ["q", "twist", "x_err", "wrench_meas", "wrench_des", "twist_des"],
                          ["qdot", "twist_next", "x_err_next", "T", "w"])


class ArmAdmittance:
    """Admittance plus inner velocity loop of one arm: wrenches and q in, qdot out (eq. 21-25).

    The step runs as one generated casadi function (:func:`arm_step_function`); the numpy
    :class:`Admittance` and :func:`damped_pinv_velocity` are the same equations, kept as the
    readable reference the tests compare against.
    """

    def __init__(self, chain: SerialChain, params: AdmittanceParams | None = None):
        self.chain = chain
        self.p = params or AdmittanceParams()
        lim = self.p.joint_velocity_limits
        if lim is not None and len(lim) != chain.dof:
            raise ValueError(f"admittance joint_velocity_limits must have {chain.dof} values")
        self._f = BufferedFunction(arm_step_function(chain, self.p))
        self.reset()

    def reset(self) -> None:
        self.twist = np.zeros(6)
        self.x_err = np.zeros(6)
        self.manipulability = float("nan")

    def get_state(self) -> dict:
        """The admittance's memory: twist and integrated error (and the last manipulability)."""
        return {"twist": self.twist.copy(), "x_err": self.x_err.copy(),
                "manipulability": self.manipulability}

    def set_state(self, state: dict) -> None:
        self.twist = np.array(state["twist"], dtype=float).reshape(6)
        self.x_err = np.array(state["x_err"], dtype=float).reshape(6)
        self.manipulability = float(state["manipulability"])

    def step(self, q, wrench_meas, wrench_des, twist_des) -> np.ndarray:
        """Joint velocity command for this period (eq. 23-25); returns a new array."""
        qd, tw, xe, _T, w = self._f(q, self.twist, self.x_err, wrench_meas, wrench_des,
                                    twist_des)
        self.twist = tw.copy()
        self.x_err = xe.copy()
        self.manipulability = float(w[0])
        return qd.copy()
