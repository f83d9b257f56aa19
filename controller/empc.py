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
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .contact_qp import (
    ContactQPParams,
    Grasp,
    constraint_rows,
    grasp_constraints,
)
from .mpc import MPC, MPCParams
from .qp import make_solver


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
                 n_contacts: int = 8, regularization: float = 1e-9, backend: str | None = None):
        self.mpc = MPC(mpc)
        self.cp = contact or ContactQPParams()
        self.n = n_contacts
        self.N = self.mpc.p.horizon
        self.reg = regularization
        self.nv = self.N * 3 * n_contacts
        self.n_rows = 3 * self.N + 3 * self.N + constraint_rows(self.cp) * n_contacts * self.N
        self._solver = make_solver(backend or self.mpc.p.backend, self.nv, 0, self.n_rows, False,
                                   max_iter=500)
        G = np.tile(np.eye(3), (1, n_contacts))  # grasp_matrix's force rows: any grasp's
        self._Gbar = np.kron(np.eye(self.N), G)
        self._reg = self.reg * np.eye(self.nv)
        self._G = G

    @property
    def size(self) -> dict:
        """QP dimensions: decision variables and constraint rows."""
        return {"variables": self.nv, "constraints": self.n_rows}

    def solve(self, x0, xref, grasp: Grasp, f_e=(0.0, 0.0, 0.0), R_wb=None,
              u_prev=None) -> EMPCResult:
        """Solve the EMPC QP and return the first stage (receding horizon)."""
        if grasp.n != self.n:
            raise ValueError(f"empc: grasp has {grasp.n} contacts, solver built for {self.n}")
        qp = self.stacked(self.mpc.condensed(x0, xref, f_e, R_wb, u_prev), grasp)
        res = self._solver.solve(qp["H"], qp["g"], None, None, qp["C"], qp["l"], qp["u"])
        F = res.x.reshape(self.N, self.n, 3)
        u0 = self._G @ res.x[:3 * self.n]
        if res.solved:  # as in MPC.solve: u_prev stays the last solved (applied) input
            self.mpc.u_prev = u0
        return EMPCResult(u0, F[0].copy(), F, res.solved, res.status)

    def stacked(self, mpc_qp: dict, grasp: Grasp) -> dict:
        """The EMPC QP (module docstring) from the MPC's condensed QP (``MPC.condensed``) and
        a grasp: H, g and the rows C with bounds l, u (velocity rows, input box, pyramids)."""
        Gbar = self._Gbar
        Cp, lp, up = grasp_constraints(grasp, self.cp)
        return {"H": Gbar.T @ mpc_qp["H"] @ Gbar + self._reg,
                "g": Gbar.T @ mpc_qp["g"],
                "C": np.vstack([mpc_qp["C"] @ Gbar, Gbar, np.kron(np.eye(self.N), Cp)]),
                "l": np.concatenate([mpc_qp["l"], mpc_qp["lb"], np.tile(lp, self.N)]),
                "u": np.concatenate([mpc_qp["u"], mpc_qp["ub"], np.tile(up, self.N)])}
