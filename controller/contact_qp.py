"""Contact forces that realize the MPC's body force inside the friction cones (transport
paper, Sec. IV-A, eq. 18-21).

The grasp is n = 8 contact points, the corners of the two end-effector pads. Each contact i
has an inward unit normal n_i (pointing into the box) and tangents o_i, t_i; its force f_i
(exerted by the pad on the box) must lie in the linearized friction pyramid of eq. 18:

    mu n_i.f_i -+ o_i.f_i >= 0,   mu n_i.f_i -+ t_i.f_i >= 0,   f_L <= n_i.f_i <= f_U

(the four facets, then the normal-force bounds). The design coefficient mu_qp = margin * mu
leaves a safety margin to the physical mu.

The friction reserve rule (:func:`reserve_margin`). The QP picks the least squeeze, so every
corner sits on the mu_qp pyramid and the grip can take an unforeseen load of
m g (1/margin - 1) at the nominal load m g before it slips. A load the controller does not
yet know about grows for as long as the observer lags it and the command waits for the next
MPC period, so with a disturbance rising at ``disturbance_rate`` r the reserve must cover
r (lag + delay):

    m g (1/margin - 1) = r (lag + delay)   =>   margin = m g / (m g + r (lag + delay))

with lag the NESO's ramp lag (controller.observer.ramp_lag: 0.281 s for Table I's gains)
and delay one MPC period (0.1 s). r = 4 N/s is a design value: how fast a person's
deliberate push on a carried box rises (a few newtons within about half a second); the
paper does not give one. Defaults: reserve R = 1.52 N, margin 0.643, mu_qp = 0.116.

The margin keeps R at the nominal load and more above it (a heavier load has a larger
reserve, which carries experiment B's 200 g step), but less below it: with a push that
lifts the box the grip relaxes, and when the push is let go at r the load returns faster
than the reserve (an upward 2 N push dropped the box as it ended). So the QP also keeps R
itself at any load: the physical pyramid with R / n to spare on every facet
(``reserve``; :func:`grasp_constraints`). Together the grip keeps max(R, L (1/margin - 1))
at a load L.

The paper's objective (eq. 19), min ||f_c - G f||^2, has a whole set of minimizers when
the demand is feasible; the solver would then stop anywhere in it, and a lightly
regularized version misses the demand by ~1e-3. So the QP is solved in two phases:

1. min ||f||^2  s.t.  G f = f_c  and eq. 18:  the demand exactly, with the least squeeze;
2. only if (1) is infeasible: min ||G f - f_c||^2 + eps ||f||^2  s.t.  eq. 18 (eq. 19-20),
   and the result is flagged ``saturated``.

The result is ``solved`` when the phase it comes from returned an optimum: phase 1 meeting
the demand, or phase 2 (a saturated least-squares optimum is a solved problem; phase 2 is
always feasible, so it fails only when its solvers do). When neither phase returned one,
the forces are whatever the last solver left and must not be applied; the law keeps no
state, so holding the previous command is the caller's part (fmu.components.contact_qp).

Backends: DAQP (dual active set) by default, ProxQP selectable (``backend="proxsuite"``);
the tests solve every instance with both and compare. DAQP is the default because on this
machine it solves these 24-variable problems exactly in ~110 us median where ProxQP needs
~340 us (about 20 us per iteration; the MPC + contact QP budget is 300 us), and because
ProxQP does not converge on demands very close to zero (|f_c| below ~1e-5 N), where the
lower normal-force bounds of both pads are active with zero multipliers (strict
complementarity fails). When the primary backend reports neither an optimum nor primal
infeasibility, the phase is solved again by the ``fallback`` backend and ``status`` says so.
Each phase keeps its own DAQP model (controller.qp: set up once, its factorization of the
constant Hessian kept; ~25 us a solve since issue 14).

The rows can come from a grasp (:meth:`ContactQP.solve`: numpy, :func:`grasp_constraints`)
or already built (:meth:`ContactQP.solve_constraints`): the contact-QP component generates
them with the read-out of eq. 21 from the pose and joint positions in one compiled casadi
call (the ``*_sx`` functions here and fmu.components.geometry.grasp_function), with mu,
mu_qp, the force bounds and the reserve as inputs.

G holds the force rows of the grasp matrix (sum of the contact forces, in {b}); with
``moment_rows=True`` it adds the moment rows (sum of r_i x f_i about the box origin), and the
demand is then a 6-vector.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from .finite import squares_finite
from .observer import ramp_lag
from .qp import DAQPSolver, make_solver


def reserve_margin(mass: float, rate: float, lag: float, delay: float,
                   g: float = 9.81) -> float:
    """Friction margin whose reserve at the load m g covers rate x (lag + delay) (module doc)."""
    load = mass * g
    return load / (load + rate * (lag + delay))


@dataclass(frozen=True)
class ContactQPParams:
    """Friction, margins and bounds of eq. 18-20 (defaults from the transport paper)."""

    mu: float = 0.18
    margin: float = 0.0  # mu_qp = margin * mu; 0: from the reserve rule (reserve_margin)
    disturbance_rate: float = 4.0  # N/s, r of the reserve rule (a person's push)
    observer_lag: float = 0.0  # s; 0: the ramp lag of Table I's NESO gains
    command_delay: float = 0.1  # s, from an estimate to the grip that answers it (one Ts)
    mass: float = 0.28  # kg, the nominal load m of the reserve rule
    reserve: float = -1.0  # N kept along each tangent at any load; < 0: the rule's r (lag + delay)
    f_lower: float = 0.25  # N, per contact point
    f_upper: float = 15.0  # N, per contact point
    moment_rows: bool = False
    ls_regularization: float = 1e-6  # eps of phase 2
    backend: str = "daqp"
    fallback: str | None = "proxsuite"  # for phases the first neither solves nor proves infeasible
    tolerance: float = 1e-7  # demand residual below which phase 1 counts as exact

    def __post_init__(self):
        if not (math.isfinite(self.mu) and self.mu > 0):
            raise ValueError(f"contact_qp mu must be positive, got {self.mu}")
        for name in ("disturbance_rate", "observer_lag", "command_delay"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"contact_qp {name} must be >= 0, got {v}")
        if not (math.isfinite(self.mass) and self.mass > 0):
            raise ValueError(f"contact_qp mass must be positive, got {self.mass}")
        if not math.isfinite(self.reserve):
            raise ValueError(f"contact_qp reserve must be finite, got {self.reserve}")
        lag = self.observer_lag or ramp_lag()
        if self.reserve < 0:
            object.__setattr__(self, "reserve",
                               self.disturbance_rate * (lag + self.command_delay))
        if self.margin == 0.0:
            object.__setattr__(self, "margin", reserve_margin(
                self.mass, self.disturbance_rate, lag, self.command_delay))
        if not 0 < self.margin <= 1:
            raise ValueError(f"contact_qp margin must be in (0, 1], got {self.margin}")
        if not 0 <= self.f_lower < self.f_upper:
            raise ValueError("contact_qp needs 0 <= f_lower < f_upper, got "
                             f"{self.f_lower}, {self.f_upper}")

    @property
    def mu_qp(self) -> float:
        return self.margin * self.mu


@dataclass(frozen=True)
class Grasp:
    """Contact points, inward normals and tangents (each (n, 3), in {b}) of one grasp."""

    points: np.ndarray
    normals: np.ndarray
    tangents_o: np.ndarray
    tangents_t: np.ndarray

    @property
    def n(self) -> int:
        return len(self.points)


def pad_corners(center, R_pad, size=(0.08, 0.05)) -> np.ndarray:
    """The 4 corners (4, 3) of a rectangular pad centred at ``center`` with axes ``R_pad``.

    The pad's local x and y span the rectangle (``size`` = extent along x, y); its local z is
    the face normal. All in the frame ``center`` and ``R_pad`` are given in.
    """
    a, b = size[0] / 2.0, size[1] / 2.0
    local = np.array([[a, b, 0], [-a, b, 0], [-a, -b, 0], [a, -b, 0]], dtype=float)
    return np.asarray(center, float) + local @ np.asarray(R_pad, float).T


def pad_axes(normal, along=(1.0, 0.0, 0.0)) -> np.ndarray:
    """Pad axes (columns x, y, z) whose z is ``normal`` (into the box) and x is ``along``."""
    n = np.asarray(normal, float)
    n = n / np.linalg.norm(n)
    a = np.asarray(along, float)
    x = a - (a @ n) * n
    x = x / np.linalg.norm(x)
    return np.column_stack([x, np.cross(n, x), n])


def two_pad_grasp(half_width: float, size=(0.08, 0.05)) -> Grasp:
    """Pads centred on the box's -y and +y faces (at +-half_width), pressing inwards."""
    return grasp_from_pads([((0.0, -half_width, 0.0), pad_axes((0, 1, 0))),
                            ((0.0, half_width, 0.0), pad_axes((0, -1, 0)))], size)


