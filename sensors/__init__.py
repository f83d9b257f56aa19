"""Sensor models that know no physics engine: what a plant's sensors add to the true values
it reads from its engine (sampling rate, bias, noise, latency, faults). numpy only.

A plant (:mod:`plant_dart`, and any other engine's plant) owns one random generator and
passes it to each sensor in a fixed order, so that a run's random stream is the plant's
to define; it reads the true values from its engine only when a sensor is due
(:meth:`ForceTorqueSensor.due`). A sensor fault is any object with ``active(t) -> bool``
(an F/T dropout also has ``value``, ``"hold"`` or ``"zero"``), such as
:class:`plant_dart.events.SensorFault`.

This package sits at the bottom beside the plants and imports none of them.
"""

from .camera import Camera
from .clock import samples_due
from .force_torque import ForceTorqueSensor

__all__ = ["Camera", "ForceTorqueSensor", "samples_due"]
