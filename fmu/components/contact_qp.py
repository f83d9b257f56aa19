"""The contact-force QP (controller.contact_qp) as a component."""

from __future__ import annotations

import numpy as np

from controller.contact_qp import ContactQP, ContactQPParams, grasp_from_pads, sensor_wrench

from ..component import Component, Variable
from .geometry import ArmModels, pose


class ContactQPComponent(Component):
    """Desired body force, box pose and joint positions in; desired sensor wrenches out.

    The desired wrenches are in each sensor's frame and in the sensor's reading convention
    (the wrench the environment exerts on the tool), i.e. minus eq. 21's A_k f_k.
    """

    variables = (
        Variable("f_body", "input", 3, "N", "desired contact force on the box, {b}",
                 start=(0.0, 0.0, 0.28 * 9.81)),
        Variable("box_pose", "input", 7, "m|1", "measured box pose", start=(0, 0, 0, 1, 0, 0, 0)),
        Variable("q_l", "input", 7, "rad", "left arm joint positions"),
        Variable("q_r", "input", 7, "rad", "right arm joint positions"),
        Variable("wrench_des_l", "output", 6, "N|N.m", "desired left F/T reading"),
        Variable("wrench_des_r", "output", 6, "N|N.m", "desired right F/T reading"),
        Variable("saturated", "output", 1, "1", "1 when the demand was out of reach"),
        Variable("mu", "parameter", 1, "1"), Variable("margin", "parameter", 1, "1"),
        Variable("f_lower", "parameter", 1, "N"), Variable("f_upper", "parameter", 1, "N"),
        Variable("pad_size", "parameter", 2, "m"), Variable("backend", "parameter", 1, "1"),
    )

    def initialize(self) -> None:
        p = dict(self.parameters)
        self.pad_size = tuple(p.pop("pad_size", (0.08, 0.05)))
        self.qp = ContactQP(ContactQPParams(**p))
        self.arms = ArmModels()
        self._out = {"wrench_des_l": np.zeros(6), "wrench_des_r": np.zeros(6),
                     "saturated": np.zeros(1)}

    def do_step(self, t: float, h: float) -> None:
        T_wb = pose(self.inputs["box_pose"])
        T_bw = np.linalg.inv(T_wb)
        sensors, pads = {}, []
        for s in ("l", "r"):
            Ts = self.arms.sensor(s, self.inputs[f"q_{s}"])
            sensors[s] = T_bw @ Ts
            Tp = T_bw @ self.arms.pad(Ts)
            pads.append((Tp[:3, 3], Tp[:3, :3]))
        grasp = grasp_from_pads(pads, self.pad_size)
        res = self.qp.solve(self.inputs["f_body"], grasp)
        out = {"saturated": np.array([float(res.saturated)])}
        for k, s in enumerate(("l", "r")):
            T_bs = sensors[s]
            R_sb = T_bs[:3, :3].T
            pts = (grasp.points[4 * k:4 * k + 4] - T_bs[:3, 3]) @ R_sb.T
            out[f"wrench_des_{s}"] = -sensor_wrench(res.forces[4 * k:4 * k + 4], pts, R_sb)
        self._out = out

    def get_outputs(self) -> dict:
        return self._out
