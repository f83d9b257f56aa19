"""The NESO (controller.observer) as a component, on the measured or the commanded force.

Force input (``force_input``):

* ``"measured"`` (default): ``f_applied`` is the force both pads apply to the box as the
  wrist F/T sensors give it (the admittance's ``f_measured``). A tared sensor reading r_k
  (the environment's force on the tool) also carries the inertia of the tool m_t between
  sensor and pad: the pad's force on the box is f_k = -r_k - m_t a, with a the box's
  acceleration (rigid grasp). So the measured sum f_meas = sum_k -r_k = sum_k f_k + m_tools a,
  and the box's m a = sum_k f_k + m g + f_ext becomes

      (m + m_tools) a = f_meas + m g + f_ext,

  the observed mass is box plus tools (``mass`` + ``tool_mass``) and the known gravity is
  the box's weight alone: eq. 7 runs with u = (f_meas + m g) / (m + m_tools) and
  f_e = (m + m_tools) z3.
* ``"commanded"`` (the paper-literal wiring): ``f_applied`` is the MPC's commanded body
  force u and the observed mass is m. A box held by two admittance-controlled arms obeys
  m a + 2 B (v - v_ref) = u + m g + f_ext (see controller.mpc), so this observer converges
  to d = f_ext - 2 B (v - v_ref), which is -(u + m g) once the box creeps steadily: it cannot
  see a push or a weight.

Release (``release_rule``). While the box sits on the table, the table's support N_t (>= 0,
up) acts on it too. The box is at rest there (the camera sees it where it was), so eq. 6
reduces to 0 = U + d per axis, with U = (f_meas + m_box g) / m the known acceleration: the
unknown force is read off the F/T at once, m d_z = m_box g - f_meas,z = N_t - (m_true -
m_box) g, the support minus the load the model lacks. Two facts make a rule of it. The table
only pushes up, so an upward d_z on the table is support, which the controller must not
cancel, and a downward one is a load the pads lack: the box stays down although the pads
carry more than its model weight, so it is at least f_meas,z / g heavy. And at lift-off
N_t = 0, so min(d_z, 0) is the box's true missing load exactly when it rises.

* ``"one_sided"`` (default): before the release, z3 is z3,x = z3,y = 0 (the table's
  friction is support too) and z3,z = min(-U_z, 0). The MPC then asks for the load the pads
  are seen to carry, plus its own position feedback, at its next update: a box heavier than
  the model is lifted within a few MPC periods (experiment A: 0.45 kg at 0.75 s, 0.8 kg at
  0.89 s, against 0.66 s for the nominal 0.28 kg), and the pads slip only while it is still
  down (about 2 mm for 0.45 kg, 4 mm for 0.8 kg). A box lighter than the model rises at the
  model's squeeze and is released by the camera.
* ``"camera"``: z3 is held at 0 until the release (the first reproduction's gate): a box
  more than about 0.155 kg over the model then never rises at the model's squeeze.

The one-sided reading needs the force the pads really apply: on the commanded force (the
paper-literal wiring) the balance would read the MPC's own command back as a load and
ratchet it up, so with ``force_input = "commanded"`` the rule is the camera's whatever
``release_rule`` says (the native law does the same).

Either way the release comes when the camera has seen the box ``release_height`` above where
it first saw it (0 releases at once); from then on eq. 7 runs unchanged, from the z3 the
rule left (continuous: the box leaves the table when the pads carry its weight).
"""

from __future__ import annotations

import numpy as np

from controller.casadi_call import BufferedFunction
from controller.laws import step_function
from controller.observer import NESO, ESOParams
from controller.observer_rules import COMPONENT_RULES
from controller.pose_checks import check_pose
from controller.rules import check

from ..component import (
    NON_NEGATIVE,
    POSITIVE,
    UNIT_INTERVAL,
    Component,
    Variable,
    as_law_kwargs,
    law_parameters,
)
from .buffered_inputs import BufferedInputs

FORCE_INPUTS = ("measured", "commanded")
RELEASE_RULES = ("one_sided", "camera")
# Mass between each wrist F/T sensor and its pad, from the tool's own model (sensor 0.30 kg,
# pad base 0.10 kg, pad slides 0.09 kg: 0.49 kg per arm), both arms.
TOOL_MASS = 0.98


