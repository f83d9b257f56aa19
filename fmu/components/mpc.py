"""The MPC (controller.mpc) as a component."""

from __future__ import annotations

import numpy as np

from controller.mpc import MPC, MPCParams
from controller.spatial import quat_to_matrix

from ..component import Component, Variable
from .reference import HORIZON


class MPCComponent(Component):
    """State estimate, f_e and the reference preview in; the desired body force out."""

    variables = (
        Variable("x_est", "input", 6, "m|m/s", "box position (world) and velocity ({b})"),
        Variable("f_e", "input", 3, "N", "estimated external force, {b}"),
        Variable("box_pose", "input", 7, "m|1", "measured box pose (orientation used)",
                 start=(0, 0, 0, 1, 0, 0, 0)),
        Variable("preview", "input", 6 * (HORIZON + 1), "m|m/s", "reference preview"),
        Variable("f_body", "output", 3, "N", "desired contact force on the box, {b}",
                 start=(0.0, 0.0, 0.28 * 9.81)),
        Variable("solved", "output", 1, "1", "1 when the QP reported an optimum"),
        Variable("use_estimate", "parameter", 1, "1", "feed f_e into the prediction"),
    )

    def initialize(self) -> None:
        p = dict(self.parameters)
        self.use_estimate = bool(p.pop("use_estimate", True))
        kw = {k: (tuple(v) if isinstance(v, list) else v) for k, v in p.items()}
        self.mpc = MPC(MPCParams(**kw))
        self._out = {"f_body": self.mpc.u_prev.copy(), "solved": np.array([1.0])}

    def do_step(self, t: float, h: float) -> None:
        fe = self.inputs["f_e"] if self.use_estimate else np.zeros(3)
        R = quat_to_matrix(self.inputs["box_pose"][3:])
        xref = self.inputs["preview"].reshape(self.mpc.p.horizon + 1, 6)
        res = self.mpc.solve(self.inputs["x_est"], xref, fe, R)
        self._out = {"f_body": res.u, "solved": np.array([float(res.solved)])}

    def get_outputs(self) -> dict:
        return self._out
