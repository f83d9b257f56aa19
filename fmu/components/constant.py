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

    kind = "constant_wrenches"

    variables = (
        Variable("wrench_des_l", "output", 6, "N|N.m", "desired left F/T reading"),
        Variable("wrench_des_r", "output", 6, "N|N.m", "desired right F/T reading"),
        Variable("mass", "parameter", 1, "kg", "box mass", start=0.28),
        Variable("mu", "parameter", 1, "1", "pad-box friction coefficient", start=0.18),
        Variable("normal", "parameter", 1, "N",
                 "squeeze of each pad; <= 0 takes the paper's literal mu m g / 2", start=0.0),
        Variable("gravity", "parameter", 1, "m/s2", "gravitational acceleration", start=9.81),
    )

    def initialize(self) -> None:
        m, mu, g = (float(self.param(n)) for n in ("mass", "mu", "gravity"))
        normal = float(self.param("normal"))
        if normal <= 0:
            normal = mu * m * g / 2
        w = np.array([0.0, -m * g / 2, -normal, 0.0, 0.0, 0.0])
        self._out = {"wrench_des_l": w.copy(), "wrench_des_r": w.copy()}

    def do_step(self, t: float, h: float) -> None:
        pass

    def get_outputs(self) -> dict:
        return self._out

    def law_state(self) -> dict:
        return {}  # no memory beyond the outputs (which Component.get_state keeps)

    def set_law_state(self, state: dict) -> None:
        pass
