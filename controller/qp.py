"""One small interface over the two QP solvers the laws use: ProxQP (dense) and DAQP.

Problem form (both backends):

    minimize 1/2 x^T H x + g^T x
    s.t.     A x = b,   l <= C x <= u,   lb <= x <= ub

ProxQP settings follow what its 0.8.0 release needs for exact answers: absolute tolerance
1e-9 with no relative part, the duality-gap check on with a tight gap tolerance (otherwise
x can be off by 1e-5), and the default initial guess (WARM_START_WITH_PREVIOUS_RESULT
returns wrong "solved" results when H changes, and COLD_START_WITH_PREVIOUS_RESULT was seen
to stall for a minute after an infeasible problem). DAQP (a dual active-set solver) is every
law's default backend (the MPC's since issue 12, when ProxQP called feasible MPC problems
primal infeasible); ProxQP is the independent second backend that the tests compare against.
Whatever the backend, ``QPResult.solved`` false means x is not an answer to apply.

Duet does not take a solver's word for an optimum: an answer counts as solved only when the
solver reports one *and* it passes Duet's own check of the KKT conditions (:func:`kkt_ok`,
on x and the solver's multipliers), the same check, with the same tolerances, as the native
FMUs' laws make (fmu.native.qp_laws). A solver that stops early (ProxQP's iteration limit,
which is reached on different problems on different machines) or that calls a wrong point
optimal gives ``solved`` false, a status that says which, and the laws keep their last
solved output.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import daqp
import numpy as np
import proxsuite

BACKENDS = ("proxsuite", "daqp")
_SOLVED = proxsuite.proxqp.QPSolverOutput.PROXQP_SOLVED
_INFEASIBLE = proxsuite.proxqp.QPSolverOutput.PROXQP_PRIMAL_INFEASIBLE


#: relative tolerances of :func:`kkt_ok`: rows and complementarity, then stationarity (the
#: contact QP's phase 2, whose Hessian has eps = 1e-6 in it, meets its rows to 2e-8 N with
#: multipliers of 140: what DAQP reports as optimal)
KKT_TOL = (1e-6, 1e-9)
#: appended to the status of an answer the solver called optimal and :func:`kkt_ok` refused
KKT_REFUSED = " (refused: fails the KKT check)"


def kkt_ok(H, g, A, lo, hi, x, lam, tol: tuple = KKT_TOL) -> bool:
    """Whether x with multipliers lam solves min 1/2 x'Hx + g'x s.t. lo <= A x <= hi (KKT
    conditions; lam > 0 at an upper bound, < 0 at a lower, H x + g + A' lam = 0), with
    (tp, td) = tol: violation <= tp (1 + |Ax|) per row; lam+ (hi - Ax) + lam- (Ax - lo) <=
    tp (1 + |lam|)(1 + |Ax|) per row; |H x + g + A' lam| <= td (1 + max|g| + max|H x|)."""
    tp, td = tol
    x, lam = np.asarray(x, float), np.asarray(lam, float)
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(lam))):
        return False
    r = A @ x
    scale = 1.0 + np.abs(r)
    if np.any(lo - r > tp * scale) or np.any(r - hi > tp * scale):
        return False
    up, down = np.maximum(lam, 0.0), np.maximum(-lam, 0.0)
    # towards an infinite bound the multiplier itself must be ~0 (slack taken as the scale)
    with np.errstate(invalid="ignore"):
        s_hi = np.where(np.isfinite(hi), hi - r, scale)
        s_lo = np.where(np.isfinite(lo), r - lo, scale)
    if np.any(up * s_hi + down * s_lo > tp * (1.0 + np.abs(lam)) * scale):
        return False
    Hx = H @ x
    stat = np.abs(Hx + g + A.T @ lam)
    return bool(np.all(stat <= td * (1.0 + np.max(np.abs(g), initial=0.0)
                                     + np.max(np.abs(Hx), initial=0.0))))


@dataclass
class QPResult:
    """Solution, objective 1/2 x'Hx + g'x, and whether it is optimal: the solver reports an
    optimum and the answer passes :func:`kkt_ok`."""

    x: np.ndarray
    objective: float
    solved: bool
    status: str
    iterations: int
    infeasible: bool = False  # the solver proved the constraints primal infeasible


class ProxQPSolver:
    """A reusable ProxQP dense solver for problems of fixed dimensions."""

    def __init__(self, n: int, n_eq: int, n_in: int, box: bool, eps: float = 1e-9,
                 max_iter: int = 1000):
        self.n, self.n_eq, self.n_in, self.box = n, n_eq, n_in, box
        self._qp = proxsuite.proxqp.dense.QP(n, n_eq, n_in, box)
        s = self._qp.settings
        s.eps_abs = eps
        s.eps_rel = 0.0
        s.check_duality_gap = True
        s.eps_duality_gap_abs = eps
        s.eps_duality_gap_rel = 0.0
        s.max_iter = max_iter
        s.verbose = False
        s.initial_guess = proxsuite.proxqp.InitialGuess.EQUALITY_CONSTRAINED_INITIAL_GUESS
        self._initialized = False

    def solve(self, H, g, A=None, b=None, C=None, l=None, u=None, lb=None, ub=None) -> QPResult:
        args = (H, g, A, b, C, l, u)
        if self.box:
            args = args + (lb, ub)
        if not self._initialized:
            self._qp.init(*args)
            self._initialized = True
        else:
            self._qp.update(*args)
        self._qp.solve()
        r = self._qp.results
        status, x = r.info.status, np.array(r.x)
        solved, name = status == _SOLVED, status.name
        if solved:  # rows stacked [A; C; box], multipliers [y; z] as ProxQP orders them
            blocks = [(A, b, b)] if self.n_eq else []
            blocks += [(C, l, u)] if self.n_in else []
            blocks += [(np.eye(self.n), lb, ub)] if self.box else []
            if blocks:
                M = np.vstack([np.atleast_2d(m) for m, _, _ in blocks])
                lo = np.concatenate([np.ravel(v) for _, v, _ in blocks]).astype(float)
                hi = np.concatenate([np.ravel(v) for _, _, v in blocks]).astype(float)
            else:
                M, lo, hi = np.zeros((0, self.n)), np.zeros(0), np.zeros(0)
            lam = np.concatenate([np.array(r.y), np.array(r.z)])
            if not kkt_ok(np.asarray(H, float), np.asarray(g, float), M, lo, hi, x, lam):
                solved, name = False, name + KKT_REFUSED
        return QPResult(x, r.info.objValue, solved, name, r.info.iter, status == _INFEASIBLE)


