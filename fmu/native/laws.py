"""The native laws of the reference, the observer and the admittance (fmu.native.catalog).

Each step Function is the casadi Function the in-process component calls
(controller.laws.symbolic) composed with the component's Python glue, so the FMU is a
drop-in replacement: the component's own variables, the same parameters (the tunable ones
tunable), the same outputs. A step whose pose is no finite position and unit quaternion
(or, in a chain that feeds it, whose observer force is not finite) is refused by the law's
guards with the component's message (NativeLaw.guards); its states would be NaN too, which
the FMU refuses as well.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from controller.laws import symbolic
from controller.observer_rules import COMPONENT_RULES, LAW_RULES
from controller.pose_checks import POSE_MESSAGE
from controller.reference_casadi import PARAM_NAMES

from .spec import NativeLaw

_NAN = ca.DM(np.nan)
#: the components' words for a box pose that is no pose (controller.pose_checks.check_pose)
POSE_GUARD = (POSE_MESSAGE, "box_pose")


def _symbols(variables, names, kind=ca.SX) -> dict:
    """A dense column symbol per named variable (its size)."""
    size = {v.name: v.size for v in variables}
    return {n: kind.sym(n, size[n]) for n in names}


def _poison(ok, value):
    """``value`` when ok, else NaN (the FMU refuses a non-finite step)."""
    return value + ca.if_else(ok, 0, _NAN)


def _rules(name: str, prm: dict, rules: list[tuple]) -> dict:
    """The NativeLaw's check, check_messages and check_shows of the parameters ``prm`` from
    (expression, message) or (expression, message, the parameter the message shows)."""
    used = [n for n, s in prm.items() if any(ca.depends_on(r[0], s) for r in rules)]
    f = ca.Function(name, [prm[n] for n in used], [r[0] for r in rules], used,
                    [f"rule_{k}" for k in range(len(rules))])
    return {"check": f, "check_messages": tuple(r[1] for r in rules),
            "check_shows": tuple(r[2] if len(r) > 2 else "" for r in rules)}


def _all(expr):
    """1 when every entry of ``expr`` is nonzero (casadi)."""
    out = ca.SX(1)
    for k in range(expr.numel()):
        out = ca.logic_and(out, expr[k])
    return out


def observer_law() -> NativeLaw:
    """The observer (eq. 7 with the release gate); its first step starts z1 at the camera's
    first position and the release rule at its height, as ObserverComponent.do_step does."""
    from fmu.components.observer import FORCE_INPUTS, RELEASE_RULES, ObserverComponent

    variables = ObserverComponent.variables
    s = _symbols(variables, ("box_pose", "f_applied", "force_input", "tool_mass",
                             "release_rule", "release_height", "beta", "alpha", "delta",
                             "mass", "period"))
    z, started = ca.SX.sym("z", 3, 3), ca.SX.sym("started")
    released, z_first = ca.SX.sym("released"), ca.SX.sym("z_first")
    pose = s["box_pose"]
    first = ca.vertcat(pose[:3].T, ca.SX.zeros(2, 3))  # rows z1, z2, z3: z1 = y, rest 0
    z_in = ca.if_else(started, z, first)
    zf_in = ca.if_else(started, z_first, pose[2])
    # observed mass: the box plus the tools on the measured force (code 0), the box alone
    observed = s["mass"] + ca.if_else(s["force_input"] == 0, s["tool_mass"], 0)
    r = symbolic("observer_step")(
        z=z_in, box_pose=pose, f_applied=s["f_applied"], released=released, z_first=zf_in,
        beta=s["beta"], alpha=s["alpha"], delta=s["delta"], mass=observed,
        box_mass=s["mass"], release_height=s["release_height"],
        one_sided=ca.logic_and(s["release_rule"] == 0, s["force_input"] == 0),
        period=s["period"])
    ok = ca.logic_and(r["pose_ok"], r["force_ok"])
    names_in = ["z", "started", "released", "z_first", *s]
    outs = {"z_next": _poison(ok, r["z_next"]), "started_next": ca.SX(1),
            "released_next": r["released_next"], "z_first_next": zf_in,
            "f_e": r["f_e"], "f_e_world": r["f_e_world"], "x_est": r["x_est"],
            "released_out": r["released_next"],
            "guards": ca.vertcat(1 - r["pose_ok"], 1 - r["force_ok"])}
    step = ca.Function("observer_native", [z, started, released, z_first, *s.values()],
                       [ca.densify(ca.SX(v)) for v in outs.values()], names_in, list(outs))
    # the period the FMU checks itself (a finite positive period parameter)
    check = _rules("observer_check", s, [
        (_all(r.holds(s[r.name])), r.message, r.name) for r in (*LAW_RULES, *COMPONENT_RULES)
        if r.name != "period"])
    states = {"z": "z", "started": "started", "released": "released", "z_first": "z_first"}
    return NativeLaw(
        name="observer", step=step,
        roles={**{k: ("state", v) for k, v in states.items()},
               "box_pose": ("input", "box_pose"), "f_applied": ("input", "f_applied"),
               **{n: ("parameter", n) for n in names_in[6:]}},
        outputs={**{f"{k}_next": ("state", v) for k, v in states.items()},
                 "f_e": ("output", "f_e"), "f_e_world": ("output", "f_e_world"),
                 "x_est": ("output", "x_est"), "released_out": ("output", "released"),
                 "guards": ("guard", "guards")},
        guards=(POSE_GUARD, ("applied force must be 3 finite values", "")),
        period="period",
        initial_state={"z": (0.0,) * 9, "started": (0.0,), "released": (0.0,),
                       "z_first": (0.0,)},
        variables=variables, choices={"force_input": FORCE_INPUTS,
                                                    "release_rule": RELEASE_RULES},
        description="the NESO of the transport paper (eq. 7) with its release gate",
        **check)


def admittance_law() -> NativeLaw:
    """Both arms' admittance with inner velocity loop (eq. 21-25), the joint speed limits
    (times velocity_limit_scale) of the component's arm model and the arm bases from the
    placement parameters (fmu.components.placement)."""
    from fmu.components.admittance import _INPUTS, AdmittanceComponent
    from fmu.components.geometry import ArmModels
    from fmu.components.placement import NAMES as PLACEMENT
    from fmu.components.placement import base_positions_sx

    arms = ArmModels()
    variables = AdmittanceComponent.variables
    prm_names = ("M", "B", "K", "period", "damping_max", "manipulability_threshold",
                 "velocity_limit_scale", *PLACEMENT)
    s = _symbols(variables, _INPUTS + prm_names)
    state = ca.SX.sym("state", 24)
    args = {n: s[n] for n in _INPUTS + prm_names[:6]}
    base_l, base_r = base_positions_sx(s["base_offset"], s["base_x"], s["base_z"])
    r = symbolic("admittance_step")(
        state=state, **args,
        velocity_limits=s["velocity_limit_scale"] * ca.DM(arms.chain.velocity_limits),
        base_l=base_l, base_r=base_r, base_pitch=s["base_pitch"])
    outs = {"state_next": _poison(r["pose_ok"], r["state_next"]), "qd_l": r["qd_l"],
            "qd_r": r["qd_r"], "f_measured": r["f_measured"], "guards": 1 - r["pose_ok"]}
    step = ca.Function("admittance_native", [state, *s.values()], list(outs.values()),
                       ["state", *s], list(outs))
    M, B, K, dt = s["M"], s["B"], s["K"], s["period"]
    check = _rules("admittance_check", s, [
        (_all(ca.vertcat(M > 0, B >= 0, K >= 0)),
         "admittance M must be positive, B and K non-negative"),
        (_all(B * dt / M < 2), "admittance: B dt / M >= 2 makes the discrete loop unstable"),
        (s["velocity_limit_scale"] > 0, "admittance velocity_limit_scale must be positive",
         "velocity_limit_scale"),
        (s["base_offset"] > 0, "admittance base_offset must be positive", "base_offset")])
    return NativeLaw(
        name="admittance", step=step,
        roles={"state": ("state", "state"), **{n: ("input", n) for n in _INPUTS},
               **{n: ("parameter", n) for n in prm_names}},
        outputs={"state_next": ("state", "state"), "qd_l": ("output", "qd_l"),
                 "qd_r": ("output", "qd_r"), "f_measured": ("output", "f_measured"),
                 "guards": ("guard", "guards")},
        guards=(POSE_GUARD,),
        period="period", initial_state={"state": (0.0,) * 24}, variables=variables,
        description="both arms' admittance with inner velocity loop (eq. 21-25)",
        **check)


def reference_law() -> NativeLaw:
    """The reference path p(t), v(t) and its preview at t, t + ts, .., t + N ts (a function
    of the FMU's time, evaluated at t + h as ReferenceComponent.do_step does)."""
    from fmu.components.reference import ReferenceComponent

    variables = ReferenceComponent.variables
    s = _symbols(variables, (*PARAM_NAMES, "ts"), ca.MX)
    t = ca.MX.sym("t")
    prm = {n: s[n] for n in PARAM_NAMES}
    sample = symbolic("reference_sample")(t=t, **prm)
    preview = symbolic("reference_preview")(t=t, ts=s["ts"], **prm)["preview"]
    step = ca.Function("reference_native", [t, *s.values()],
                       [sample["p_ref"], sample["v_ref"], preview], ["t", *s],
                       ["p_ref", "v_ref", "preview"])
    c = _symbols(variables, (*PARAM_NAMES, "ts"))
    lift, t0, t1, a = c["lift"], c["t0"], c["lift_start"], c["accel"]
    span = a * (t0 - t1)
    check = _rules("reference_check", c, [
        (c["ts"] > 0, "reference ts must be positive", "ts"),
        (_all(c["speed"] >= 0), "reference speed must be non-negative per axis", "speed"),
        (t0 >= 0, "reference t0 must be a non-negative time", "t0"),
        (a >= 0, "reference accel must be >= 0", "accel"),
        (ca.logic_or(lift == 0, ca.logic_and(t1 >= 0, t1 < t0)),
         "reference: lift_start must be in [0, t0)", "lift_start"),
        (ca.logic_or(ca.logic_or(lift == 0, a == 0), span * span - 4 * a * ca.fabs(lift) >= 0),
         "reference: the lift needs a larger accel to end at t0", "accel")])
    return NativeLaw(
        name="reference", step=step,
        roles={"t": ("time", "time"), **{n: ("parameter", n) for n in s}},
        outputs={n: ("output", n) for n in ("p_ref", "v_ref", "preview")},
        period=None, default_step=ReferenceComponent.default_period, initial_state={},
        variables=variables, description="the desired box trajectory and the MPC's preview of it",
        **check)
