"""Extended state observers of the box's external force (transport paper, Sec. III-B).

In world coordinates the box's translational dynamics decouple (eq. 6): for each axis,
xddot = u_known + d, with u_known the acceleration of the known forces (contact forces and
gravity, i.e. the applied body force over the model mass) and d the unknown one. Because
x1 = p^w and x2 = R v^b, H(x1, x2) of eq. 6 is R S(w) v - R S(w) v = 0 exactly.

Each axis carries the observer of eq. 7, stepped by explicit Euler at its own period h:

    e   = z1 - y
    z1 += h (z2 - beta1 e)
    z2 += h (z3 + U - beta2 gamma(e, alpha1, delta))
    z3 += h (-beta3 gamma(e, alpha2, delta))

and the estimated external force is f_e = B^-1 z3 = m R^T z3 in {b} (m z3 in {w}).

Release gate: ``update(..., released=False)`` runs the z1, z2 rows but holds z3 (the
disturbance integrator) where it is, so a force the observer must not learn (the table's
support before lift-off) never enters the estimate; the component decides when to release.

Ramp lag: in its linear zone (|e| <= delta) the observer is linear with the injection gains
l1 = beta1, l2 = beta2 delta^(alpha1 - 1), l3 = beta3 delta^(alpha2 - 1); its characteristic
polynomial is s^3 + l1 s^2 + l2 s + l3 and z3 / d = l3 / (s^3 + l1 s^2 + l2 s + l3). For a
ramp d = r t the error d - z3 settles at r l2 / l3 (final value theorem), i.e. the estimate
lags a ramp by l2 / l3 seconds: 0.281 s for Table I's gains (:func:`ramp_lag`).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from .casadi_call import BufferedFunction, dense_function
from .finite import squares_finite
from .observer_rules import LAW_RULES
from .rules import check


def fal(e, alpha: float, delta: float):
    """Han's nonlinear gain gamma(e, alpha, delta) (transport paper, function under eq. 7)."""
    e = np.asarray(e, dtype=float)
    lin = e / abs(delta) ** (1.0 - alpha)
    return np.where(np.abs(e) <= delta, lin, np.abs(e) ** alpha * np.sign(e))


@dataclass
class ESOParams:
    """Gains of eq. 7; Table I of the transport paper gives the defaults."""

    beta: tuple[float, float, float] = (10.0, 50.0, 100.0)
    alpha: tuple[float, float] = (0.5, 0.25)
    delta: float = 0.1
    mass: float = 0.28  # model mass m in B^-1 = m R^T
    period: float = 1e-3  # discrete update period h, s

    def __post_init__(self):
        check(LAW_RULES, vars(self))


def ramp_lag(params: ESOParams | None = None, linear: bool = False) -> float:
    """Time by which the estimate lags a ramp disturbance in the linear zone: l2 / l3 (eq. 7).

    ``linear`` for the linear ESO (gamma(e) = e, so l2 / l3 = beta2 / beta3).
    """
    p = params or ESOParams()
    if linear:
        return p.beta[1] / p.beta[2]
    l2 = p.beta[1] * p.delta ** (p.alpha[0] - 1.0)
    l3 = p.beta[2] * p.delta ** (p.alpha[1] - 1.0)
    return l2 / l3


def observer_step_function(beta, alpha, delta: float, h: float, linear: bool,
                           axes: int) -> ca.Function:
    """casadi Function of one explicit-Euler step of eq. 7 for all axes: (z, y, u, r) -> z+.

    r in {0, 1} is the release gate: with r = 0 the z3 row is held.
    """
    z = ca.SX.sym("z", 3, axes)
    y = ca.SX.sym("y", axes)
    u = ca.SX.sym("u", axes)
    r = ca.SX.sym("released")
    e = z[0, :].T - y

    def gain(ev, a):
        if linear:
            return ev
        lin = ev / abs(delta) ** (1.0 - a)
        return ca.if_else(ca.fabs(ev) <= delta, lin, ca.fabs(ev) ** a * ca.sign(ev))

    b1, b2, b3 = beta
    z1n = z[0, :].T + h * (z[1, :].T - b1 * e)
    z2n = z[1, :].T + h * (z[2, :].T + u - b2 * gain(e, alpha[0]))
    z3n = z[2, :].T + r * h * (-b3 * gain(e, alpha[1]))
    return dense_function("eso_step", [z, y, u, r], [ca.horzcat(z1n, z2n, z3n).T],
                          ["z", "y", "u", "released"], ["z_next"])


