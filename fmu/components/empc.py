"""The EMPC baseline (controller.empc) as a component: replaces mpc + contact_qp.

A step whose QP is not solved publishes no new command: ``f_body`` and the desired wrenches
keep the values of the last solved step (before any, their initial values), ``solved`` is 0
and ``unsolved`` 1.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from controller.contact_qp import ContactQPParams
from controller.empc import EMPC
from controller.mpc import MPCParams
from controller.pose_checks import check_pose
from controller.spatial import quat_to_matrix

from ..component import Component, Variable, as_law_kwargs, bind_period_parameter
from .geometry import ArmModels, desired_readings, grasp_in_box
from .joints import joint_inputs
from .placement import NAMES as PLACEMENT
from .placement import placement_variables
from .reference import HORIZON


class EMPCComponent(Component):
    """State estimate, f_e, preview, box pose and joint positions in; desired sensor wrenches
    and the first-stage body force out."""

    kind = "empc"

    default_period = 0.1  # 10 Hz
    variables = (
        Variable("x_est", "input", 6, "m|m/s", "box position (world) and velocity ({b})"),
        Variable("f_e", "input", 3, "N", "estimated external force, {b}"),
        Variable("box_pose", "input", 7, "m|1", "measured box pose", start=(0, 0, 0, 1, 0, 0, 0)),
        Variable("preview", "input", 6 * (HORIZON + 1), "m|m/s", "reference preview"),
        *joint_inputs(),
        Variable("f_body", "output", 3, "N", "first-stage contact force on the box, {b}",
                 start=(0.0, 0.0, 0.28 * 9.81)),
        Variable("wrench_des_l", "output", 6, "N|N.m", "desired left F/T reading"),
        Variable("wrench_des_r", "output", 6, "N|N.m", "desired right F/T reading"),
        Variable("solved", "output", 1, "1", "1 when the QP reported an optimum"),
        Variable("unsolved", "output", 1, "1",
                 "1 when this step's QP was not solved and the last solved outputs were kept"),
    ) + placement_variables()

    def accepts_any_parameter(self) -> bool:
        return True  # "mpc" and "contact" tables of MPCParams / ContactQPParams fields,
        # and the declared placement

    @staticmethod
    def tables() -> dict[str, set[str]]:
        """The names each parameter table takes (MPCParams' fields; ContactQPParams' and
        the pads' size)."""
        return {"mpc": {f.name for f in dataclasses.fields(MPCParams)},
                "contact": {f.name for f in dataclasses.fields(ContactQPParams)} | {"pad_size"}}

    def setup(self, parameters: dict | None = None) -> None:
        params = dict(parameters or {})
        top = set(self.tables()) | set(PLACEMENT)
        problems = [f"{k} (its parameters are {', '.join(sorted(top))})"
                    for k in sorted(set(params) - top)]
        for table, known in self.tables().items():
            given = params.get(table, {})
            if not isinstance(given, dict):
                problems.append(f"{table} (a table of {', '.join(sorted(known))})")
                continue
            problems += [f"{table}.{k} ({table} takes {', '.join(sorted(known))})"
                         for k in sorted(set(given) - known)]
        if problems:
            raise ValueError(f"empc: unknown parameter(s) {'; '.join(problems)}")
        super().setup(params)

    def initialize(self) -> None:
        p = self.parameters
        mp = as_law_kwargs(p.get("mpc", {}))
        cp = dict(p.get("contact", {}))
        self.pad_size = tuple(cp.pop("pad_size", (0.08, 0.05)))
        self.empc = EMPC(MPCParams(**mp), ContactQPParams(**cp))
        self.arms = ArmModels({n: self.param(n) for n in PLACEMENT})
        self._out = {"f_body": self.empc.mpc.u_prev.copy(), "wrench_des_l": np.zeros(6),
                     "wrench_des_r": np.zeros(6), "solved": np.ones(1), "unsolved": np.zeros(1)}

    @property
    def period(self) -> float:
        """The MPC's Ts (parameter ``mpc.ts``) is the EMPC's period."""
        return float(self.parameters.get("mpc", {}).get("ts", MPCParams().ts))

    def bind_period(self, parameters: dict, period: float) -> dict:
        p = dict(parameters)
        p["mpc"] = bind_period_parameter(dict(p.get("mpc", {})), "ts", period,
                                         "EMPCComponent mpc")
        return p

    def do_step(self, t: float, h: float) -> None:
        for _ in range(self.substeps(h)):  # h / Ts solves with the inputs held
            self._step()

    def _step(self) -> None:
        inp = self.inputs
        check_pose("empc", inp["box_pose"])
        grasp, sensors = grasp_in_box(self.arms, inp["box_pose"], inp["q_l"], inp["q_r"],
                                      self.pad_size)
        R = quat_to_matrix(inp["box_pose"][3:])
        xref = inp["preview"].reshape(HORIZON + 1, 6).copy()
        xref[:, 3:] = xref[:, 3:] @ R  # the preview's world velocities in {b}: rows R^T v
        res = self.empc.solve(inp["x_est"], xref, grasp, inp["f_e"], R)
        if res.solved:
            self._out = {"f_body": res.u, "solved": np.ones(1), "unsolved": np.zeros(1),
                         **desired_readings(grasp, res.forces, sensors)}
        else:  # keep the last solved outputs (see the module docstring)
            self._out = {**self._out, "solved": np.zeros(1), "unsolved": np.ones(1)}

    def get_outputs(self) -> dict:
        return self._out

    def law_state(self) -> dict:
        return {"mpc": self.empc.mpc.get_state()}

    def set_law_state(self, state: dict) -> None:
        self.empc.mpc.set_state(state["mpc"])
