"""Model predictive control of the box's translation (transport paper, Sec. III-C, eq. 11-17).

Two prediction models (``model``), both linearized with w = 0 (the paper assumes no
significant angular velocity) about the measured orientation R = R_wb, with x = [p^w; v^b],
u = f_c in {b} and a = f_e + m R^T g the known and estimated non-input forces ({b}):

* ``"admittance"`` (default): what the box does when two admittance-controlled arms hold it.
  Each arm's admittance (eq. 23, K = 0) moves its pad at v_ref + (F~ - M xddot) / B, with
  F~ the desired minus the actual pad force; with the box rigidly held by both pads and
  the box's own m a = (pad forces) + m g + f_ext,

      m_eff a + B_t (v - v_ref) = u + m g + f_ext,    B_t = sum of the arms' B (2 x 200),

  with m_eff = m + 2 (M + m_tool) = 3.3 kg: a first-order lag of m_eff / B_t = 8 ms, far
  below Ts. At the MPC's rate the box therefore creeps at a velocity set by the force
  balance, not accelerated by it:

      v_i = v_ref,i + (u_i + a) / B_t,    p_{i+1} = p_i + Ts R v_i          (i = 0..N-1)

  (the inertia term m_eff a_ref / B_t, 16 mm/s while the reference accelerates at 2 m/s^2,
  is left out). The cost's velocity term compares v_i with v_ref,i, u_ref,i = -a (the force
  that moves the box exactly along the reference), eq. 16 is a box on u (|v_i| <= v_max)
  and eq. 17 bounds the velocity change, |v_i - v_{i-1}| <= a_max Ts with v_{-1} the
  estimated velocity clamped to |v| <= v_max (so the QP is feasible from any state).
* ``"free_mass"`` (the paper's eq. 9 and 13): a free double integrator,

      x_{i+1} = A x_i + B u_i + c + E f_e,   A = [[I, Ts R], [0, I]],  B = E = [[0], [Ts/m I]],
      c = [0; Ts R^T g],

  u_ref,i = m a_ref - a, eq. 16 on the predicted velocities (relaxed to what the
  acceleration bound can reach when the current speed is already above it) and eq. 17 as a
  box on u (|(u_i + a)/m| <= a_max). Under admittance control this model is wrong: it
  reads a force offset as an acceleration where the arms turn it into a creep, so its
  position feedback is about 3 N/m and the box stalls short of the target.

Cost (eq. 11), over i = 0 .. N-1:

    sum ||p_{i+1} - p_ref,i+1||_Qp^2 + ||v - v_ref||_Qv^2 + ||u_i - u_ref,i||_R^2
        + ||u_i - u_{i-1}||_P^2

where u_{-1} is the previously applied input (eq. 14). The paper writes ||u||_R; penalizing u
itself makes the optimum sag under gravity, so the deviation is penalized by default
(``input_weight_about="reference"``; ``"zero"`` gives the literal form).

Weights (Table I, garbled in the text: Q is printed with 11 values, R and P with 6 for a
3-dimensional input): Q = diag(4, 4, 4.5, 2, 2, 2) takes the first six values (position,
velocity), R = 0.002 I3 and P = 0.0002 I3 keep the paper's magnitudes. All are parameters.

The condensed QP (3N variables, 3N rows, a box on u) is generated once per structure
(horizon, model, input-weight form) with casadi, the other parameters (weights, bounds,
mass, Ts, gravity, B_t) being an input (``params``, :data:`QP_PARAMS`), compiled to C
(controller.codegen: one library for any values) and evaluated through ``Function.buffer()``.
The same call gives the unconstrained minimizer -H^-1 g (a Cholesky factorization in the
generated code) and whether it meets every row and bound; when it does, it is the QP's
optimum (H is positive definite: the KKT conditions hold with no active constraint) and
the DAQP backend takes it without calling the solver (status ``UNCONSTRAINED_OPTIMUM``;
all of experiment A's steps, ~20 us less a step). Otherwise it is solved with DAQP (one
kept ``daqp.Model``, controller.qp), or ProxQP dense (which solves every step)
(box constraints on; ``backend="proxsuite"``), which stays as the second backend the tests
(box constraints on; ``backend="proxsuite"``), which stays as the second backend the tests
cross-check against. DAQP is the default since issue 12: under the free-mass model, after the
box drops, the speed exceeds v_max, the velocity rows are relaxed to what a_max can reach
(+1e-9), which leaves a feasible set about 1e-9 wide (the input box active at every stage
of the falling axis); on such feasible problems ProxQP answered "primal infeasible" or ran
out of iterations (10 of the 30 recorded in tests/controller/data/qp_fixture.npz, answers
up to 16 N off) where DAQP solves all with violations below 1e-13. DAQP is also ~7x faster
here (~40 us against ~300 us a solve). (Under the admittance model the velocity bound is a
box on u and the clamped estimate starts the rate rows, so the set is never that thin.)

A step whose QP is not solved (``MPCResult.solved`` false) must not be applied: ``u_prev``
(the previous applied input of eq. 14) then stays the last solved input, which is what a
caller holding its last solved command applies (fmu.components.mpc does; a caller that
applies something else passes ``u_prev`` itself).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from .box_model import GRAVITY
from .casadi_call import BufferedFunction, dense_function
from .codegen import compiled
from .finite import squares_finite
from .qp import DAQPSolver, QPResult, make_solver

MODELS = ("admittance", "free_mass")
#: status of a step whose unconstrained minimizer is feasible (no solver called)
FREE_OPTIMUM = "UNCONSTRAINED_OPTIMUM"


@dataclass(frozen=True)
class MPCParams:
    """Horizon, sampling time, weights and bounds of eq. 11-17."""

    horizon: int = 10
    ts: float = 0.1
    mass: float = 0.28
    q: tuple[float, ...] = (4.0, 4.0, 4.5, 2.0, 2.0, 2.0)
    r: tuple[float, float, float] = (0.002, 0.002, 0.002)
    p: tuple[float, float, float] = (0.0002, 0.0002, 0.0002)
    v_max: float = 0.5
    a_max: float = 2.0
    gravity: tuple[float, float, float] = tuple(GRAVITY)
    input_weight_about: str = "reference"
    backend: str = "daqp"  # or "proxsuite" (see the module docstring)
    model: str = "admittance"  # prediction model: "admittance" or "free_mass" (eq. 9)
    coupling_damping: float = 400.0  # N s/m, B_t: the arms' translational B added (2 x 200)

    def __post_init__(self):
        if int(self.horizon) != self.horizon or self.horizon < 1:
            raise ValueError(f"mpc horizon must be a positive integer, got {self.horizon}")
        for name in ("ts", "mass", "v_max", "a_max", "coupling_damping"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0):
                raise ValueError(f"mpc {name} must be positive and finite, got {v}")
        for name, n in (("q", 6), ("r", 3), ("p", 3)):
            w = np.asarray(getattr(self, name), dtype=float)
            if w.shape != (n,) or np.any(w < 0) or not np.all(np.isfinite(w)):
                raise ValueError(f"mpc weight {name} must be {n} non-negative numbers, got {w}")
        if min(self.r) <= 0:
            raise ValueError("mpc weight r must be positive (it keeps the QP strictly convex)")
        if self.input_weight_about not in ("reference", "zero"):
            raise ValueError("mpc input_weight_about must be 'reference' or 'zero', "
                             f"got {self.input_weight_about!r}")
        if self.model not in MODELS:
            raise ValueError(f"mpc model must be one of {MODELS}, got {self.model!r}")


def prediction_matrices(p: MPCParams) -> tuple[np.ndarray, np.ndarray]:
    """Scalar condensing matrices Kp, Lv of the prediction model (eq. 9, 13) for w = 0.

    dp_i/du_l = Kp[i-1, l] R (i = 1..N) and d(velocity term j)/du_l = Lv[j, l] I.
    free_mass: v_j = v_0 + Ts/m sum_{l<j} (u_l + a) and p_i = p_0 + Ts R sum_{j<i} v_j give
    Lv[j-1, l] = Ts/m [l < j] (velocities at j = 1..N), Kp[i-1, l] = Ts^2/m max(0, i-1-l).
    admittance: v_j = v_ref,j + (u_j + a)/B_t and the same position sum give
    Lv[j, l] = [l = j] / B_t (velocities over the intervals j = 0..N-1), Kp[i-1, l] =
    Ts/B_t [l < i].
    """
    Kp, Lv = _prediction_sx(p.horizon, p.model, p.ts, p.mass, p.coupling_damping)
    return np.array(Kp), np.array(Lv)


#: the law's parameters the QP function takes as its input ``params``, in order (sizes)
QP_PARAMS = (("q", 6), ("r", 3), ("p", 3), ("mass", 1), ("ts", 1), ("v_max", 1),
             ("a_max", 1), ("gravity", 3), ("coupling_damping", 1))


def qp_parameters(p: MPCParams) -> np.ndarray:
    """The ``params`` input of the QP function: the fields of QP_PARAMS, concatenated."""
    return np.concatenate([np.atleast_1d(np.asarray(getattr(p, k), float))
                           for k, _ in QP_PARAMS])


def _unpack(params) -> dict:
    """Symbolic parameters by name from the ``params`` input (QP_PARAMS)."""
    out, i = {}, 0
    for k, n in QP_PARAMS:
        out[k] = params[i] if n == 1 else params[i:i + n]
        i += n
    return out


def build_condensed_qp(p: MPCParams) -> ca.Function:
    """The condensed QP function of p's structure: horizon, model and input-weight form
    (:func:`condensed_qp_function`; the other fields are its input ``params``)."""
    return condensed_qp_function(p.horizon, p.model, p.input_weight_about)


@functools.lru_cache(maxsize=16)
def condensed_qp_function(N: int, model: str, about: str) -> ca.Function:
    """casadi Function of the condensed MPC QP of eq. 11-17 (see module docstring).

    Decision U = [u_0; ...; u_{N-1}]. With Kp, Lv of :func:`prediction_matrices` (constant
    patterns times ts, m and B_t) the Hessian is 2 [ (Kp'Kp) (x) R'Q_p R + (Lv'Lv) (x) Q_v
    + I (x) R_w + (D'D) (x) P_w ] with (x) the Kronecker product and D the first-difference
    operator. Inputs: x0 (6), xref (6 x (N+1), columns k .. k+N), u_prev (3), fe (3, {b}),
    R (3x3), params (:data:`QP_PARAMS`). Outputs: H (3N x 3N), g (3N), C (3N x 3N), l, u (3N:
    its row bounds), lb, ub (3N: the box on U), and lo = [lb; l], hi = [ub; u] (the rows as
    DAQP stacks them). free_mass: C holds the predicted velocities (eq. 16) and the box is
    eq. 17; admittance: C holds the velocity changes (eq. 17) and the box is eq. 16.
    """
    x0 = ca.SX.sym("x0", 6)
    xref = ca.SX.sym("xref", 6, N + 1)
    u_prev = ca.SX.sym("u_prev", 3)
    fe = ca.SX.sym("fe", 3)
    R = ca.SX.sym("R", 3, 3)
    params = ca.SX.sym("params", sum(n for _, n in QP_PARAMS))
    k = _unpack(params)
    ts, m, bt = k["ts"], k["mass"], k["coupling_damping"]
    Kp, Lv = _prediction_sx(N, model, ts, m, bt)
    Dm = ca.DM(np.eye(N) - np.eye(N, k=-1))
    Qp, Qv = ca.diag(k["q"][:3]), ca.diag(k["q"][3:])
    Rw, Pw = ca.diag(k["r"]), ca.diag(k["p"])
    W = ca.mtimes([R.T, Qp, R])
    H = 2 * (ca.kron(ca.mtimes(Kp.T, Kp), W) + ca.kron(ca.mtimes(Lv.T, Lv), Qv)
             + ca.kron(ca.DM.eye(N), Rw) + ca.kron(ca.mtimes(Dm.T, Dm), Pw))
    a = fe + ca.mtimes(R.T, m * k["gravity"])  # non-input force on the box, {b}
    p0, v0 = x0[0:3], x0[3:6]
    vref = xref[3:6, :]
    if model == "admittance":
        # Free response (U = 0): v_j = v_ref,j + a/B_t;  p_i = p0 + Ts R sum_{j<i} v_j.
        Ev = ca.repmat(a / bt, 1, N)  # v_j - v_ref,j, j = 0..N-1
        Ep, acc = [], ca.SX.zeros(3)
        for i in range(1, N + 1):
            acc = acc + vref[:, i - 1] + a / bt
            Ep.append(p0 + ts * ca.mtimes(R, acc) - xref[0:3, i])
        Ep = ca.horzcat(*Ep)
        Uref = ca.repmat(-a, 1, N)
    else:
        # Free response (U = 0): v_j = v0 + j Ts/m a;  p_i = p0 + Ts R (i v0 + Ts/m a i(i-1)/2).
        Ev = ca.horzcat(*[v0 + j * ts / m * a - vref[:, j] for j in range(1, N + 1)])
        Ep = ca.horzcat(*[p0 + ts * ca.mtimes(R, i * v0 + ts / m * a * (i * (i - 1) / 2))
                          - xref[0:3, i] for i in range(1, N + 1)])
        Uref = ca.horzcat(*[m * (vref[:, i + 1] - vref[:, i]) / ts - a for i in range(N)])
    if about == "zero":
        Uref = ca.SX.zeros(3, N)
    Dd0 = ca.horzcat(-u_prev, ca.SX.zeros(3, N - 1))  # D U - d0 with d0 = (u_prev, 0, ...)
    G3 = (ca.mtimes([R.T, Qp, Ep, Kp]) + ca.mtimes([Qv, Ev, Lv])
          - ca.mtimes(Rw, Uref) + ca.mtimes([Pw, Dd0, Dm]))
    gvec = 2 * ca.reshape(G3, 3 * N, 1)
    ins = [x0, xref, u_prev, fe, R, params]
    if model == "admittance":
        return _admittance_constraints(N, k, ins, H, gvec, a, v0, vref)
    # Velocity rows (eq. 16): v_j = v_j^free + (Lv (x) I) U.
    Cv = ca.kron(Lv, ca.DM.eye(3))
    v_free = ca.reshape(Ev + vref[:, 1:], 3 * N, 1)
    step = ca.DM(np.repeat(np.arange(1, N + 1), 3))  # (i + 1) of each row
    reach = ca.repmat(ca.fabs(v0), N, 1) - step * ts * k["a_max"]
    vb = ca.fmax(k["v_max"], reach + 1e-9)
    # Acceleration bound (eq. 17) as a box on u.
    lb = ca.repmat(-m * k["a_max"] * ca.DM.ones(3) - a, N, 1)
    ub = ca.repmat(m * k["a_max"] * ca.DM.ones(3) - a, N, 1)
    return _function(ins, H, gvec, Cv, -vb - v_free, vb - v_free, lb, ub)


def _prediction_sx(N: int, model: str, ts, m, bt):
    """Kp, Lv of :func:`prediction_matrices` as casadi expressions in ts, m and B_t."""
    i = np.arange(1, N + 1)[:, None]
    l = np.arange(N)[None, :]
    if model == "admittance":
        return ts / bt * ca.DM((l < i).astype(float)), ca.DM.eye(N) / bt
    return (ts * ts / m * ca.DM(np.maximum(0, i - 1 - l).astype(float)),
            ts / m * ca.DM((l < i).astype(float)))


def _admittance_constraints(N: int, k: dict, ins, H, gvec, a, v0, vref) -> ca.Function:
    """Eq. 16 and 17 under the admittance model (module docstring) and the QP function.

    v_j = v_ref,j + (u_j + a)/B_t: |v_j| <= v_max is the box B_t (-+v_max - v_ref,j) - a on
    u_j; the rows (D (x) I) U / B_t bound the velocity changes v_j - v_{j-1} by a_max Ts,
    with v_{-1} the estimate v0 clamped to +-v_max.
    """
    ts, bt, v_max = k["ts"], k["coupling_damping"], k["v_max"]
    Dm = np.eye(N) - np.eye(N, k=-1)
    C = ca.DM(np.kron(Dm, np.eye(3))) / bt
    dv = k["a_max"] * ts
    v_prev = ca.fmin(ca.fmax(v0, -v_max), v_max)
    # Free part of each row: v_0^free - v_{-1} = v_ref,0 + a/B_t - v_{-1}, then
    # v_j^free - v_{j-1}^free = v_ref,j - v_ref,j-1.
    free = ca.horzcat(vref[:, 0] + a / bt - v_prev,
                      *[vref[:, j] - vref[:, j - 1] for j in range(1, N)])
    free = ca.reshape(free, 3 * N, 1)
    vr = ca.reshape(vref[:, :N], 3 * N, 1)
    aa = ca.repmat(a, N, 1)
    lb = bt * (-v_max - vr) - aa
    ub = bt * (v_max - vr) - aa
    return _function(ins, H, gvec, C, -dv - free, dv - free, lb, ub)


#: outputs of the QP function (condensed_qp_function)
QP_OUTPUTS = ("H", "g", "C", "l", "u", "lb", "ub", "lo", "hi", "x_free", "free_obj",
              "free_ok")


def _function(ins, H, g, C, lo, hi, lb, ub) -> ca.Function:
    return dense_function("mpc_qp", ins, [H, g, C, lo, hi, lb, ub, ca.vertcat(lb, lo),
                                          ca.vertcat(ub, hi), *_free_optimum(H, g, C, lo, hi,
                                                                              lb, ub)],
                          ["x0", "xref", "u_prev", "fe", "R", "params"], list(QP_OUTPUTS))


def _free_optimum(H, g, C, lo, hi, lb, ub):
    """The unconstrained minimizer x = -H^-1 g (Cholesky H = R'R), its objective
    1/2 x'Hx + g'x = 1/2 g'x, and 1 when x meets every row and bound (then, H being
    positive definite, it is the QP's optimum: the KKT conditions hold with no active set)."""
    R = ca.chol(H)
    x = -ca.solve(R, ca.solve(R.T, g))
    r = ca.mtimes(C, x)
    ok = ca.mmin(ca.vertcat(x - lb, ub - x, r - lo, hi - r)) >= 0
    return x, 0.5 * ca.dot(g, x), ok


@dataclass
class MPCResult:
    """First input of the solver's answer, the whole plan and the solver's status.

    ``u`` is the body force to apply only when ``solved``; otherwise hold the last solved
    one (``MPC.u_prev``, which an unsolved step leaves alone). ``qp`` holds views of the
    solver's buffers: valid until the next ``solve`` (copy them to keep them);
    ``active_constraints`` reads them.
    """

    u: np.ndarray
    plan: np.ndarray  # (N, 3): u_0 .. u_{N-1}
    solved: bool
    status: str
    qp: dict = field(repr=False, default_factory=dict)

    def active_constraints(self, tol: float = 1e-7) -> int:
        """Number of velocity rows and input bounds active at the solution."""
        U = self.plan.ravel()
        cu = self.qp["C"] @ U
        return int(np.count_nonzero((cu <= self.qp["l"] + tol) | (cu >= self.qp["u"] - tol))
                   + np.count_nonzero((U <= self.qp["lb"] + tol) | (U >= self.qp["ub"] - tol)))


class MPC:
    """Receding-horizon controller: ``solve(...)`` returns the first input of the optimum."""

    def __init__(self, params: MPCParams | None = None):
        self.p = params or MPCParams()
        N = self.p.horizon
        self._qp = None  # the compiled QP function, loaded (or built) at the first use
        self._params = qp_parameters(self.p)
        self._solver = make_solver(self.p.backend, 3 * N, 0, 3 * N, True)
        self._eye = np.eye(3)
        self.reset()

    def reset(self, u_prev=None) -> None:
        """Forget the previous input (eq. 14's u_0); default: gravity compensation."""
        self.u_prev = (-self.p.mass * np.asarray(self.p.gravity) if u_prev is None
                       else np.asarray(u_prev, dtype=float).copy())

    def get_state(self) -> dict:
        """The MPC's memory between solves: the last applied input u_0 (eq. 14). The QP
        solvers start every solve afresh (DAQP; ProxQP from its equality-constrained guess)."""
        return {"u_prev": self.u_prev.copy()}

    def set_state(self, state: dict) -> None:
        self.u_prev = np.array(state["u_prev"], dtype=float).reshape(3)

    def _evaluate(self, x0, xref, f_e, R_wb, u_prev):
        N = self.p.horizon
        x0 = np.asarray(x0, dtype=float)
        xref = np.asarray(xref, dtype=float)
        f_e = np.asarray(f_e, dtype=float)
        R = self._eye if R_wb is None else np.asarray(R_wb, dtype=float)
        up = self.u_prev if u_prev is None else np.asarray(u_prev, dtype=float)
        if x0.shape != (6,) or xref.shape != (N + 1, 6) or f_e.shape != (3,) or \
                R.shape != (3, 3) or up.shape != (3,):
            raise ValueError(f"mpc: expected x0 (6,), xref ({N + 1}, 6) (x_ref at k .. k+N), "
                             f"f_e (3,), R (3, 3), u_prev (3,); got {x0.shape}, {xref.shape}, "
                             f"{f_e.shape}, {R.shape}, {up.shape}")
        if not squares_finite(x0, xref.ravel(), f_e, R.ravel(), up):
            raise ValueError("mpc: non-finite value in x0, xref, f_e, R or u_prev")
        if self._qp is None:
            self._qp = BufferedFunction(compiled(build_condensed_qp(self.p)))
        return self._qp(x0, xref.T, up, f_e, R, self._params)

    def condensed(self, x0, xref, f_e=(0.0, 0.0, 0.0), R_wb=None, u_prev=None) -> dict:
        """The condensed QP of eq. 11-17 as views of internal buffers (valid until next call);
        ``lo``, ``hi``: the box and row bounds stacked as DAQP takes them."""
        return dict(zip(QP_OUTPUTS, self._evaluate(x0, xref, f_e, R_wb, u_prev), strict=True))

    def _solve_qp(self, qp: dict):
        """One solve of a condensed QP. With DAQP, the unconstrained minimizer when it is
        feasible (``free_ok``: the closed-form optimum, module docstring), else DAQP with the
        stacked bounds when they are given; ProxQP solves every QP."""
        if "lo" in qp and isinstance(self._solver, DAQPSolver):
            if qp["free_ok"][0] == 1.0:
                return QPResult(qp["x_free"].copy(), float(qp["free_obj"][0]), True,
                                FREE_OPTIMUM, 0)
            return self._solver.solve_stacked(qp["H"], qp["g"], np.ascontiguousarray(qp["C"]),
                                              qp["lo"], qp["hi"])
        return self._solver.solve(qp["H"], qp["g"], None, None, qp["C"], qp["l"], qp["u"],
                                  qp["lb"], qp["ub"])

    def solve(self, x0, xref, f_e=(0.0, 0.0, 0.0), R_wb=None, u_prev=None) -> MPCResult:
        """Solve eq. 12-17 and return the first input u_0 (receding horizon); ``u_prev``
        becomes u_0 only if the QP was solved (see the module docstring)."""
        return self.solve_condensed(self.condensed(x0, xref, f_e, R_wb, u_prev))

    def solve_condensed(self, qp: dict) -> MPCResult:
        """Solve a condensed QP (as :meth:`condensed` returns it, or the outputs of the
        function of :func:`condensed_qp_function`) and take its first input as in
        :meth:`solve`."""
        res = self._solve_qp(qp)
        U = res.x
        u0 = U[:3].copy()
        if res.solved:
            self.u_prev = u0
        return MPCResult(u0, U.reshape(self.p.horizon, 3), res.solved, res.status, qp)
