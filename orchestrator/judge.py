"""What judges a run from the plant's ground truth (never an input to a law): an observer of
the master.

From the reference's t0 (when the transport starts) until the drop or the end: tracking
error, slip, friction reserve (per tick) and the observer's error against the true external
force (at the recorded samples), where the true one is the applied force events plus (box
mass + added masses - the observer's model mass) g, world frame. The components are found
by their role (the plant, the reference, the observer: :meth:`RunPlan.with_role`), and every
constant is a component's own parameter (as it was set up, else the built-in law's declared
default), never a copy of one.
"""

from __future__ import annotations

import math

import numpy as np

from fmu.components import BUILTIN
from fmu.system.observer import Observer
from fmu.system.ticks import nearest_tick

from .plan import RunPlan

#: the Kinova Gen3's continuous joint torque limits (N m): four large actuators, then three
#: small ones (from Kinova's Gen3 user guide)
GEN3_TORQUE_LIMITS = (39.0, 39.0, 39.0, 39.0, 9.0, 9.0, 9.0)


def can_judge(plan: RunPlan) -> bool:
    """A run is judged when it has a plant and a reference."""
    return plan.plant is not None and plan.with_role("reference") is not None


def _param(comp, role: str, name: str):
    """A component's parameter as it was set up, else the declared default of the built-in
    law of its role."""
    try:
        return comp.param(name)
    except (KeyError, ValueError):
        declared = {v.name: v for v in BUILTIN[role].variables}
        return np.asarray(declared[name].start_value(), float).reshape(-1)[0]