class NESO:
    """Nonlinear extended state observer, one per world axis (transport paper, eq. 7).

    ``update(y, f_applied_w)`` takes the measured position y (w) and the known applied force
    in {w} (contact forces plus gravity, as the controller commanded or measured them) and
    advances the observer by one period. ``force_world`` / ``force_body(R)`` give f_e.
    """

    def __init__(self, params: ESOParams | None = None, axes: int = 3):
        self.p = params or ESOParams()
        self.axes = axes
        self.z = np.zeros((3, axes))
        self._initialized = False
        self._linear = False
        self._f = None

    def _step_function(self) -> BufferedFunction:
        if self._f is None:
            self._f = BufferedFunction(observer_step_function(
                self.p.beta, self.p.alpha, self.p.delta, self.p.period, self._linear,
                self.axes))
        return self._f

    def reset(self, y0=None, v0=None, d0=None) -> None:
        """Start at position y0, velocity v0 and disturbance acceleration d0 (zeros default)."""
        self.z[:] = 0.0
        if y0 is not None:
            self.z[0] = y0
            self._initialized = True
        else:
            self._initialized = False
        if v0 is not None:
            self.z[1] = v0
        if d0 is not None:
            self.z[2] = d0

    def get_state(self) -> dict:
        """The observer's memory: z (3 x axes) and whether it has been started."""
        return {"z": self.z.copy(), "initialized": self._initialized}

    def set_state(self, state: dict) -> None:
        z = np.array(state["z"], dtype=float)
        if z.shape != self.z.shape:
            raise ValueError(f"observer state: z must have shape {self.z.shape}, got {z.shape}")
        self.z = z
        self._initialized = bool(state["initialized"])

    def _gains(self, e):
        """Nonlinear output-error injections (beta2 gamma(e, a1), beta3 gamma(e, a2))."""
        b1, b2, b3 = self.p.beta
        a1, a2 = self.p.alpha
        return b1 * e, b2 * fal(e, a1, self.p.delta), b3 * fal(e, a2, self.p.delta)

    def _check(self, y, f_applied_w):
        y = np.asarray(y, dtype=float)
        u = np.asarray(f_applied_w, dtype=float) / self.p.mass
        if y.shape != (self.axes,) or not squares_finite(y):
            raise ValueError(f"observer: measured position must be {self.axes} finite values")
        if u.shape != (self.axes,) or not squares_finite(u):
            raise ValueError(f"observer: applied force must be {self.axes} finite values")
        if not self._initialized:
            self.z[0] = y
            self._initialized = True
        return y, u

    def update(self, y, f_applied_w, released: bool = True) -> np.ndarray:
        """One explicit-Euler step of eq. 7 (generated code); returns z3 (w).

        ``released=False`` holds z3 (see the module's release gate).
        """
        y, u = self._check(y, f_applied_w)
        self.z = self._step_function()(self.z, y, u, 1.0 if released else 0.0)[0].copy()
        return self.z[2]

    def update_reference(self, y, f_applied_w, released: bool = True) -> np.ndarray:
        """The same step as :meth:`update` in plain numpy (the readable reference)."""
        y, u = self._check(y, f_applied_w)
        h = self.p.period
        z1, z2, z3 = self.z
        e = z1 - y
        g1, g2, g3 = self._gains(e)
        z3n = z3 + h * (-g3) if released else z3
        self.z = np.stack([z1 + h * (z2 - g1), z2 + h * (z3 + u - g2), z3n])
        return self.z[2]

    @property
    def position(self) -> np.ndarray:
        return self.z[0].copy()

    @property
    def velocity(self) -> np.ndarray:
        return self.z[1].copy()

    @property
    def force_world(self) -> np.ndarray:
        """Estimated external force in {w}: m z3."""
        return self.p.mass * self.z[2]

    def force_body(self, R_wb) -> np.ndarray:
        """Estimated external force in {b}: f_e = B^-1 z3 = m R^T z3."""
        return np.asarray(R_wb).T @ self.force_world


class LinearESO(NESO):
    """Linear extended state observer of the same structure (gamma(e) = e).

    By default the gains are placed by bandwidth, beta = (3 w0, 3 w0^2, w0^3): all three
    observer poles at -w0.
    """

    def __init__(self, omega0: float = 10.0, params: ESOParams | None = None, axes: int = 3):
        if not omega0 > 0:
            raise ValueError(f"linear ESO bandwidth omega0 must be positive, got {omega0}")
        base = params or ESOParams()
        super().__init__(ESOParams(beta=(3 * omega0, 3 * omega0**2, omega0**3),
                                   alpha=(1.0, 1.0), delta=base.delta, mass=base.mass,
                                   period=base.period), axes)
        self._linear = True

    def _gains(self, e):
        b1, b2, b3 = self.p.beta
        return b1 * e, b2 * e, b3 * e
