"""The MPC (controller.mpc) as a component.

A step whose QP is not solved publishes no new command: ``f_body`` keeps the value of the
last solved step (before any, its initial value, gravity compensation), ``solved`` is 0 and
``unsolved`` 1 (issue 12: ProxQP's "primal infeasible" answers were published as commands).

A step is one compiled call (:func:`measured_qp_function`: the box orientation, the
preview's velocities in {b}, the condensed QP and its unconstrained minimizer, the input
checks) and the law's solve (controller.mpc.MPC.solve_condensed). The outputs of a step are
new arrays, never written afterwards.
"""

from __future__ import annotations

import functools

import casadi as ca
import numpy as np

from controller.casadi_call import BufferedFunction, dense_function
from controller.codegen import compiled
from controller.mpc import MPC, QP_OUTPUTS, MPCParams, condensed_qp_function, qp_parameters
from controller.pose_checks import check_pose, inputs_refused_sx
from controller.spatial import quat_to_matrix_sx

from ..component import NON_NEGATIVE, POSITIVE, Component, Variable, as_law_kwargs, law_parameters
from .reference import HORIZON


class MPCComponent(Component):
    """State estimate, f_e and the reference preview in; the desired body force out."""

    kind = "mpc"

    default_period = 0.1  # 10 Hz
    period_parameter = "ts"  # the MPC's sampling time Ts is its period
    variables = (
        Variable("x_est", "input", 6, "m|m/s", "box position (world) and velocity ({b})"),
        Variable("f_e", "input", 3, "N", "estimated external force, {b}"),
        Variable("box_pose", "input", 7, "m|1", "measured box pose (orientation used)",
                 start=(0, 0, 0, 1, 0, 0, 0)),
        Variable("preview", "input", 6 * (HORIZON + 1), "m|m/s", "reference preview"),
        Variable("f_body", "output", 3, "N", "desired contact force on the box, {b}",
                 start=(0.0, 0.0, 0.28 * 9.81)),
        Variable("solved", "output", 1, "1", "1 when the QP reported an optimum",
                 start=1.0),  # initialize's: gravity compensation counts as solved
        Variable("unsolved", "output", 1, "1",
                 "1 when this step's QP was not solved and the last solved f_body was kept"),
        Variable("use_estimate", "parameter", 1, "1", "feed f_e into the prediction",
                 start=True, type="boolean"),
    ) + law_parameters(MPCParams, {
        "ts": ("s", "MPC sampling time Ts (eq. 11)", POSITIVE),
        "mass": ("kg", "model mass of the box", POSITIVE),
        "q": ("1", "state weights Q (position x, y, z, velocity x, y, z)", NON_NEGATIVE),
        "r": ("1", "input weights R", POSITIVE),
        "p": ("1", "input-rate weights P", NON_NEGATIVE),
        "v_max": ("m/s", "velocity bound of each axis", POSITIVE),
        "a_max": ("m/s2", "acceleration bound of each axis", POSITIVE),
        "gravity": ("m/s2", "gravity vector, world"),
        "input_weight_about": ("1", "R penalizes u about: 'reference' (hold force) or 'zero'"),
        "backend": ("1", "QP solver: 'daqp' or 'proxsuite'"),
        "model": ("1", "prediction model: 'admittance' (box held by the arms) or 'free_mass'"),
        "coupling_damping": ("N.s/m", "the arms' translational admittance damping, added",
                             POSITIVE),
    }, skip=("horizon",))  # the preview's size fixes the horizon

    def initialize(self) -> None:
        p = as_law_kwargs(self.parameters)
        self.use_estimate = bool(self.param("use_estimate"))
        p.pop("use_estimate", None)
        self.mpc = MPC(MPCParams(**p))
        mp = self.mpc.p
        self._qp = BufferedFunction(compiled(measured_qp_function(mp.horizon, mp.model,
                                                                  mp.input_weight_about)))
        self._params = qp_parameters(mp)
        self._no_fe = np.zeros(3)
        self._out = {"f_body": self.mpc.u_prev.copy(), "solved": np.ones(1),
                     "unsolved": np.zeros(1)}

    def do_step(self, t: float, h: float) -> None:
        for _ in range(self.substeps(h)):  # h / Ts solves with the inputs held
            self._step()

    def condensed(self) -> dict:
        """This step's condensed QP from the inputs (views of buffers, valid until the next)."""
        inp = self.inputs
        fe = inp["f_e"] if self.use_estimate else self._no_fe
        *qp, bad = self._qp(inp["x_est"], fe, inp["box_pose"], inp["preview"],
                            self.mpc.u_prev, self._params)
        if bad[0] != 0.0:  # a non-finite input or no unit quaternion: say which
            check_pose("mpc", inp["box_pose"])
            raise ValueError("mpc: non-finite value in x_est, f_e or preview")
        return dict(zip(QP_OUTPUTS, qp, strict=True))

    def _step(self) -> None:
        res = self.mpc.solve_condensed(self.condensed())
        if res.solved:
            self._out = {"f_body": res.u, "solved": np.ones(1), "unsolved": np.zeros(1)}
        else:  # keep the last solved command (see the module docstring)
            self._out = {"f_body": self._out["f_body"], "solved": np.zeros(1),
                         "unsolved": np.ones(1)}

    def get_outputs(self) -> dict:
        return self._out

    def law_state(self) -> dict:
        return {"mpc": self.mpc.get_state()}

    def set_law_state(self, state: dict) -> None:
        self.mpc.set_state(state["mpc"])


@functools.lru_cache(maxsize=8)
def measured_qp_function(N: int, model: str, about: str) -> ca.Function:
    """The MPC's condensed QP (controller.mpc.condensed_qp_function) from the component's
    inputs: R = R_wb of the box pose's quaternion, the preview's world velocities rotated
    into {b} (R^T v), and ``bad`` = 1 when an input is not finite or the quaternion is not
    a unit one to 1e-6 (controller.pose_checks.inputs_refused_sx)."""
    x_est, fe = ca.SX.sym("x_est", 6), ca.SX.sym("f_e", 3)
    box_pose, preview = ca.SX.sym("box_pose", 7), ca.SX.sym("preview", 6 * (N + 1))
    u_prev = ca.SX.sym("u_prev", 3)
    f = condensed_qp_function(N, model, about)
    params = ca.SX.sym("params", f.size1_in(5))
    R = quat_to_matrix_sx(box_pose[3:])
    P = ca.reshape(preview, 6, N + 1)  # column k: x_ref at k (world position, velocity)
    xref = ca.vertcat(P[0:3, :], ca.mtimes(R.T, P[3:6, :]))
    qp = f(x_est, xref, u_prev, fe, R, params)
    bad = inputs_refused_sx(box_pose, [x_est, fe, preview])
    return dense_function("mpc_measured_qp", [x_est, fe, box_pose, preview, u_prev, params],
                          [*qp, bad], ["x_est", "f_e", "box_pose", "preview", "u_prev",
                                       "params"], [*QP_OUTPUTS, "bad"])
