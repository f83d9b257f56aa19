"""The desired box trajectory (controller.reference.Ramp) and the MPC's preview of it."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from controller.casadi_call import BufferedFunction
from controller.laws import PREVIEW_HORIZON, step_function
from controller.reference import Ramp, RampSum
from controller.reference_casadi import PARAM_NAMES

from ..component import NON_NEGATIVE, POSITIVE, Component, Variable

HORIZON = PREVIEW_HORIZON


def _speed_to_end(distance: float, duration: float, accel: float) -> float:
    """Cruise speed of a trapezoidal profile that covers ``distance`` in ``duration``.

    D = v (T - v / a) gives v = (a T - sqrt(a^2 T^2 - 4 a D)) / 2 (D / T when a = 0).
    """
    if accel == 0.0:
        return distance / duration
    disc = (accel * duration) ** 2 - 4.0 * accel * distance
    if disc < 0:
        raise ValueError(f"reference: a rise of {distance} m in {duration} s needs an "
                         f"acceleration above accel = {accel} m/s2")
    return (accel * duration - disc ** 0.5) / 2.0


class ReferenceComponent(Component):
    """Outputs the reference position, velocity and the (N+1) x 6 preview, flattened."""

    kind = "reference"

    variables = (
        Variable("p_ref", "output", 3, "m", "reference box position, world"),
        Variable("v_ref", "output", 3, "m/s", "reference box velocity, world"),
        Variable("preview", "output", 6 * (HORIZON + 1), "m|m/s",
                 "x_ref = [p, v] at t, t + Ts, .., t + N Ts"),
        Variable("start", "parameter", 3, "m", "box position where the transport starts",
                 start=(0.30, 0.0, 0.30)),
        Variable("end", "parameter", 3, "m", "box position where it ends",
                 start=(0.72, 0.0, 0.33)),
        Variable("speed", "parameter", 3, "m/s", "speed of each axis along the way",
                 start=(0.4, 0.0, 0.1), bounds=NON_NEGATIVE),
        Variable("t0", "parameter", 1, "s", "when the transport starts", start=0.0,
                 bounds=NON_NEGATIVE),
        Variable("ts", "parameter", 1, "s", "spacing of the preview (the MPC's Ts)", start=0.1,
                 bounds=POSITIVE),
        Variable("lift", "parameter", 1, "m", "rise before the transport (preload phase)",
                 start=0.0),
        Variable("lift_start", "parameter", 1, "s", "when the rise starts; it ends at t0",
                 start=0.0),
        Variable("accel", "parameter", 1, "m/s2",
                 "acceleration of each axis's trapezoidal speed profile (0: velocity steps); "
                 "half the MPC's a_max by default, so the MPC keeps room to correct",
                 start=1.0, bounds=NON_NEGATIVE),
    )

    def initialize(self) -> None:
        t0 = float(self.param("t0"))
        start = tuple(self.param("start"))
        accel = float(self.param("accel"))
        transport = Ramp(start, tuple(self.param("end")), tuple(self.param("speed")), t0, accel)
        lift = float(self.param("lift"))
        if lift == 0.0:
            self.ramp = transport
        else:
            t1 = float(self.param("lift_start"))
            if not 0.0 <= t1 < t0:
                raise ValueError(f"reference: lift_start must be in [0, t0), got {t1}")
            # the rise's speed is set so that it ends at t0 with the same acceleration
            rise = Ramp((0.0, 0.0, 0.0), (0.0, 0.0, lift), (0.0, 0.0, _speed_to_end(
                abs(lift), t0 - t1, accel)), t1, accel)
            self.ramp = RampSum(start, (rise, transport))
        self.ts = float(self.param("ts"))
        if not (np.isfinite(self.ts) and self.ts > 0):
            raise ValueError(f"reference ts must be positive, got {self.ts}")
        # Compiled casadi forms of the same path (controller.reference_casadi), the
        # parameters in their input buffers; the preview is evaluated only when read.
        self._sample = BufferedFunction(step_function("reference_sample"))
        self._preview = BufferedFunction(step_function("reference_preview"))
        for f in (self._sample, self._preview):
            for name in PARAM_NAMES:
                f.input(name)[...] = self.param(name)
        self._preview.input("ts")[...] = self.ts
        self._t = self._sample.input("t")
        self._p, self._v = self._sample.output("p_ref"), self._sample.output("v_ref")
        self._eval(0.0)

    def _eval(self, t: float) -> None:
        self._t[0] = t
        self._sample.evaluate()
        self._out = Outputs(self._p.copy(), self._v.copy(), t, self._preview_at)

    def _preview_at(self, t: float) -> np.ndarray:
        """x_ref = [p, v] at t, t + Ts, .., t + N Ts, flattened (eq. of the Ramp)."""
        self._preview.input("t")[0] = t
        self._preview.evaluate()
        return self._preview.res[0].copy()

    def do_step(self, t: float, h: float) -> None:
        self._eval(t + h)

    def get_outputs(self) -> Mapping:
        return self._out

    def law_state(self) -> dict:
        return {}  # no memory beyond the outputs (which Component.get_state keeps)

    def set_law_state(self, state: dict) -> None:
        pass


class Outputs(Mapping):
    """The reference's outputs at one time: p_ref and v_ref, and the preview computed on
    first read (only the 10 Hz MPC reads it). Never changed once made; a deep copy is a
    plain dict of all three."""

    _NAMES = ("p_ref", "v_ref", "preview")

    def __init__(self, p_ref: np.ndarray, v_ref: np.ndarray, t: float, preview_at):
        self._d = {"p_ref": p_ref, "v_ref": v_ref}
        self._t, self._preview_at = t, preview_at

    def __getitem__(self, name: str) -> np.ndarray:
        if name == "preview" and name not in self._d:
            self._d["preview"] = self._preview_at(self._t)
        return self._d[name]

    def __iter__(self):
        return iter(self._NAMES)

    def __len__(self) -> int:
        return 3

    def __deepcopy__(self, memo) -> dict:
        return {k: self[k].copy() for k in self._NAMES}