class DAQPSolver:
    """DAQP through its Python API, with the same call signature as :class:`ProxQPSolver`.

    Rows are stacked as [box; A (equalities); C]; infinite bounds become +-1e20 (DAQP wants
    finite numbers). The stacked matrix and bound vectors are preallocated, and one
    ``daqp.Model`` is set up on the first solve and updated with each problem's data after
    it (its workspace is kept; what ``daqp.solve`` would allocate and set up anew). Every
    solve starts cold, from the constraint senses of the set-up (no working set carried
    over), so an answer depends on its problem alone: the same bits as ``daqp.solve``.
    """

    BIG = 1e20

    def __init__(self, n: int, n_eq: int, n_in: int, box: bool, eps: float = 1e-10,
                 eps_prox: float = 0.0):
        self.n, self.n_eq, self.n_in, self.box = n, n_eq, n_in, box
        self.eps, self.eps_prox = eps, eps_prox
        nb = n if box else 0
        self._nb = nb
        self._A = np.zeros((n_eq + n_in, n))
        self._lo = np.zeros(nb + n_eq + n_in)
        self._hi = np.zeros(nb + n_eq + n_in)
        self._sense = np.zeros(nb + n_eq + n_in, dtype=np.int32)
        self._sense[nb:nb + n_eq] = 5
        self._model = None

    def solve(self, H, g, A=None, b=None, C=None, l=None, u=None, lb=None, ub=None) -> QPResult:
        nb, ne = self._nb, self.n_eq
        if nb:
            self._lo[:nb], self._hi[:nb] = lb, ub
        if ne:
            self._A[:ne] = A
            self._lo[nb:nb + ne] = b
            self._hi[nb:nb + ne] = b
        if self.n_in:
            self._A[ne:] = C
            self._lo[nb + ne:] = l
            self._hi[nb + ne:] = u
        np.clip(self._lo, -self.BIG, self.BIG, out=self._lo)
        np.clip(self._hi, -self.BIG, self.BIG, out=self._hi)
        return self.solve_stacked(H, np.ascontiguousarray(g, float), self._A, self._lo,
                                  self._hi)

    def solve_stacked(self, H, g, A, lo, hi, new_H: bool = True) -> QPResult:
        """Solve with the rows already stacked (class docstring): A (rows x n, C order), lo
        and hi finite (box rows first). ``new_H=False`` says H is the previous solve's: the
        model keeps its factorization (H is then read at the set-up only)."""
        m = self._model
        if m is None:
            m = daqp.Model()
            m.settings = {"primal_tol": self.eps, "dual_tol": self.eps,
                          "eps_prox": self.eps_prox}
            flag = m.setup(np.ascontiguousarray(H, float), g, A, hi, lo, self._sense)[0]
            if flag < 0:
                raise RuntimeError(f"DAQP set-up failed (exit flag {flag})")
            self._model = m
        elif not new_H:
            m.update(f=g, A=A, bupper=hi, blower=lo, sense=self._sense)
        else:
            m.update(H=np.ascontiguousarray(H, float), f=g, A=A, bupper=hi, blower=lo,
                     sense=self._sense)
        x, fval, flag, info = m.solve()
        x = np.asarray(x, float)
        # DAQP exit flags: 1 optimal (2 soft-optimal), -1 primal infeasible.
        solved, name = flag in (1, 2), f"DAQP_EXIT_{flag}"
        if solved:  # rows [box; A] (class docstring), multipliers in that order
            nb = self._nb
            M = np.vstack([np.eye(self.n), A]) if nb else A
            if not kkt_ok(H, g, M, lo, hi, x, np.asarray(info["lam"], float)):
                solved, name = False, name + KKT_REFUSED
        return QPResult(x, float(fval), solved, name, int(info.get("iterations", 0)),
                        flag == -1)


def daqp_bounds_sx(v):
    """v clipped to [-BIG, BIG] (DAQPSolver.BIG): infinite bounds as DAQP takes them, the
    clip DAQPSolver.solve applies to its bounds, as a casadi expression (a NaN becomes
    -BIG: callers refuse NaN inputs before)."""
    return ca.fmin(ca.fmax(v, -DAQPSolver.BIG), DAQPSolver.BIG)


def make_solver(backend: str, n: int, n_eq: int, n_in: int, box: bool,
                max_iter: int = 1000):
    """A solver of the named backend (``proxsuite`` or ``daqp``) for fixed dimensions."""
    if backend == "proxsuite":
        return ProxQPSolver(n, n_eq, n_in, box, max_iter=max_iter)
    if backend == "daqp":
        return DAQPSolver(n, n_eq, n_in, box)
    raise ValueError(f"QP backend must be one of {BACKENDS}, got {backend!r}")
