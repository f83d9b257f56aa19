"""The transported box as a rigid body (transport paper, Sec. III-A, eq. 1-4 and 8-10).

Frames: {w} is the world frame with z up, {b} the box frame at its centre of mass; ``R`` is
R_wb (b-coordinates to w). Gravity is the vector ``GRAVITY`` (0, 0, -9.81) m/s^2 in {w}; the
paper writes f_g = [0 0 mg] with its own sign convention.

The translational state is x = [p^w, v^b] (position in {w}, velocity of the centre in {b}).
The paper's eq. 4 writes R_wb^T v^b for the position rate and S(w) M vdot^b in the velocity
rate; with R = R_wb mapping {b} to {w} the consistent forms are pdot = R v^b and
vdot^b = -w x v^b + f^b / m, which is what is implemented.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from .spatial import skew

GRAVITY = np.array([0.0, 0.0, -9.81])


@dataclass(frozen=True)
class BoxParams:
    """Mass, principal inertia and size of the box (transport paper, Sec. V-A)."""

    mass: float = 0.28
    size: tuple[float, float, float] = (0.210, 0.250, 0.110)  # x, y, z extent in {b}, m
    gravity: tuple[float, float, float] = tuple(GRAVITY)

    def __post_init__(self):
        if not np.isfinite(self.mass) or self.mass <= 0:
            raise ValueError(f"box mass must be positive and finite, got {self.mass}")
        if any((not np.isfinite(s)) or s <= 0 for s in self.size):
            raise ValueError(f"box size must be positive, got {self.size}")

    @property
    def inertia(self) -> np.ndarray:
        """Diagonal inertia of a solid cuboid of this mass and size (kg m^2)."""
        a, b, c = self.size
        m = self.mass
        return np.diag([m * (b * b + c * c), m * (a * a + c * c), m * (a * a + b * b)]) / 12.0


def gravity_wrench_body(R_wb, p_wb, params: BoxParams) -> np.ndarray:
    """Gravity wrench in {b} (transport paper, equation after eq. 1).

    The world wrench of gravity acting at the centre, (m g, p x m g) about the world origin,
    mapped into {b} by [[R^T, 0], [-R^T S(p), R^T]]; its moment about the centre is zero.
    """
    R_wb = np.asarray(R_wb, dtype=float)
    p_wb = np.asarray(p_wb, dtype=float)
    f = params.mass * np.asarray(params.gravity)
    G_world = np.concatenate([f, np.cross(p_wb, f)])
    # Inverse of wrench_transform(R_wb, p_wb): {w} (about world origin) to {b}.
    X_bw = np.zeros((6, 6))
    X_bw[:3, :3] = R_wb.T
    X_bw[3:, 3:] = R_wb.T
    X_bw[3:, :3] = -R_wb.T @ skew(p_wb)
    return X_bw @ G_world


def body_acceleration(v_b, w_b, wrench_b, params: BoxParams) -> np.ndarray:
    """Newton-Euler accelerations [vdot^b; wdot^b] (transport paper, eq. 2-3)."""
    m, I = params.mass, params.inertia
    Minv = np.diag(np.concatenate([np.full(3, 1.0 / m), 1.0 / np.diag(I)]))
    A = np.zeros((6, 6))
    A[:3, :3] = skew(w_b) * m
    A[3:, 3:] = skew(w_b) @ I
    return -Minv @ A @ np.concatenate([v_b, w_b]) + Minv @ np.asarray(wrench_b, dtype=float)


def translational_rhs(x, f_b, R_wb, w_b, mass: float, lib=np):
    """State-space translational dynamics xdot = f(x, f^b) (transport paper, eq. 4)."""
    v = x[3:6]
    if lib is np:
        return np.concatenate([R_wb @ v, -np.cross(w_b, v) + f_b / mass])
    return ca.vertcat(ca.mtimes(R_wb, v), -ca.cross(w_b, v) + f_b / mass)


@dataclass(frozen=True)
class LinearModel:
    """x+ = A x + B u + c + Ts/m f_e: the discretized, linearized model (eq. 9-10, 13).

    ``c`` collects the known affine part (gravity, and the linearization offset).
    """

    A: np.ndarray
    B: np.ndarray
    c: np.ndarray
    E: np.ndarray  # maps f_e (in {b}) into the next state


def _discrete_casadi(ts: float):
    """casadi Function of the explicit-Euler discretization (eq. 8) and its Jacobians (eq. 10)."""
    x = ca.SX.sym("x", 6)
    u = ca.SX.sym("u", 3)
    fe = ca.SX.sym("fe", 3)
    R = ca.SX.sym("R", 3, 3)
    w = ca.SX.sym("w", 3)
    m = ca.SX.sym("m")
    g = ca.SX.sym("g", 3)
    f_b = ca.mtimes(R.T, m * g) + fe + u  # f^b = f_g + f_e + f_c
    xn = x + ts * translational_rhs(x, f_b, R, w, m, lib=ca)
    A = ca.jacobian(xn, x)
    B = ca.jacobian(xn, u)
    E = ca.jacobian(xn, fe)
    return ca.Function("box_discrete", [x, u, fe, R, w, m, g], [xn, A, B, E],
                       ["x", "u", "fe", "R", "w", "m", "g"], ["x_next", "A", "B", "E"])


_DISCRETE: dict[float, ca.Function] = {}


def discrete_step(x, u, f_e, R_wb, w_b, params: BoxParams, ts: float) -> np.ndarray:
    """One explicit-Euler step of eq. 4 over ``ts`` (transport paper, eq. 8)."""
    f = _DISCRETE.setdefault(ts, _discrete_casadi(ts))
    return np.asarray(f(x, u, f_e, R_wb, w_b, params.mass, params.gravity)[0]).ravel()


def linearize(x_ref, u_ref, R_wb, w_b, params: BoxParams, ts: float) -> LinearModel:
    """Linearize the discretized model about (x_ref, u_ref) (transport paper, eq. 9-10)."""
    f = _DISCRETE.setdefault(ts, _discrete_casadi(ts))
    xn, A, B, E = (np.asarray(v) for v in f(x_ref, u_ref, np.zeros(3), R_wb, w_b,
                                            params.mass, params.gravity))
    xn = xn.ravel()
    c = xn - A @ np.asarray(x_ref, dtype=float) - B @ np.asarray(u_ref, dtype=float)
    return LinearModel(A, B, c, E)


def simulate_rigid_body(state, wrench_b, params: BoxParams, dt: float) -> dict:
    """Integrate the full Newton-Euler body (eq. 1) over ``dt`` with one RK4 step.

    ``state`` holds ``p`` (w), ``R`` (R_wb), ``v`` (b), ``w`` (b); the wrench is in {b} and
    held over the step. Used as the "true" box in controller-only closed loops.
    """
    def deriv(p, R, v, w):
        acc = body_acceleration(v, w, wrench_b, params)
        return R @ v, R @ skew(w), acc[:3], acc[3:]

    p, R, v, w = (np.asarray(state[k], dtype=float) for k in ("p", "R", "v", "w"))
    k1 = deriv(p, R, v, w)
    k2 = deriv(p + dt / 2 * k1[0], R + dt / 2 * k1[1], v + dt / 2 * k1[2], w + dt / 2 * k1[3])
    k3 = deriv(p + dt / 2 * k2[0], R + dt / 2 * k2[1], v + dt / 2 * k2[2], w + dt / 2 * k2[3])
    k4 = deriv(p + dt * k3[0], R + dt * k3[1], v + dt * k3[2], w + dt * k3[3])
    comb = [a + dt / 6 * (b1 + 2 * b2 + 2 * b3 + b4)
            for a, b1, b2, b3, b4 in zip((p, R, v, w), k1, k2, k3, k4, strict=True)]
    U, _, Vt = np.linalg.svd(comb[1])  # re-orthonormalise the rotation
    return {"p": comb[0], "R": U @ Vt, "v": comb[2], "w": comb[3]}
