"""EMPC baseline: the contact forces of every stage as the MPC's decision variables
(transport paper, end of Sec. IV-A; the comparison of its Sec. V-B).

One QP over F = [f_0; ...; f_{N-1}] (3n per stage, 24 for the 8 contact points) with the
MPC's cost and prediction model, u_i = G f_i in the dynamics, and the friction pyramid of
eq. 18 at every stage. With Gbar = I_N (x) G and the MPC's condensed QP (H, g; velocity rows
C; input box lb <= U <= ub):

    min 1/2 F' (Gbar' H Gbar + eps I) F + (Gbar' g)' F
    s.t. l <= C Gbar F <= u,  lb <= Gbar F <= ub,  friction pyramid of every f_i

eps picks one of the force distributions with the same body forces; without it the Hessian
is singular (rank 3N of 3nN) and ProxQP needs hundreds of iterations. The shift it gives the
body forces is about eps |f| / (curvature of the cost in u); under the admittance model that
curvature is little more than 2 R = 0.004, so eps = 1e-9 keeps the shift near 7e-6 N (1e-6
gave 7e-3 N). When no friction row binds, the body forces are those of the
MPC followed by the contact QP.

Backend: the MPC's (``MPCParams.backend``, DAQP by default) unless ``backend`` is given. On
the 14 EMPC problems recorded from experiment A (tests/controller/data/qp_fixture.npz) DAQP
solves the 12 feasible ones to KKT residuals ~1e-16 in ~30 ms where ProxQP needs ~80 ms
and stops at its iteration limit on 3; both prove the other 2 infeasible. As in the MPC, an
unsolved step leaves ``u_prev`` alone and its answer must not be applied
(fmu.components.empc holds its last solved outputs).

The stacking is a casadi Function (:func:`stacking_function`, compiled to C by
controller.codegen, one library for any grasp and weights): from the MPC's condensed QP and
one stage's grasp rows (Cp, lp, up of controller.contact_qp.grasp_constraints) it gives H, g,
the rows and their bounds, also as DAQP takes them (A in C order, bounds clipped to +-1e20).
Gbar holds ones and zeros only, so every entry of Gbar' H Gbar, Gbar' g and C Gbar is one
entry of H, g or C copied, and the stacked QP is the numpy construction's to the bit. The
EMPC component builds the same rows from the measured pose (fmu.components.empc), and the
native EMPC FMU composes that Function with casadi's DAQP (fmu.native.empc_law).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import casadi as ca
import numpy as np

from .casadi_call import BufferedFunction, dense_function
from .codegen import compiled
from .contact_qp import (
    ContactQPParams,
    Grasp,
    constraint_rows,
    grasp_constraints,
)
from .mpc import MPC, MPCParams
from .qp import DAQPSolver, daqp_bounds_sx, make_solver

#: contact points of the grasp by default (the corners of the two pads)
CONTACTS = 8
#: eps of the module docstring, by default
REGULARIZATION = 1e-9
#: inputs of :func:`stacking_function`: the MPC's condensed QP, one stage's grasp rows, eps
STACK_INPUTS = ("H", "g", "C", "l", "u", "lb", "ub", "Cp", "lp", "up", "eps")
#: outputs of :func:`stacking_function`: the EMPC QP over the forces (H_f, g_f, rows A with
#: bounds l_f, u_f); At = A' (A in C order, as DAQP takes it), lo and hi = l_f, u_f clipped
#: to +-1e20
STACK_OUTPUTS = ("H_f", "g_f", "At", "l_f", "u_f", "lo", "hi")


def force_rows(N: int, n: int) -> ca.DM:
    """Gbar = I_N (x) G with G = [I3 ... I3] (3 x 3n), sparse: u_i = G f_i (the grasp
    matrix's force rows, the same for any grasp)."""
    return ca.kron(ca.DM.eye(N), ca.repmat(ca.DM.eye(3), 1, n))


def stacked_sx(qp: dict, Cp, lp, up, eps, N: int, n: int) -> dict:
    """The EMPC QP of the module docstring (casadi, SX or MX): H = Gbar' H_mpc Gbar + eps I,
    g = Gbar' g_mpc, rows A = [C Gbar; Gbar; I_N (x) Cp] with l = [l; lb; lp ...] and
    u = [u; ub; up ...], from the MPC's condensed QP ``qp`` (H, g, C, l, u, lb, ub)."""
    Gb = force_rows(N, n)
    nv = 3 * n * N
    return {"H": ca.mtimes([Gb.T, qp["H"], Gb]) + eps * ca.DM.eye(nv),
            "g": ca.mtimes(Gb.T, qp["g"]),
            "A": ca.vertcat(ca.mtimes(qp["C"], Gb), Gb, ca.diagcat(*[Cp] * N)),
            "l": ca.vertcat(qp["l"], qp["lb"], ca.repmat(lp, N, 1)),
            "u": ca.vertcat(qp["u"], qp["ub"], ca.repmat(up, N, 1))}


@functools.lru_cache(maxsize=8)
def stacking_function(N: int, n: int, rows: int) -> ca.Function:
    """:func:`stacked_sx` as a Function (MX: the products are loops over Gbar's nonzeros)
    for horizon N, n contacts and ``rows`` grasp rows per contact; inputs
    :data:`STACK_INPUTS`, outputs :data:`STACK_OUTPUTS`."""
    m = 3 * N
    sizes = {"H": (m, m), "g": (m, 1), "C": (m, m), "l": (m, 1), "u": (m, 1), "lb": (m, 1),
             "ub": (m, 1), "Cp": (rows * n, 3 * n), "lp": (rows * n, 1),
             "up": (rows * n, 1), "eps": (1, 1)}
    s = {k: ca.MX.sym(k, *sizes[k]) for k in STACK_INPUTS}
    q = stacked_sx(s, s["Cp"], s["lp"], s["up"], s["eps"], N, n)
    return dense_function("empc_stack", list(s.values()),
                          [q["H"], q["g"], q["A"].T, q["l"], q["u"], daqp_bounds_sx(q["l"]),
                           daqp_bounds_sx(q["u"])], list(STACK_INPUTS), list(STACK_OUTPUTS))


@dataclass
class EMPCResult:
    """First-stage body force and contact forces, the whole plan, and the solver's status
    (the forces are to be applied only when ``solved``)."""

    u: np.ndarray  # G f_0, {b}
    forces: np.ndarray  # (n, 3): f_0
    plan: np.ndarray  # (N, n, 3)
    solved: bool
    status: str


class EMPC:
    """Single-QP MPC over contact forces for a grasp of ``n_contacts`` points."""

    def __init__(self, mpc: MPCParams | None = None, contact: ContactQPParams | None = None,
                 n_contacts: int = CONTACTS, regularization: float = REGULARIZATION,
                 backend: str | None = None):
        self.mpc = MPC(mpc)
        self.cp = contact or ContactQPParams()
        self.n = n_contacts
        self.N = self.mpc.p.horizon
        self.reg = regularization
        self.nv = self.N * 3 * n_contacts
        self.rows = constraint_rows(self.cp)
        self.n_rows = 3 * self.N + 3 * self.N + self.rows * n_contacts * self.N
        self._solver = make_solver(backend or self.mpc.p.backend, self.nv, 0, self.n_rows, False,
                                   max_iter=500)
        self._G = np.tile(np.eye(3), (1, n_contacts))  # grasp_matrix's force rows: any grasp's
        self._stack = None  # the compiled stacking, loaded (or built) at the first use

    @property
    def size(self) -> dict:
        """QP dimensions: decision variables and constraint rows."""
        return {"variables": self.nv, "constraints": self.n_rows}

    def solve(self, x0, xref, grasp: Grasp, f_e=(0.0, 0.0, 0.0), R_wb=None,
              u_prev=None) -> EMPCResult:
        """Solve the EMPC QP and return the first stage (receding horizon)."""
        if grasp.n != self.n:
            raise ValueError(f"empc: grasp has {grasp.n} contacts, solver built for {self.n}")
        return self.solve_stacked(self.stacked(self.mpc.condensed(x0, xref, f_e, R_wb, u_prev),
                                               grasp))

    def stacked(self, mpc_qp: dict, grasp: Grasp) -> dict:
        """The EMPC QP (module docstring) from the MPC's condensed QP (``MPC.condensed``) and
        a grasp: H, g and the rows C with bounds l, u (velocity rows, input box, pyramids),
        and lo, hi (l, u as DAQP takes them); views of buffers, valid until the next call."""
        return self.stack(mpc_qp, *grasp_constraints(grasp, self.cp))

    def stack(self, mpc_qp: dict, Cp, lp, up) -> dict:
        """:meth:`stacked` from one stage's grasp rows Cp, lp, up (grasp_constraints)."""
        if self._stack is None:
            self._stack = BufferedFunction(compiled(stacking_function(self.N, self.n,
                                                                      self.rows)))
        out = self._stack(*(mpc_qp[k] for k in STACK_INPUTS[:7]), Cp, lp, up, self.reg)
        return unstack(out)

    def solve_stacked(self, qp: dict) -> EMPCResult:
        """Solve a stacked QP (:meth:`stacked`, or :func:`unstack` of the stacking
        function's outputs) and take its first stage; ``u_prev`` becomes G f_0 only if
        solved (as in MPC.solve)."""
        if isinstance(self._solver, DAQPSolver):
            res = self._solver.solve_stacked(qp["H"], qp["g"], qp["C"], qp["lo"], qp["hi"])
        else:
            res = self._solver.solve(qp["H"], qp["g"], None, None, qp["C"], qp["l"], qp["u"])
        F = res.x.reshape(self.N, self.n, 3)
        u0 = self._G @ res.x[:3 * self.n]
        if res.solved:  # as in MPC.solve: u_prev stays the last solved (applied) input
            self.mpc.u_prev = u0
        return EMPCResult(u0, F[0].copy(), F, res.solved, res.status)


def unstack(outputs) -> dict:
    """The stacking function's outputs (:data:`STACK_OUTPUTS`, in order) as the QP dict of
    :meth:`EMPC.stacked`: C = At' (a C-ordered view)."""
    H, g, At, l, u, lo, hi = outputs
    return {"H": H, "g": g, "C": At.T, "l": l, "u": u, "lo": lo, "hi": hi}
