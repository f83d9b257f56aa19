"""The grip reflex (controller.grip) as a component between the contact QP and the admittance.

A component of its own rather than a part of the admittance: the paper's admittance stays as
the paper has it (mode mpc_neso_ac), and the reflex is one block a user can wire in or leave
out (mode mpc_neso_ac_grip). It runs at the wrist sensors' 1 kHz, takes the contact QP's
desired readings (held between its 10 Hz updates) and hands the admittance the same readings
with the squeeze it adds.

``grip_max`` = 80 N per pad, the bound on the squeeze while a pad slides: a third more than
the contact QP's own ceiling (4 corners x f_upper = 15 N = 60 N per pad), the squeeze that
the 0.8 kg box with experiment B's heaviest loads needs at the QP's friction factor, and a
squeeze at which the Gen3's joints stay inside their torque limits in Duet's grasp (the run
summary's ``joint_torques`` gives the torques a run asked for; joint 2 carries the arm's own
weight and is the nearest to its limit, the squeeze loads joints 1 and 3).
"""

from __future__ import annotations

import numpy as np

from controller.casadi_call import BufferedFunction
from controller.grip import GripParams
from controller.laws import step_function

from ..component import NON_NEGATIVE, POSITIVE, Component, Variable, as_law_kwargs, law_parameters
from .buffered_inputs import BufferedInputs
from .geometry import ArmModels
from .joints import joint_inputs
from .placement import NAMES as PLACEMENT
from .placement import placement_variables

_INPUTS = ("wrench_qp_l", "wrench_qp_r", "ft_l", "ft_r", "v_ref")


class GripComponent(BufferedInputs, Component):
    """The contact QP's desired readings, the wrist F/T, the joints and the reference
    velocity in; the desired readings with the reflex's squeeze out (eq. G0-G4)."""

    kind = "grip"

    period_parameter = "period"

    variables = (
        Variable("wrench_qp_l", "input", 6, "N|N.m", "contact QP's desired left reading"),
        Variable("wrench_qp_r", "input", 6, "N|N.m", "contact QP's desired right reading"),
        Variable("ft_l", "input", 6, "N|N.m", "measured left wrench, sensor frame"),
        Variable("ft_r", "input", 6, "N|N.m", "measured right wrench, sensor frame"),
        *joint_inputs(),
        Variable("v_ref", "input", 3, "m/s", "reference box velocity, world"),
        Variable("wrench_des_l", "output", 6, "N|N.m", "desired left reading with the squeeze"),
        Variable("wrench_des_r", "output", 6, "N|N.m", "desired right reading with the squeeze"),
        Variable("squeeze_added", "output", 1, "N", "normal force the reflex adds per pad"),
        Variable("utilisation", "output", 2, "1",
                 "measured t / (mu n) of the left and right pad (1: at the pyramid)"),
    ) + law_parameters(GripParams, {
        "mu": ("1", "friction coefficient of the controller's pyramid (the contact QP's)",
               POSITIVE),
        "rho_on": ("1", "utilisation above which the reflex raises the squeeze (eq. G1)",
                   (0.0, 1.0, False, True)),
        "k_up": ("1/s", "rise rate of the added squeeze (eq. G3)"),
        "k_down": ("1/s", "return rate of the added squeeze (eq. G3)"),
        "grip_max": ("N", "largest normal force per pad the reflex asks for (eq. G2)",
                     POSITIVE),
        "tool_mass": ("kg", "mass between each wrist sensor and its pad", NON_NEGATIVE),
        "tool_lag": ("s", "lag of the tool's velocity behind the reference (admittance M/B)"),
        "smoothing": ("s", "time constant of the measured pad forces' low-pass"),
        "boost": ("1", "gain on the normal-force error handed to the admittance (eq. G4)",
                  NON_NEGATIVE),
        "period": ("s", "loop period of the reflex", POSITIVE),
    }) + placement_variables()

    def initialize(self) -> None:
        p = as_law_kwargs(self.parameters)
        self.arms = ArmModels({n: self.param(n) for n in PLACEMENT})
        self.p = GripParams(**{k: v for k, v in p.items() if k not in PLACEMENT})
        f = self._f = BufferedFunction(step_function("grip_step"))
        for name in ("mu", "rho_on", "k_up", "k_down", "grip_max", "tool_mass", "tool_lag",
                     "smoothing", "boost", "period"):
            f.input(name)[...] = getattr(self.p, name)
        self._q = {s: np.zeros(7) for s in ("l", "r")}  # FK here, not in the law
        self.bind_inputs({**{n: f.input(n) for n in _INPUTS},
                          **{f"q_{s}": q for s, q in self._q.items()}})
        self._mem = {n: f.input(n) for n in ("dn", "v_tool", "f_l", "f_r")}
        self._R = {s: f.input(f"R_{s}") for s in ("l", "r")}
        self._res = {n: f.output(n) for n in ("dn_next", "v_tool_next", "f_l_next",
                                              "f_r_next", "wrench_des_l", "wrench_des_r",
                                              "utilisation")}
        self._started = False
        self._h, self._n = None, 1
        self._out = {"wrench_des_l": np.zeros(6), "wrench_des_r": np.zeros(6),
                     "squeeze_added": np.zeros(1), "utilisation": np.zeros(2)}

    def do_step(self, t: float, h: float) -> None:
        if h != self._h:
            self._n, self._h = self.substeps(h), h
        self.sync_inputs()
        for s in ("l", "r"):
            q = self._q[s]
            if not np.all(np.isfinite(q)):
                raise ValueError(f"grip: input q_{s} must be 7 finite joint positions")
            self._R[s][...] = self.arms.sensor(s, q)[:3, :3]
        if not self._started:  # the tool at the reference velocity, no force smoothed yet
            self._mem["v_tool"][...] = self.inputs["v_ref"]
            self._started = True
        r, f = self._res, self._f
        for _ in range(self._n):
            f.evaluate()
            if not np.isfinite(r["dn_next"][0]):
                raise ValueError("grip: the wrenches and the reference velocity must be "
                                 "finite")
            for n, buf in self._mem.items():
                buf[...] = r[f"{n}_next"]
        self._out = {"wrench_des_l": r["wrench_des_l"].copy(),
                     "wrench_des_r": r["wrench_des_r"].copy(),
                     "squeeze_added": r["dn_next"].copy(),
                     "utilisation": r["utilisation"].copy()}

    def get_outputs(self) -> dict:
        return self._out

    def law_state(self) -> dict:
        return {**{n: buf.copy().tolist() for n, buf in self._mem.items()},
                "started": self._started}

    def set_law_state(self, state: dict) -> None:
        for n, buf in self._mem.items():
            buf[...] = np.asarray(state[n], float).reshape(buf.shape)
        self._started = bool(state["started"])
