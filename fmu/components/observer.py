"""The NESO (controller.observer) as a component."""

from __future__ import annotations

import numpy as np

from controller.box_model import GRAVITY
from controller.observer import NESO, ESOParams
from controller.spatial import quat_to_matrix

from ..component import Component, Variable, as_law_kwargs, law_parameters


class ObserverComponent(Component):
    """Measured box pose and applied body force in; f_e, position, velocity estimates out."""

    variables = (
        Variable("box_pose", "input", 7, "m|1", "measured box position and quaternion"),
        Variable("f_applied", "input", 3, "N", "contact force applied to the box, {b}",
                 start=(0.0, 0.0, 0.28 * 9.81)),
        Variable("f_e", "output", 3, "N", "estimated external force, {b}"),
        Variable("f_e_world", "output", 3, "N", "estimated external force, world"),
        Variable("x_est", "output", 6, "m|m/s", "position (world) and velocity estimate"),
    ) + law_parameters(ESOParams, {
        "beta": ("1", "observer gains beta_1..3 of eq. 7 (Table I)"),
        "alpha": ("1", "exponents alpha_1, alpha_2 of the fal functions (eq. 7)"),
        "delta": ("m", "linear zone width delta of the fal functions (eq. 7)"),
        "mass": ("kg", "model mass m of the box"),
        "period": ("s", "update period h"),
    })

    def initialize(self) -> None:
        self.p = ESOParams(**as_law_kwargs(self.parameters))
        self.neso = NESO(self.p)
        self._started = False
        self._out = {"f_e": np.zeros(3), "f_e_world": np.zeros(3), "x_est": np.zeros(6)}

    def do_step(self, t: float, h: float) -> None:
        pose = self.inputs["box_pose"]
        y = pose[:3]
        R = quat_to_matrix(pose[3:])
        if not self._started:
            self.neso.reset(y0=y)
            self._started = True
        f_w = R @ self.inputs["f_applied"] + self.p.mass * GRAVITY
        self.neso.update(y, f_w)
        self._out = {"f_e": self.neso.force_body(R), "f_e_world": self.neso.force_world,
                     "x_est": np.concatenate([self.neso.position, R.T @ self.neso.velocity])}

    def get_outputs(self) -> dict:
        return self._out

