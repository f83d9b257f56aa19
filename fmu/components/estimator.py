"""Object estimation from the wrist sensors (controller.cog_estimation) as a component.

For the transport grasp: each pad's contact point is its centre of pressure on the pad face,
from the sensor's wrench (the moment M = r x F with r on the face plane z = d in the sensor
frame gives r_x = (d F_x - M_y)/F_z, r_y = (M_x + d F_y)/F_z); the object's mass and the
horizontal position of its centre of gravity follow from both arms' forces and points
(estimation paper, eq. 31-33; the CoG's height is not observable from static wrenches).
"""

from __future__ import annotations

import numpy as np

from controller.cog_estimation import estimate_cog

from ..component import Component, Variable
from .geometry import ArmModels
from .placement import NAMES as PLACEMENT
from .placement import placement_variables


class EstimatorComponent(Component):
    """F/T wrenches and joint positions in; contact points, mass and CoG out."""

    variables = (
        Variable("ft_l", "input", 6, "N|N.m", "left wrench, sensor frame"),
        Variable("ft_r", "input", 6, "N|N.m", "right wrench, sensor frame"),
        Variable("q_l", "input", 7, "rad", "left arm joint positions"),
        Variable("q_r", "input", 7, "rad", "right arm joint positions"),
        Variable("contact_l", "output", 3, "m", "left centre of pressure, world"),
        Variable("contact_r", "output", 3, "m", "right centre of pressure, world"),
        Variable("mass", "output", 1, "kg", "estimated object mass"),
        Variable("cog_xy", "output", 2, "m", "estimated CoG, horizontal position (world)"),
        Variable("min_normal", "parameter", 1, "N", "below this squeeze nothing is estimated",
                 start=0.5),
    ) + placement_variables()

    def initialize(self) -> None:
        self.arms = ArmModels({n: self.param(n) for n in PLACEMENT})
        self.min_normal = float(self.param("min_normal"))
        self._out = {"contact_l": np.zeros(3), "contact_r": np.zeros(3),
                     "mass": np.zeros(1), "cog_xy": np.zeros(2)}

    def do_step(self, t: float, h: float) -> None:
        d = self.arms.pad_offset
        pts, forces = [], []
        for s in ("l", "r"):
            F, M = self.inputs[f"ft_{s}"][:3], self.inputs[f"ft_{s}"][3:]
            if abs(F[2]) < self.min_normal:
                return  # not squeezing: keep the last estimate
            r = np.array([(d * F[0] - M[1]) / F[2], (M[0] + d * F[1]) / F[2], d])
            T = self.arms.sensor(s, self.inputs[f"q_{s}"])
            pts.append(T[:3, :3] @ r + T[:3, 3])
            forces.append(T[:3, :3] @ F)
        try:
            est = estimate_cog(pts, forces)
        except ValueError:
            return  # the forces carry no weight yet (e.g. the box still on the table)
        self._out = {"contact_l": pts[0], "contact_r": pts[1], "mass": np.array([est.mass]),
                     "cog_xy": est.horizontal}

    def get_outputs(self) -> dict:
        return self._out

    def law_state(self) -> dict:
        return {}  # no memory beyond the outputs (which Component.get_state keeps)

    def set_law_state(self, state: dict) -> None:
        pass