class ObserverComponent(BufferedInputs, Component):
    """Measured box pose and the pads' force in; f_e, position, velocity estimates out."""

    kind = "observer"

    period_parameter = "period"  # ESOParams.period, eq. 7's h

    variables = (
        Variable("box_pose", "input", 7, "m|1", "measured box position and quaternion",
                 start=(0, 0, 0, 1, 0, 0, 0)),
        Variable("f_applied", "input", 3, "N",
                 "force the pads apply to the box, {b}: measured (F/T) or commanded (MPC)",
                 start=(0.0, 0.0, 0.28 * 9.81)),
        Variable("f_e", "output", 3, "N", "estimated external force, {b}"),
        Variable("f_e_world", "output", 3, "N", "estimated external force, world"),
        Variable("x_est", "output", 6, "m|m/s", "position (world) and velocity estimate"),
        Variable("released", "output", 1, "1", "1 once the estimate is released (lift-off)"),
        Variable("force_input", "parameter", 1, "1",
                 "'measured' (wrist F/T) or 'commanded' (the MPC's force, paper-literal)",
                 start="measured", type="string"),
        Variable("tool_mass", "parameter", 1, "kg",
                 "mass between the F/T sensors and the pads, both arms (measured input)",
                 start=TOOL_MASS, bounds=NON_NEGATIVE),
        Variable("release_rule", "parameter", 1, "1",
                 "before the release: 'one_sided' (the load the pads lack, read off the "
                 "measured force; never the table's support) or 'camera' (nothing)",
                 start="one_sided", type="string"),
        Variable("release_height", "parameter", 1, "m",
                 "rise of the box above its first camera position that releases the estimate",
                 start=0.005, bounds=NON_NEGATIVE),
    ) + law_parameters(ESOParams, {
        "beta": ("1", "observer gains beta_1..3 of eq. 7 (Table I)", POSITIVE),
        "alpha": ("1", "exponents alpha_1, alpha_2 of the fal functions (eq. 7)",
                  UNIT_INTERVAL),
        "delta": ("m", "linear zone width delta of the fal functions (eq. 7)", POSITIVE),
        "mass": ("kg", "model mass m of the box", POSITIVE),
        "period": ("s", "update period h", POSITIVE),
    })

    def initialize(self) -> None:
        p = as_law_kwargs(self.parameters)
        self.force_input = str(p.pop("force_input", self.param("force_input")))
        if self.force_input not in FORCE_INPUTS:
            raise ValueError(f"observer force_input must be one of {FORCE_INPUTS}, "
                             f"got {self.force_input!r}")
        rule = str(p.pop("release_rule", self.param("release_rule")))
        if rule not in RELEASE_RULES:
            raise ValueError(f"observer release_rule must be one of {RELEASE_RULES}, "
                             f"got {rule!r}")
        tool = float(p.pop("tool_mass", self.param("tool_mass")))
        release_height = float(p.pop("release_height", self.param("release_height")))
        check(COMPONENT_RULES, {"tool_mass": tool, "release_height": release_height})
        self.p = ESOParams(**p)
        observed = self.p.mass + (tool if self.force_input == "measured" else 0.0)
        self._observed = ESOParams(**{**p, "mass": observed})
        # One compiled function does the whole step (controller.observer_step); the
        # parameters sit in its input buffers, the law's memory in z / released / z_first.
        f = self._f = BufferedFunction(step_function("observer_step"))
        for name, value in (("beta", self.p.beta), ("alpha", self.p.alpha),
                            ("delta", self.p.delta), ("mass", observed),
                            ("box_mass", self.p.mass), ("release_height", release_height),
                            ("one_sided", float(rule == "one_sided"
                                                and self.force_input == "measured")),
                            ("period", self.p.period)):
            f.input(name)[...] = value
        self._z, self._pose = f.input("z"), f.input("box_pose")
        self.bind_inputs({"box_pose": self._pose, "f_applied": f.input("f_applied")})
        self._released, self._z_first = f.input("released"), f.input("z_first")
        self._r = {n: f.output(n) for n in ("z_next", "released_next", "f_e", "f_e_world",
                                             "x_est", "pose_ok", "force_ok")}
        self._started = False
        self._h, self._n = None, 1
        self._out = {"f_e": np.zeros(3), "f_e_world": np.zeros(3), "x_est": np.zeros(6),
                     "released": np.zeros(1)}

    @property
    def neso(self) -> NESO:
        """The law's state as a :class:`controller.observer.NESO` (a snapshot)."""
        n = NESO(self._observed)
        n.set_state(self.law_state()["neso"])
        return n

    def do_step(self, t: float, h: float) -> None:
        if h != self._h:
            self._n, self._h = self.substeps(h), h
        self.sync_inputs()
        if not self._started:  # the first camera position starts z1 and the release rule
            pose = check_pose("observer", self._pose)
            self._z[...] = 0.0
            self._z[0] = pose[:3]
            self._z_first[0] = pose[2]
            self._started = True
        r, f = self._r, self._f
        for k in range(self._n):  # h / period updates of eq. 7 with the inputs held
            f.evaluate()
            if k == 0 and not (r["pose_ok"][0] and r["force_ok"][0]):
                check_pose("observer", self._pose)
                raise ValueError("observer: applied force must be 3 finite values")
            self._z[...] = r["z_next"]
            self._released[0] = r["released_next"][0]
        self._out = {"f_e": r["f_e"].copy(), "f_e_world": r["f_e_world"].copy(),
                     "x_est": r["x_est"].copy(), "released": r["released_next"].copy()}

    def get_outputs(self) -> dict:
        return self._out

    def law_state(self) -> dict:
        return {"neso": {"z": self._z.copy(), "initialized": self._started},
                "z_first": float(self._z_first[0]) if self._started else None,
                "released": bool(self._released[0])}

    def set_law_state(self, state: dict) -> None:
        z = np.array(state["neso"]["z"], dtype=float)
        if z.shape != (3, 3):
            raise ValueError(f"observer state: z must have shape (3, 3), got {z.shape}")
        self._z[...] = z
        self._started = state["z_first"] is not None
        self._z_first[0] = state["z_first"] if self._started else 0.0
        self._released[0] = float(bool(state["released"]))