def grasp_from_pads(pads, size=(0.08, 0.05)) -> Grasp:
    """Grasp of all pads: each pad is (center, R_pad) in {b}, its local z pointing into the box."""
    pts, nrm, to, tt = [], [], [], []
    for center, R_pad in pads:
        R_pad = np.asarray(R_pad, float)
        c = pad_corners(center, R_pad, size)
        pts.append(c)
        nrm.append(np.tile(R_pad[:, 2], (4, 1)))
        to.append(np.tile(R_pad[:, 0], (4, 1)))
        tt.append(np.tile(R_pad[:, 1], (4, 1)))
    return Grasp(np.vstack(pts), np.vstack(nrm), np.vstack(to), np.vstack(tt))


def grasp_matrix(grasp: Grasp, moment_rows: bool = False) -> np.ndarray:
    """Grasp matrix G (3 x 3n; 6 x 3n with moment rows): f_c = G f (transport paper, IV-A)."""
    F = np.tile(np.eye(3), (1, grasp.n))
    if not moment_rows:
        return F
    x, y, z = np.asarray(grasp.points, float).T
    M = np.zeros((3, grasp.n, 3))
    M[0, :, 1], M[0, :, 2] = -z, y
    M[1, :, 0], M[1, :, 2] = z, -x
    M[2, :, 0], M[2, :, 1] = -y, x
    return np.vstack([F, M.reshape(3, -1)])


