"""What a wrist F/T sensor measures in DART: the tared wrench of the environment on the tool.

Sensor frame = the flange face, force then moment about its origin. The wrench is the sensor
link's body force (the wrench the arm passes to it) removed, less the tool's own gravity (the
tool: sensor, pad base, pad links), as a tared sensor reads it. What the sensor adds to it
(rate, bias, noise, dropouts) is :class:`sensors.ForceTorqueSensor`'s.
"""

from __future__ import annotations

import dartpy as dart
import numpy as np

from .scene import TOOL_LINKS

_WORLD = dart.dynamics.Frame.World()
#: the links the pad's slides move (besides the shear links)
_MOVING = ("pad_tilt_x_link", "pad_tilt_y_link", "pad_link")


class ToolWrench:
    """The true wrench on one arm's tool, for that arm's joint positions ``q`` (12: 7 arm
    joints, then the pad's shear x, shear y, tilt x, tilt y and normal slide)."""

    __slots__ = ("sensor", "_mass", "_mc0", "_slide_mass", "_neg_g")

    def __init__(self, arm, gravity: float):
        """The tool's mass and first moment in the sensor frame with the pad slides at 0; the
        slides move the shear links and the pad by (qx, 0, 0), (qx, qy, 0), (qx, qy, qz)."""
        self.sensor = arm.getBodyNode("ft_sensor_link")
        tool = [arm.getBodyNode(b) for b in TOOL_LINKS]
        T = np.asarray(self.sensor.getWorldTransform().matrix())
        qs = arm.getPositions()[[7, 8, 11]]
        masses = {bn.getName(): bn.getMass() for bn in tool}
        mass, mc = 0.0, np.zeros(3)
        for bn in tool:
            c = T[:3, :3].T @ (np.asarray(bn.getCOM()) - T[:3, 3])
            mass += bn.getMass()
            mc += bn.getMass() * c
        slide_mass = np.array([
            masses["pad_shear_x_link"] + masses["pad_shear_y_link"]
            + sum(masses[n] for n in _MOVING),
            masses["pad_shear_y_link"] + sum(masses[n] for n in _MOVING),
            masses["pad_link"]])
        self._slide_mass = slide_mass.tolist()
        self._mass = mass
        self._mc0 = (mc - slide_mass * qs).tolist()
        self._neg_g = -gravity

    def wrench(self, q: list) -> list:
        """Tared wrench, sensor frame, [force; moment]: f = -f_arm - m R^T (0, 0, -g),
        tau = -tau_arm - c x (m R^T (0, 0, -g)), c the tool's centre of mass following the pad
        slide (the pad's small tilt neglected in it)."""
        r = self.sensor.getTransform(_WORLD).matrix()[2].tolist()  # R's third row
        b = self.sensor.getBodyForce().tolist()  # DART order: moment, force
        m, ng = self._mass, self._neg_g
        g0, g1, g2 = m * (r[0] * ng), m * (r[1] * ng), m * (r[2] * ng)
        mc, sm = self._mc0, self._slide_mass
        c0 = (mc[0] + sm[0] * q[7]) / m
        c1 = (mc[1] + sm[1] * q[8]) / m
        c2 = (mc[2] + sm[2] * q[11]) / m
        return [-b[3] - g0, -b[4] - g1, -b[5] - g2, -b[0] - (c1 * g2 - c2 * g1),
                -b[1] - (c2 * g0 - c0 * g2), -b[2] - (c0 * g1 - c1 * g0)]