class Judge(Observer):
    """The run's figures (module docstring), gathered tick by tick."""

    def __init__(self, plan: RunPlan, master):
        self.m = master
        self.plant_name = plan.plant.name
        self.ref_name = plan.with_role("reference").name
        ref = master.slots[self.ref_name].component
        self.t0_tick = nearest_tick(float(ref.param("t0")), master.h0)
        self.sample_every = plan.record_every
        plant = master.slots[self.plant_name].component
        self.outputs = {v.name for v in plant.of("output")}
        self.has_reserve = "friction_reserve_l" in self.outputs
        obs = plan.with_role("observer")
        self.observer = obs.name if obs is not None else None
        if self.observer:
            g = float(_param(plant, "plant", "gravity"))
            model = float(_param(master.slots[self.observer].component, "observer", "mass"))
            try:
                box = float(plant.param("box_mass"))
            except (KeyError, ValueError):  # a plant that does not say: the model's mass
                box = model
            self.mass_offset = box - model
            self.gvec = np.array([0.0, 0.0, -g])
        self._sums()
        # lift-off: the box's true height half the reference's lift above its first one
        self.lift = 0.5 * float(_param(ref, "reference", "lift"))
        self.has_squeeze = "squeeze_l" in self.outputs
        self.has_torque = "joint_torque_l" in self.outputs

    def _sums(self) -> None:
        self.sq_err = 0.0
        self.n = 0
        self.max_slip = 0.0
        self.max_cone = 0.0
        self.min_reserve, self.min_reserve_at = math.inf, None
        self.dist_sq, self.dist_n, self.true_sq = 0.0, 0, 0.0
        self.dropped_at = None
        self.z_start, self.liftoff_at, self.liftoff_slip = None, None, 0.0
        self.squeeze_sum, self.squeeze_n = 0.0, 0
        self.torque_max = {s: np.zeros(7) for s in ("l", "r")}

    def tick_done(self, master) -> None:
        n = master.tick
        self.tick(n)
        if n % self.sample_every == 0:
            self.sample(n)

    def tick(self, n: int) -> None:
        """The per-tick extremes and sums, read from the plant's and the reference's outputs
        (scalars as Python floats, in the order of the sums they enter)."""
        if self.dropped_at is not None:
            return
        m = self.m
        plant = m.outputs(self.plant_name)
        if plant["dropped"][0] != 0:
            self.dropped_at = round(n * m.h0, 9)
            return
        # Slip and the cone are judged over the whole held time; tracking and the reserve
        # from t0 on (before it the box is still being squeezed and lifted).
        self.max_slip = max(self.max_slip, plant["slip_l"].item(), plant["slip_r"].item())
        self.max_cone = max(self.max_cone, -plant["cone_margin_l"].item(),
                            -plant["cone_margin_r"].item())
        if self.liftoff_at is None:
            self._liftoff(plant["box_pos"][2].item(), n)
        if self.has_torque:
            for s in ("l", "r"):
                np.maximum(self.torque_max[s], np.abs(plant[f"joint_torque_{s}"]),
                           out=self.torque_max[s])
        if n >= self.t0_tick:
            self._held(plant, n)

    def _liftoff(self, z: float, n: int) -> None:
        if self.z_start is None:
            self.z_start = z
        self.liftoff_slip = self.max_slip
        if z - self.z_start >= self.lift > 0:
            self.liftoff_at = round(n * self.m.h0, 9)

    def _held(self, plant: dict, n: int) -> None:
        """The sums over the transport (from t0 on)."""
        if self.has_squeeze:
            self.squeeze_sum += 0.5 * (plant["squeeze_l"].item() + plant["squeeze_r"].item())
            self.squeeze_n += 1
        p0, p1, p2 = plant["box_pos"].tolist()
        r0, r1, r2 = self.m.outputs(self.ref_name)["p_ref"].tolist()
        d0, d1, d2 = p0 - r0, p1 - r1, p2 - r2
        self.sq_err += d0 * d0 + d1 * d1 + d2 * d2
        self.n += 1
        if self.has_reserve:
            for key in ("friction_reserve_l", "friction_reserve_r"):
                r = plant[key].item()
                if r < self.min_reserve:
                    self.min_reserve, self.min_reserve_at = r, round(n * self.m.h0, 9)

    def sample(self, n: int) -> None:
        """At a recorded sample: the disturbance estimate against the truth."""
        if not self.observer or self.dropped_at is not None or n < self.t0_tick:
            return
        m = self.m
        true = m.visible(self.plant_name, "external_force") + (
            self.mass_offset + float(m.visible(self.plant_name, "added_mass")[0])) * self.gvec
        err = m.visible(self.observer, "f_e_world") - true
        self.dist_sq += float(err @ err)
        self.true_sq += float(true @ true)
        self.dist_n += 1

    def figures(self) -> dict:
        n, dn = self.n, self.dist_n
        obs = self.observer is not None and dn
        return {"dropped_at": self.dropped_at, "max_slip": self.max_slip,
                "max_cone": self.max_cone,
                "rms_tracking_mm": math.sqrt(self.sq_err / n) * 1e3 if n else None,
                "min_reserve": self.min_reserve if math.isfinite(self.min_reserve) else None,
                "min_reserve_at": self.min_reserve_at,
                "rms_dist": math.sqrt(self.dist_sq / dn) if obs else None,
                "rms_true": math.sqrt(self.true_sq / dn) if obs else None,
                "liftoff_at": self.liftoff_at,
                "liftoff_slip": self.liftoff_slip if self.liftoff_at is not None else None,
                "mean_squeeze": (self.squeeze_sum / self.squeeze_n if self.squeeze_n
                                 else None),
                "joint_torques": joint_torque_report(self.torque_max) if self.has_torque
                else None}


def joint_torque_report(torque_max: dict) -> dict:
    """The largest |tau| per joint of each arm against the Gen3's limits, and the joint
    nearest its limit (the one a real arm would meet first)."""
    lim = np.asarray(GEN3_TORQUE_LIMITS)
    ratio = {s: torque_max[s] / lim for s in torque_max}
    side, j = max(((s, int(np.argmax(r))) for s, r in ratio.items()),
                  key=lambda sj: ratio[sj[0]][sj[1]])
    return {"max_nm": {("left" if s == "l" else "right"): [round(float(x), 4) for x in v]
                       for s, v in torque_max.items()},
            "limit_nm": list(GEN3_TORQUE_LIMITS),
            "nearest": {"arm": "left" if side == "l" else "right", "joint": j + 1,
                        "torque_nm": round(float(torque_max[side][j]), 4),
                        "fraction_of_limit": round(float(ratio[side][j]), 4)}}