def friction_pyramid(grasp: Grasp, mu: float, f_lower: float, f_upper: float):
    """Rows C (5n x 3n) and bounds l, u of eq. 18: four facets, then the normal-force bounds."""
    n = grasp.n
    cn = np.array([mu, mu, mu, mu, 1.0])[None, :, None]
    blocks = (cn * grasp.normals[:, None, :] + _CO * grasp.tangents_o[:, None, :]
              + _CT * grasp.tangents_t[:, None, :])
    flat, lo, hi = _pyramid_layout(n, float(f_lower), float(f_upper))
    C = np.zeros((5 * n, 3 * n))
    C.ravel()[flat] = blocks.ravel()
    return C, lo, hi


def constraint_rows(p: ContactQPParams) -> int:
    """Rows per contact of :func:`grasp_constraints`: 5, and 4 more with an absolute reserve."""
    return 9 if p.reserve > 0 else 5


def grasp_constraints(grasp: Grasp, p: ContactQPParams):
    """Rows C, l, u on the contact forces: eq. 18 with mu_qp (the relative margin), and with
    ``reserve`` R > 0 also the physical pyramid with R / n to spare on every facet,
    mu n.f -+ o.f >= R / n, so that the contacts together keep R along each tangent at any
    load (module docstring, the reserve rule)."""
    C, lo, hi = friction_pyramid(grasp, p.mu_qp, p.f_lower, p.f_upper)
    if p.reserve <= 0:
        return C, lo, hi
    C2, _, _ = friction_pyramid(grasp, p.mu, 0.0, np.inf)
    facets = np.tile([True, True, True, True, False], grasp.n)
    n4 = 4 * grasp.n
    return (np.vstack([C, C2[facets]]), np.concatenate([lo, np.full(n4, p.reserve / grasp.n)]),
            np.concatenate([hi, np.full(n4, np.inf)]))


_CO = np.array([-1.0, 1.0, 0.0, 0.0, 0.0])[None, :, None]
_CT = np.array([0.0, 0.0, -1.0, 1.0, 0.0])[None, :, None]


