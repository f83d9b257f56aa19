"""Object estimation from the wrist sensors (controller.cog_estimation) as a component.

For the transport grasp: each pad's contact point is its centre of pressure on the pad face,
from the sensor's wrench (the moment M = r x F with r on the face plane z = d in the sensor
frame gives r_x = (d F_x - M_y)/F_z, r_y = (M_x + d F_y)/F_z); the object's mass and the
horizontal position of its centre of gravity follow from both arms' forces and points
(estimation paper, eq. 31-33; the CoG's height is not observable from static wrenches).

Each estimate takes the mean wrench of the last ``window`` s of the sensor's samples
(controller.wrench_window), ``sensor_rate`` the rate the wrenches arrive at (the transport
plant's ft_rate, 1000 Hz by default); the window is a whole number of those samples, 0 is one
raw sample (the estimate of the last sample only, as before the window existed). A step of h
counts h sensor_rate samples of the held inputs (a whole number, else ValueError): stepped
at the sensor's period, as in the runs, every sample enters once. Until the window has
filled, the mean is over the samples so far.
"""

from __future__ import annotations

import numpy as np

from controller.cog_estimation import estimate_cog
from controller.wrench_window import WrenchWindow, window_samples

from ..component import Component, Variable
from .geometry import ArmModels
from .joints import joint_inputs
from .placement import NAMES as PLACEMENT
from .placement import placement_variables


class EstimatorComponent(Component):
    """F/T wrenches and joint positions in; contact points, mass and CoG out."""

    kind = "estimator"

    variables = (
        Variable("ft_l", "input", 6, "N|N.m", "left wrench, sensor frame"),
        Variable("ft_r", "input", 6, "N|N.m", "right wrench, sensor frame"),
        *joint_inputs(),
        Variable("contact_l", "output", 3, "m", "left centre of pressure, world"),
        Variable("contact_r", "output", 3, "m", "right centre of pressure, world"),
        Variable("mass", "output", 1, "kg", "estimated object mass"),
        Variable("cog_xy", "output", 2, "m", "estimated CoG, horizontal position (world)"),
        Variable("min_normal", "parameter", 1, "N", "below this squeeze nothing is estimated",
                 start=0.5),
        Variable("window", "parameter", 1, "s", "the wrench is averaged over this window "
                 "(0: one sample; a whole number of sensor samples)", start=0.0),
        Variable("sensor_rate", "parameter", 1, "Hz", "rate of the F/T samples the inputs "
                 "carry", start=1000.0),
    ) + placement_variables()

    def initialize(self) -> None:
        self.arms = ArmModels({n: self.param(n) for n in PLACEMENT})
        self.min_normal = float(self.param("min_normal"))
        self.sensor_rate = float(self.param("sensor_rate"))
        n = window_samples(float(self.param("window")), self.sensor_rate, "estimator "
                           "parameter window", "estimator parameter sensor_rate")
        self._windows = {s: WrenchWindow(n) for s in ("l", "r")}
        self._out = {"contact_l": np.zeros(3), "contact_r": np.zeros(3),
                     "mass": np.zeros(1), "cog_xy": np.zeros(2)}

    def do_step(self, t: float, h: float) -> None:
        m = h * self.sensor_rate
        if round(m) < 1 or abs(m - round(m)) > 1e-6:
            raise ValueError(f"EstimatorComponent: a step of h = {h!r} s is not a whole number "
                             f"of samples at the estimator parameter sensor_rate "
                             f"{self.sensor_rate:g} Hz")
        wrench = {}
        for s in ("l", "r"):
            for _ in range(min(round(m), self._windows[s].n)):
                self._windows[s].push(self.inputs[f"ft_{s}"])
            wrench[s] = self._windows[s].mean()
        d = self.arms.pad_offset
        pts, forces = [], []
        for s in ("l", "r"):
            F, M = wrench[s][:3], wrench[s][3:]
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
        return {s: w.state() for s, w in self._windows.items()}  # the window's samples

    def set_law_state(self, state: dict) -> None:
        for s, w in self._windows.items():
            w.set_state(state[s])
