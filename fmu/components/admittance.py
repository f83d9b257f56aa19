"""Admittance with inner velocity loop (controller.admittance) for both arms as a component."""

from __future__ import annotations

import numpy as np

from controller.admittance import AdmittanceParams
from controller.casadi_call import BufferedFunction
from controller.laws import step_function
from controller.pose_checks import check_pose

from ..component import NON_NEGATIVE, POSITIVE, Component, Variable, as_law_kwargs, law_parameters
from .buffered_inputs import BufferedInputs
from .geometry import ArmModels
from .joints import joint_inputs
from .placement import NAMES as PLACEMENT
from .placement import placement_variables


class AdmittanceComponent(BufferedInputs, Component):
    """Desired and measured wrenches, joint positions and the reference velocity in; joint
    velocity commands of both arms out (eq. 21-25)."""

    kind = "admittance"

    period_parameter = "period"  # AdmittanceParams.period

    variables = (
        Variable("ft_l", "input", 6, "N|N.m", "measured left wrench, sensor frame"),
        Variable("ft_r", "input", 6, "N|N.m", "measured right wrench, sensor frame"),
        Variable("wrench_des_l", "input", 6, "N|N.m", "desired left reading"),
        Variable("wrench_des_r", "input", 6, "N|N.m", "desired right reading"),
        *joint_inputs(),
        Variable("v_ref", "input", 3, "m/s", "reference box velocity, world"),
        Variable("box_pose", "input", 7, "m|1", "measured box pose", start=(0, 0, 0, 1, 0, 0, 0)),
        Variable("qd_l", "output", 7, "rad/s", "left joint velocity command"),
        Variable("qd_r", "output", 7, "rad/s", "right joint velocity command"),
        Variable("f_measured", "output", 3, "N",
                 "force both pads apply to the box, from the F/T sensors, {b}"),
    ) + law_parameters(AdmittanceParams, {
        "M": ("kg|kg.m2", "admittance inertia M (eq. 23), translation then rotation",
              POSITIVE),
        "B": ("N.s/m|N.m.s/rad", "admittance damping B (eq. 23)", NON_NEGATIVE),
        "K": ("N/m|N.m/rad", "admittance stiffness K (eq. 23)", NON_NEGATIVE),
        "period": ("s", "loop period of the discrete admittance", POSITIVE),
        "damping_max": ("m", "largest damping of the pseudo-inverse, lambda_max (eq. 25)"),
        "manipulability_threshold": ("1", "manipulability w0 below which damping starts"),
    }, tunable=("M", "B", "K")) + (
        Variable("velocity_limit_scale", "parameter", 1, "1",
                 "joint speed limits of the controller's arm model times this", start=1.0,
                 bounds=POSITIVE),
    ) + placement_variables()

    def initialize(self) -> None:
        self.arms = ArmModels({n: self.param(n) for n in PLACEMENT})
        prm = self._params()
        # One compiled function does both arms' step (controller.admittance_step); the
        # parameters sit in its input buffers, the law's memory in its state buffer.
        f = self._f = BufferedFunction(step_function("admittance_step"))
        f.input("base_l")[...] = self.arms.base["l"][:3, 3]
        f.input("base_r")[...] = self.arms.base["r"][:3, 3]
        f.input("base_pitch")[...] = self.arms.placement["base_pitch"]
        self._set_params(prm)
        self._state = f.input("state")
        self._state_next = f.output("state_next")
        self._w = f.output("manipulability")
        self._manip = np.full(2, np.nan)  # the last step's manipulability (none yet)
        self._pose_ok = f.output("pose_ok")
        self.bind_inputs({n: f.input(n) for n in _INPUTS})
        self._res = [(f.output(n), n) for n in ("qd_l", "qd_r", "f_measured")]
        self._h, self._n = None, 1
        self._out = {"qd_l": np.zeros(7), "qd_r": np.zeros(7), "f_measured": np.zeros(3)}

    def _params(self) -> AdmittanceParams:
        p = {k: v for k, v in as_law_kwargs(self.parameters).items() if k not in PLACEMENT}
        scale = float(p.pop("velocity_limit_scale", self.param("velocity_limit_scale")))
        if not (np.isfinite(scale) and scale > 0):
            raise ValueError(f"admittance velocity_limit_scale must be positive, got {scale}")
        lim = tuple(scale * np.asarray(self.arms.chain.velocity_limits))
        return AdmittanceParams(**{"joint_velocity_limits": lim, **p})

    def _set_params(self, prm: AdmittanceParams) -> None:
        lim = prm.joint_velocity_limits
        if lim is not None and len(lim) != self.arms.chain.dof:
            raise ValueError(f"admittance joint_velocity_limits must have "
                             f"{self.arms.chain.dof} values")
        f = self._f
        for name in ("M", "B", "K", "period", "damping_max", "manipulability_threshold"):
            f.input(name)[...] = getattr(prm, name)
        f.input("velocity_limits")[...] = np.inf if lim is None else lim
        self.prm = prm
        self.ctrl = {s: _ArmView(self, k, prm) for k, s in enumerate(("l", "r"))}

    def apply_tuning(self, changes: dict) -> None:
        """New M, B, K: new values of the step function's inputs, the admittance state kept."""
        self._set_params(self._params())

    def do_step(self, t: float, h: float) -> None:
        if h != self._h:
            self._n, self._h = self.substeps(h), h
        self.sync_inputs()
        f = self._f
        for k in range(self._n):  # h / period steps with the inputs held
            f.evaluate()
            if k == 0 and not self._pose_ok[0]:
                check_pose("admittance", self.inputs["box_pose"])
            self._state[...] = self._state_next
            self._manip[...] = self._w
        self._out = {name: buf.copy() for buf, name in self._res}

    def get_outputs(self) -> dict:
        return self._out

    def law_state(self) -> dict:
        return {s: c.get_state() for s, c in self.ctrl.items()}

    def set_law_state(self, state: dict) -> None:
        for s, c in self.ctrl.items():
            c.set_state(state[s])


_INPUTS = ("q_l", "q_r", "ft_l", "ft_r", "wrench_des_l", "wrench_des_r", "v_ref", "box_pose")


class _ArmView:
    """One arm's share of the component's law memory (the layout of ArmAdmittance's state):
    its twist and x_err are the arm's rows of the step function's state buffer."""

    def __init__(self, comp: AdmittanceComponent, k: int, p: AdmittanceParams):
        self._comp, self._k, self.p = comp, k, p

    @property
    def twist(self) -> np.ndarray:
        return self._comp._state[12 * self._k:12 * self._k + 6].copy()

    @property
    def x_err(self) -> np.ndarray:
        return self._comp._state[12 * self._k + 6:12 * self._k + 12].copy()

    def get_state(self) -> dict:
        """twist, x_err and the last manipulability, as ArmAdmittance.get_state gives them."""
        return {"twist": self.twist, "x_err": self.x_err,
                "manipulability": float(self._comp._manip[self._k])}

    def set_state(self, state: dict) -> None:
        x = self._comp._state[12 * self._k:12 * self._k + 12]
        x[:6] = np.array(state["twist"], dtype=float).reshape(6)
        x[6:] = np.array(state["x_err"], dtype=float).reshape(6)
        self._comp._manip[self._k] = float(state["manipulability"])