@functools.lru_cache(maxsize=32)
def _pyramid_layout(n: int, f_lower: float, f_upper: float):
    """Flat indices of the (5 x 3) diagonal blocks in C, and the row bounds (read-only)."""
    i, k, j = np.meshgrid(np.arange(n), np.arange(5), np.arange(3), indexing="ij")
    flat = ((5 * i + k) * (3 * n) + 3 * i + j).reshape(-1)
    lo = np.zeros((n, 5))
    hi = np.full((n, 5), np.inf)
    lo[:, 4] = f_lower
    hi[:, 4] = f_upper
    lo, hi = lo.reshape(-1), hi.reshape(-1)
    for a in (flat, lo, hi):
        a.flags.writeable = False
    return flat, lo, hi


def friction_pyramid_sx(normals, tangents_o, tangents_t, mu, f_lower, f_upper, facets=5):
    """Rows C and bounds l, u of eq. 18 as casadi expressions, in the layout of
    :func:`friction_pyramid` (normals, tangents: n x 3); ``facets=4`` leaves out the
    normal-force rows (and their bounds)."""
    n = normals.size1()
    zero = ca.SX.zeros(1, 3)
    blocks, lo, hi = [], [], []
    for i in range(n):
        nr, o, t = normals[i, :], tangents_o[i, :], tangents_t[i, :]
        rows = [mu * nr - o, mu * nr + o, mu * nr - t, mu * nr + t, nr + zero][:facets]
        blocks.append(ca.vertcat(*rows))
        lo += [ca.SX(0)] * 4 + [f_lower] * (facets - 4)
        hi += [ca.SX(ca.inf)] * 4 + [f_upper] * (facets - 4)
    return ca.diagcat(*blocks), ca.vertcat(*lo), ca.vertcat(*hi)


def grasp_constraints_sx(normals, tangents_o, tangents_t, prm, reserve: bool):
    """:func:`grasp_constraints` as casadi expressions; ``prm`` = (mu, mu_qp, f_lower,
    f_upper, reserve R), the reserve rows (R / n on every facet of the physical pyramid)
    present when ``reserve`` is true."""
    mu, mu_qp, f_lower, f_upper, r = (prm[i] for i in range(5))
    C, lo, hi = friction_pyramid_sx(normals, tangents_o, tangents_t, mu_qp, f_lower, f_upper)
    if not reserve:
        return C, lo, hi
    n = normals.size1()
    C2, lo2, hi2 = friction_pyramid_sx(normals, tangents_o, tangents_t, mu, 0, 0, facets=4)
    return ca.vertcat(C, C2), ca.vertcat(lo, lo2 + r / n), ca.vertcat(hi, hi2)


def grasp_matrix_sx(points, moment_rows: bool):
    """:func:`grasp_matrix` of contact points (n x 3) as a casadi expression."""
    n = points.size1()
    F = ca.repmat(ca.SX.eye(3), 1, n)
    if not moment_rows:
        return F
    return ca.vertcat(F, ca.horzcat(*[ca.skew(points[i, :].T) for i in range(n)]))


def sensor_wrench(forces, points_s, R_sb) -> np.ndarray:
    """Equivalent wrench in the sensor frame of one pad's contact forces (transport paper, eq. 21).

    ``forces`` (k, 3) are the forces the pad exerts on the box, in {b}; ``points_s`` (k, 3) the
    contact points in the sensor frame; ``R_sb`` rotates {b} into the sensor frame. Returns the
    wrench [force; moment about the sensor origin] that the pad applies, in the sensor frame,
    i.e. A_k(r_k,c) f_k. A wrist sensor that reports the wrench the environment exerts on the
    tool reads the negative of it.
    """
    f_s = np.asarray(forces, float) @ np.asarray(R_sb, float).T
    return np.concatenate([f_s.sum(axis=0), np.cross(points_s, f_s).sum(axis=0)])


def _norm(v) -> float:
    """||v||, as np.linalg.norm computes it for a vector (sqrt(v.v)) without its overhead."""
    return math.sqrt(v @ v)


@dataclass
class ContactResult:
    """Contact forces (n, 3) in {b}, what they produce, and whether the demand was met."""

    forces: np.ndarray
    achieved: np.ndarray  # G f
    saturated: bool
    residual: float  # ||G f - demand||
    objective: float
    status: str
    solved: bool  # the phase the forces come from returned an optimum (see the module doc)


