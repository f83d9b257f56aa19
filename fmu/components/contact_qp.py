"""The contact-force QP (controller.contact_qp) as a component.

A step whose QP is not solved (neither phase returned an optimum; a saturated least-squares
optimum is solved) publishes no new command: the desired wrenches keep the values of the
last solved step (before any, their initial zeros), ``unsolved`` is 1 and ``saturated`` 0.

A step is one compiled call (geometry.grasp_function: the grasp rows, the same rows stacked
as DAQP takes them, and the read-out W of both desired readings), the law's two phases
(controller.contact_qp.ContactQP.solve_constraints) and W f. The outputs of a step are new
arrays, never written afterwards.
"""

from __future__ import annotations

import numpy as np

from controller.casadi_call import BufferedFunction
from controller.codegen import compiled
from controller.contact_qp import ContactQP, ContactQPParams
from controller.pose_checks import check_pose

from ..component import NON_NEGATIVE, POSITIVE, Component, Variable, as_law_kwargs, law_parameters
from .geometry import ArmModels, geometry_parameters, grasp_function
from .joints import joint_inputs
from .placement import NAMES as PLACEMENT
from .placement import placement_variables


class ContactQPComponent(Component):
    """Desired body force, box pose and joint positions in; desired sensor wrenches out.

    The desired wrenches are in each sensor's frame and in the sensor's reading convention
    (the wrench the environment exerts on the tool), i.e. minus eq. 21's A_k f_k.
    """

    kind = "contact_qp"

    default_period = 0.1  # 10 Hz
    variables = (
        Variable("f_body", "input", 3, "N", "desired contact force on the box, {b}",
                 start=(0.0, 0.0, 0.28 * 9.81)),
        Variable("box_pose", "input", 7, "m|1", "measured box pose", start=(0, 0, 0, 1, 0, 0, 0)),
        *joint_inputs(),
        Variable("wrench_des_l", "output", 6, "N|N.m", "desired left F/T reading"),
        Variable("wrench_des_r", "output", 6, "N|N.m", "desired right F/T reading"),
        Variable("saturated", "output", 1, "1", "1 when the demand was out of reach"),
        Variable("unsolved", "output", 1, "1",
                 "1 when this step's QP was not solved and the last solved wrenches were kept"),
        Variable("pad_size", "parameter", 2, "m", "pad contact rectangle (along box x, z)",
                 start=(0.08, 0.05)),
    ) + law_parameters(ContactQPParams, {
        "mu": ("1", "pad-box friction coefficient", POSITIVE),
        "margin": ("1", "mu_qp = margin * mu (eq. 19); 0: from the reserve rule"),
        "disturbance_rate": ("N/s", "rise rate of a disturbance the reserve must outlast",
                             NON_NEGATIVE),
        "observer_lag": ("s", "the observer's ramp lag; 0: Table I's NESO gains",
                         NON_NEGATIVE),
        "command_delay": ("s", "from an estimate to the grip that answers it", NON_NEGATIVE),
        "mass": ("kg", "nominal load of the reserve rule", POSITIVE),
        "reserve": ("N", "friction kept along each tangent at any load; < 0: the reserve rule"),
        "f_lower": ("N", "lower bound of each contact point's normal force (eq. 20)",
                    NON_NEGATIVE),
        "f_upper": ("N", "upper bound of each contact point's normal force (eq. 20)"),
        "moment_rows": ("1", "also match the demand's moments"),
        "ls_regularization": ("1", "regularization of the least-squares phase"),
        "backend": ("1", "QP solver: 'daqp' or 'proxsuite'"),
        "tolerance": ("N", "demand residual below which phase 1 counts as exact"),
    # fallback may be None, which has no FMI form: it goes in an FMU's JSON parameters
    }, skip=("fallback",), tunable=("mu", "margin", "f_lower", "f_upper")) + placement_variables()

    def initialize(self) -> None:
        self.pad_size = tuple(self.param("pad_size"))
        self.arms = ArmModels({n: self.param(n) for n in PLACEMENT})
        self._geometry = geometry_parameters(self.arms, self.pad_size)
        self.qp = self._qp()
        self._out = {"wrench_des_l": np.zeros(6), "wrench_des_r": np.zeros(6),
                     "saturated": np.zeros(1), "unsolved": np.zeros(1)}

    def _qp(self) -> ContactQP:
        """The law for the parameters, and the compiled grasp rows of its structure."""
        p = as_law_kwargs(self.parameters)
        for n in ("pad_size", *PLACEMENT):
            p.pop(n, None)
        law = ContactQP(ContactQPParams(**p))
        lp = law.p
        if lp.moment_rows:
            raise ValueError("contact_qp: moment_rows needs a 6-value demand; this "
                             "component's f_body has 3 (moment_rows is for the law alone)")
        self._grasp = BufferedFunction(compiled(grasp_function(lp.reserve > 0,
                                                               lp.moment_rows)))
        self._friction = np.array([lp.mu, lp.mu_qp, lp.f_lower, lp.f_upper, lp.reserve])
        return law

    def apply_tuning(self, changes: dict) -> None:
        """New friction or force bounds: the QP (stateless between solves) is set up anew."""
        self.qp = self._qp()

    def grasp_rows(self):
        """G, C, lo, hi, the read-out W and the rows stacked for DAQP of the grasp at the
        inputs (grasp_function; views of buffers, valid until the next call)."""
        inp = self.inputs
        G, C, lo, hi, W, bad, A1t, lo1, hi1, A2t, lo2, hi2 = self._grasp(
            inp["f_body"], inp["box_pose"], inp["q_l"], inp["q_r"], self._geometry,
            self._friction)
        if bad[0] != 0.0:  # a non-finite input or no unit quaternion: say which
            check_pose("contact_qp", inp["box_pose"])
            raise ValueError("contact_qp: non-finite value in f_body, q_l or q_r")
        return G, C, lo, hi, W, (A1t.T, lo1, hi1, A2t.T, lo2, hi2)

    def do_step(self, t: float, h: float) -> None:
        G, C, lo, hi, W, stacked = self.grasp_rows()
        res = self.qp.solve_constraints(self.inputs["f_body"], G, C, lo, hi, stacked)
        if res.solved:
            w = W @ res.forces.reshape(-1)  # a new array: the outputs are never written again
            self._out = {"saturated": np.array([float(res.saturated)]), "unsolved": np.zeros(1),
                         "wrench_des_l": w[:6], "wrench_des_r": w[6:]}
        else:  # keep the last solved wrenches (see the module docstring)
            self._out = {**self._out, "saturated": np.zeros(1), "unsolved": np.ones(1)}

    def get_outputs(self) -> dict:
        return self._out

    def law_state(self) -> dict:
        return {}  # no memory beyond the outputs (which Component.get_state keeps)

    def set_law_state(self, state: dict) -> None:
        pass
