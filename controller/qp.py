"""One small interface over the two QP solvers the laws use: ProxQP (dense) and DAQP.

Problem form (both backends):

    minimize 1/2 x^T H x + g^T x
    s.t.     A x = b,   l <= C x <= u,   lb <= x <= ub

ProxQP settings follow what its 0.8.0 release needs for exact answers: absolute tolerance
1e-9 with no relative part, the duality-gap check on with a tight gap tolerance (otherwise
x can be off by 1e-5), and the default initial guess (WARM_START_WITH_PREVIOUS_RESULT
returns wrong "solved" results when H changes, and COLD_START_WITH_PREVIOUS_RESULT was seen
to stall for a minute after an infeasible problem). DAQP (a dual active-set solver) is the
independent second backend that the tests compare against.
"""

from __future__ import annotations

from dataclasses import dataclass

import daqp
import numpy as np
import proxsuite

BACKENDS = ("proxsuite", "daqp")
_SOLVED = proxsuite.proxqp.QPSolverOutput.PROXQP_SOLVED


@dataclass
class QPResult:
    """Solution, objective 1/2 x'Hx + g'x, and whether the solver reports it as optimal."""

    x: np.ndarray
    objective: float
    solved: bool
    status: str
    iterations: int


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
        status = r.info.status
        return QPResult(np.array(r.x), r.info.objValue, status == _SOLVED, status.name,
                        r.info.iter)


class DAQPSolver:
    """DAQP through its Python API, with the same call signature as :class:`ProxQPSolver`."""

    def __init__(self, n: int, n_eq: int, n_in: int, box: bool, eps: float = 1e-10,
                 eps_prox: float = 0.0):
        self.n, self.n_eq, self.n_in, self.box = n, n_eq, n_in, box
        self.eps, self.eps_prox = eps, eps_prox

    def solve(self, H, g, A=None, b=None, C=None, l=None, u=None, lb=None, ub=None) -> QPResult:
        rows, lo, hi, sense = [], [], [], []
        if self.box:
            lo.append(np.asarray(lb, float))
            hi.append(np.asarray(ub, float))
            sense.append(np.zeros(self.n, dtype=np.int32))
        if self.n_eq:
            rows.append(np.asarray(A, float))
            lo.append(np.asarray(b, float))
            hi.append(np.asarray(b, float))
            sense.append(np.full(self.n_eq, 5, dtype=np.int32))
        if self.n_in:
            rows.append(np.asarray(C, float))
            lo.append(np.asarray(l, float))
            hi.append(np.asarray(u, float))
            sense.append(np.zeros(self.n_in, dtype=np.int32))
        Amat = np.vstack(rows) if rows else np.zeros((0, self.n))
        lo_v = np.concatenate(lo) if lo else np.zeros(0)
        hi_v = np.concatenate(hi) if hi else np.zeros(0)
        # DAQP wants finite bounds: replace infinities by a large number.
        big = 1e20
        lo_v = np.clip(lo_v, -big, big)
        hi_v = np.clip(hi_v, -big, big)
        x, fval, flag, info = daqp.solve(np.ascontiguousarray(H, float),
                                         np.ascontiguousarray(g, float),
                                         np.ascontiguousarray(Amat), hi_v, lo_v,
                                         np.concatenate(sense) if sense else None,
                                         primal_tol=self.eps, dual_tol=self.eps,
                                         eps_prox=self.eps_prox)
        x = np.asarray(x, float)
        obj = float(0.5 * x @ H @ x + g @ x)
        return QPResult(x, obj, flag == 1, f"DAQP_EXIT_{flag}", int(info.get("iterations", 0)))


def make_solver(backend: str, n: int, n_eq: int, n_in: int, box: bool,
                max_iter: int = 1000):
    """A solver of the named backend (``proxsuite`` or ``daqp``) for fixed dimensions."""
    if backend == "proxsuite":
        return ProxQPSolver(n, n_eq, n_in, box, max_iter=max_iter)
    if backend == "daqp":
        return DAQPSolver(n, n_eq, n_in, box)
    raise ValueError(f"QP backend must be one of {BACKENDS}, got {backend!r}")