class ContactQP:
    """Solver of eq. 18-20 for a fixed number of contact points (default 8)."""

    def __init__(self, params: ContactQPParams | None = None, n_contacts: int = 8):
        self.p = params or ContactQPParams()
        self.n = n_contacts
        m = 6 if self.p.moment_rows else 3
        self.m = m
        nv = 3 * n_contacts
        rows = constraint_rows(self.p) * n_contacts
        self._exact = [make_solver(b, nv, m, rows, False) for b in self._backends]
        self._ls = [make_solver(b, nv, 0, rows, False) for b in self._backends]
        self._eye = np.eye(nv)
        self._zeros = np.zeros(nv)
        self._G = None if self.p.moment_rows else np.tile(np.eye(3), (1, n_contacts))
        self._H1 = 2.0 * self._eye
        self._H2 = None if self._G is None else self._ls_hessian(self._G)

    @property
    def _backends(self):
        fb = self.p.fallback
        return [self.p.backend] + ([fb] if fb and fb != self.p.backend else [])

    @staticmethod
    def _first_solved(solvers, args, stacked=None, new_H=True):
        """Result of the first solver that reports an optimum (else the last result);
        DAQP solvers take the ``stacked`` rows (A, lo, hi) when they are given."""
        first = None
        for s in solvers:
            if stacked is not None and isinstance(s, DAQPSolver):
                res = s.solve_stacked(args[0], args[1], *stacked, new_H=new_H)
            else:
                res = s.solve(*args)
            if res.solved:
                if first is not None:
                    res.status = f"{res.status} (fallback after {first})"
                return res
            if res.infeasible:  # a proof of infeasibility is an answer: go to phase 2
                return res
            first = first or res.status
        return res

    def solve(self, demand, grasp: Grasp) -> ContactResult:
        """Contact forces for the body demand f_c ({b}); never raises on an unreachable one."""
        d = np.asarray(demand, dtype=float)
        if d.shape != (self.m,) or not squares_finite(d):
            raise ValueError(f"contact_qp: demand must be {self.m} finite values, got {d}")
        if grasp.n != self.n:
            raise ValueError(f"contact_qp: grasp has {grasp.n} contacts, solver built for {self.n}")
        G = self._G if self._G is not None else grasp_matrix(grasp, True)
        C, lo, hi = grasp_constraints(grasp, self.p)
        return self.solve_constraints(d, G, C, lo, hi)

    def solve_constraints(self, d, G, C, lo, hi, stacked=None) -> ContactResult:
        """The two phases (module docstring) for a demand d whose checks have passed and a
        grasp given by its rows: G (:func:`grasp_matrix`) and C, lo, hi
        (:func:`grasp_constraints`, or the same rows from :func:`grasp_constraints_sx`).
        ``stacked``, optional: the same rows as DAQP takes them (finite bounds, C order),
        (A1, lo1, hi1) = [G; C] with d as the bounds of G, then (A2, lo2, hi2) = C."""
        s1, s2 = (None, None) if stacked is None else (stacked[:3], stacked[3:])
        res = self._first_solved(self._exact, (self._H1, self._zeros, G, d, C, lo, hi), s1,
                                 False)
        if res.solved:
            ach = G @ res.x
            r = _norm(ach - d)
            if r <= self.p.tolerance:
                return ContactResult(res.x.reshape(-1, 3), ach, False, r, res.objective,
                                     res.status, True)
        H = self._H2 if self._G is not None else self._ls_hessian(G)
        res = self._first_solved(self._ls, (H, -2.0 * G.T @ d, None, None, C, lo, hi), s2,
                                 self._G is None)
        ach = G @ res.x
        return ContactResult(res.x.reshape(-1, 3), ach, True, _norm(ach - d),
                             res.objective, res.status, res.solved)

    def _ls_hessian(self, G) -> np.ndarray:
        """Phase 2's Hessian 2 (G'G + eps I) (eq. 19 with the regularization)."""
        return 2.0 * (G.T @ G + self.p.ls_regularization * self._eye)
