"""A source of constant values (e.g. mode ac's fixed desired wrenches)."""

from __future__ import annotations

import numpy as np

from ..component import Component, Variable


class ConstantWrenches(Component):
    """Outputs the parameters ``wrench_l`` and ``wrench_r`` (desired F/T readings).

    Mode ``ac`` of the transport paper: the desired force of each sensor is constant,
    F_d,l = [0, mu m g / 2, m g / 2] and F_d,r = [0, -mu m g / 2, m g / 2] in the paper's
    sensor frames. In the plant's sensor frames (z into the box, y up) and the reading
    convention (the wrench the box exerts on the tool) that is [0, -m g / 2, -normal] for
    both arms, with ``normal`` the squeeze: the paper's literal mu m g / 2 by default, or
    m g / (2 mu), the value it probably meant (set ``normal``).
    """

    variables = (
        Variable("wrench_des_l", "output", 6, "N|N.m", "desired left F/T reading"),
        Variable("wrench_des_r", "output", 6, "N|N.m", "desired right F/T reading"),
        Variable("mass", "parameter", 1, "kg"), Variable("mu", "parameter", 1, "1"),
        Variable("normal", "parameter", 1, "N"), Variable("gravity", "parameter", 1, "m/s2"),
    )

    def initialize(self) -> None:
        p = self.parameters
        m, mu, g = float(p.get("mass", 0.28)), float(p.get("mu", 0.18)), float(
            p.get("gravity", 9.81))
        normal = float(p.get("normal", mu * m * g / 2))
        w = np.array([0.0, -m * g / 2, -normal, 0.0, 0.0, 0.0])
        self._out = {"wrench_des_l": w.copy(), "wrench_des_r": w.copy()}

    def do_step(self, t: float, h: float) -> None:
        pass

    def get_outputs(self) -> dict:
        return self._out
