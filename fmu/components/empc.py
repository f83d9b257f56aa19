"""The EMPC baseline (controller.empc) as a component: replaces mpc + contact_qp.

A step whose QP is not solved publishes no new command: ``f_body`` and the desired wrenches
keep the values of the last solved step (before any, their initial values), ``solved`` is 0
and ``unsolved`` 1.

A step is one compiled call (:func:`empc_qp_function`: the MPC's condensed QP from the
measured pose and the preview, fmu.components.mpc.measured_qp_function; the grasp rows and
the read-out W of both desired readings from the pose and the joint positions,
geometry.grasp_function; their stacking into the EMPC QP, controller.empc.stacking_function;
the input checks), the law's solve (controller.empc.EMPC.solve_stacked) and the read-out
W f_0. The native EMPC FMU (fmu.native.empc_law) composes the same Function with casadi's
DAQP. The outputs of a step are new arrays, never written afterwards.
"""

from __future__ import annotations

import dataclasses
import functools

import casadi as ca
import numpy as np

from controller.casadi_call import BufferedFunction, dense_function
from controller.codegen import compiled
from controller.contact_qp import ContactQPParams
from controller.empc import CONTACTS, EMPC, STACK_INPUTS, STACK_OUTPUTS, stacking_function, unstack
from controller.mpc import QP_OUTPUTS, MPCParams, qp_parameters
from controller.pose_checks import check_pose

from ..component import Component, Variable, as_law_kwargs, bind_period_parameter
from .geometry import GEOMETRY_SIZE, ArmModels, geometry_parameters, grasp_function
from .joints import joint_inputs
from .mpc import measured_qp_function
from .placement import NAMES as PLACEMENT
from .placement import placement_variables
from .reference import HORIZON

#: inputs of :func:`empc_qp_function`
QP_INPUTS = ("x_est", "f_e", "box_pose", "preview", "q_l", "q_r", "u_prev", "params",
             "geometry", "friction", "eps")
#: outputs of :func:`empc_qp_function`
QP_DATA = (*STACK_OUTPUTS, "W", "bad")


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
        Variable("solved", "output", 1, "1", "1 when the QP reported an optimum",
                 start=1.0),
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
        law, c = self.empc.mpc.p, self.empc.cp
        self._qp = BufferedFunction(compiled(empc_qp_function(
            law.horizon, law.model, law.input_weight_about, c.reserve > 0)))
        self._fixed = {"params": qp_parameters(law),
                       "geometry": geometry_parameters(self.arms, self.pad_size),
                       "friction": np.array([c.mu, c.mu_qp, c.f_lower, c.f_upper, c.reserve]),
                       "eps": np.array([self.empc.reg])}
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

    def qp_data(self) -> tuple[dict, np.ndarray]:
        """This step's EMPC QP (controller.empc.unstack's dict) and read-out W from the
        inputs (views of buffers, valid until the next call)."""
        inp = self.inputs
        vals = {**inp, "u_prev": self.empc.mpc.u_prev, **self._fixed}
        *qp, W, bad = self._qp(*(vals[k] for k in QP_INPUTS))
        if bad[0] != 0.0:  # a non-finite input or no unit quaternion: say which
            check_pose("empc", inp["box_pose"])
            raise ValueError("empc: non-finite value in x_est, f_e, preview, q_l or q_r")
        return unstack(qp), W

    def _step(self) -> None:
        qp, W = self.qp_data()
        res = self.empc.solve_stacked(qp)
        if res.solved:
            w = W @ res.forces.reshape(-1)  # a new array: the outputs are never written again
            self._out = {"f_body": res.u, "solved": np.ones(1), "unsolved": np.zeros(1),
                         "wrench_des_l": w[:6], "wrench_des_r": w[6:]}
        else:  # keep the last solved outputs (see the module docstring)
            self._out = {**self._out, "solved": np.zeros(1), "unsolved": np.ones(1)}

    def get_outputs(self) -> dict:
        return self._out

    def law_state(self) -> dict:
        return {"mpc": self.empc.mpc.get_state()}

    def set_law_state(self, state: dict) -> None:
        self.empc.mpc.set_state(state["mpc"])


@functools.lru_cache(maxsize=8)
def empc_qp_function(N: int, model: str, about: str, reserve: bool) -> ca.Function:
    """The EMPC QP from the component's inputs (module docstring): inputs :data:`QP_INPUTS`
    (u_prev: the last solved first-stage force; params: controller.mpc.qp_parameters;
    geometry: geometry.geometry_parameters; friction: mu, mu_qp, f_lower, f_upper, reserve R;
    eps: the regularization), outputs :data:`QP_DATA`: the stacked QP, W (12 x 3n: the
    desired readings are W f_0) and ``bad`` (1 when an input is not finite or the
    quaternion is not a unit one)."""
    mpc_qp = measured_qp_function(N, model, about)
    grasp = grasp_function(reserve, False)
    sizes = {"x_est": 6, "f_e": 3, "box_pose": 7, "preview": 6 * (N + 1), "q_l": 7, "q_r": 7,
             "u_prev": 3, "params": mpc_qp.size1_in(5), "geometry": GEOMETRY_SIZE,
             "friction": 5, "eps": 1}
    s = {k: ca.MX.sym(k, sizes[k]) for k in QP_INPUTS}
    qp = dict(zip([*QP_OUTPUTS, "bad"], mpc_qp(*(s[k] for k in ("x_est", "f_e", "box_pose",
                                                                 "preview", "u_prev",
                                                                 "params"))), strict=True))
    G, Cp, lp, up, W, bad_grasp, *_ = grasp(ca.DM.zeros(3), s["box_pose"], s["q_l"], s["q_r"],
                                            s["geometry"], s["friction"])
    rows = Cp.size1() // CONTACTS
    stacked = stacking_function(N, CONTACTS, rows)(*(qp[k] for k in STACK_INPUTS[:7]), Cp,
                                                    lp, up, s["eps"])
    bad = ca.fmax(qp["bad"], bad_grasp)
    return dense_function("empc_qp", list(s.values()), [*stacked, W, bad], list(QP_INPUTS),
                          list(QP_DATA))
