"""The reference component's trajectory as casadi Functions, its parameters as inputs.

The same path as controller.reference (a lift ramp from ``lift_start`` to ``t0``, then the
transport ramp from ``t0``; each a clamped per-axis trapezoid, or velocity steps when
``accel`` = 0) with every parameter an input, so one compiled library serves any values and
a native FMU can set them. The lift's speed is the one that ends it at t0 (see
fmu/components/reference.py): v = (a T - sqrt(a^2 T^2 - 4 a D)) / 2, or D / T when a = 0.

``reference_sample``:  (t, start, end, speed, t0, accel, lift, lift_start) -> (p_ref, v_ref)
``reference_preview``: (t, ts, start, end, speed, t0, accel, lift, lift_start)
                       -> preview (6 (N+1): [p, v] at t, t + ts, .., t + N ts)
"""

from __future__ import annotations

import casadi as ca

from .casadi_call import dense_function

PARAM_NAMES = ("start", "end", "speed", "t0", "accel", "lift", "lift_start")
_SIZES = {"start": 3, "end": 3, "speed": 3, "t0": 1, "accel": 1, "lift": 1, "lift_start": 1}


def ramp_sx(t, start, end, speed, t0, a):
    """Displacement from ``start`` and velocity of the clamped ramp at t (controller.reference
    module docstring: p_d(t), v_d(t), or the trapezoid's s(tau) when a > 0)."""
    d = end - start
    sgn = ca.sign(d)
    moving = speed > 0
    D = ca.if_else(moving, ca.fabs(d), 0)
    full = D >= speed * speed / a
    ta = ca.if_else(full, speed / a, ca.sqrt(D / a))
    vp = ca.if_else(full, speed, a * ta)
    T_steps = ca.if_else(moving, ca.fabs(d) / speed, 0)
    T_trap = ca.if_else(moving, ca.if_else(full, D / speed + speed / a,
                                            2.0 * ca.sqrt(D / a)), 0)
    T = ca.if_else(a == 0, T_steps, T_trap)
    dt = t - t0
    tau = ca.fmin(ca.fmax(dt, 0), T)
    # a = 0: velocity steps
    p0 = sgn * speed * tau
    v0 = ca.if_else(ca.logic_and(dt >= 0, dt < T), sgn * speed, 0)
    # a > 0: trapezoid
    rest = T - tau
    s = ca.if_else(tau < ta, 0.5 * a * tau * tau,
                   ca.if_else(rest > ta, 0.5 * a * ta * ta + vp * (tau - ta),
                              D - 0.5 * a * rest * rest))
    v = ca.if_else(tau < ta, a * tau, ca.if_else(rest > ta, vp, a * rest))
    return ca.if_else(a == 0, p0, sgn * s), ca.if_else(a == 0, v0, sgn * v)


def lift_speed_sx(distance, duration, a):
    """Cruise speed of a trapezoid covering ``distance`` in ``duration`` (module docstring)."""
    trap = (a * duration - ca.sqrt(ca.fmax((a * duration) ** 2 - 4.0 * a * distance, 0))) / 2
    steps = ca.if_else(duration > 0, distance / duration, 0)
    return ca.if_else(distance == 0, 0, ca.if_else(a == 0, steps, trap))


def path_sx(t, prm):
    """Reference position and velocity (3 each) at t: start + lift ramp + transport ramp."""
    start, end = prm["start"], prm["end"]
    lift = prm["lift"]
    zero = ca.DM.zeros(3)
    up = ca.vertcat(0, 0, lift)
    v_lift = lift_speed_sx(ca.fabs(lift), prm["t0"] - prm["lift_start"], prm["accel"])
    dp_l, v_l = ramp_sx(t, zero, up, ca.vertcat(0, 0, v_lift), prm["lift_start"], prm["accel"])
    dp_t, v_t = ramp_sx(t, start, end, prm["speed"], prm["t0"], prm["accel"])
    return start + dp_l + dp_t, v_l + v_t


def _params():
    return {n: ca.SX.sym(n, _SIZES[n]) for n in PARAM_NAMES}


def reference_sample_function() -> ca.Function:
    """(t, parameters) -> (p_ref, v_ref): the reference at one time."""
    t, prm = ca.SX.sym("t"), _params()
    p, v = path_sx(t, prm)
    return dense_function("reference_sample", [t, *prm.values()], [p, v],
                       ["t", *PARAM_NAMES], ["p_ref", "v_ref"])


def reference_preview_function(horizon: int) -> ca.Function:
    """(t, ts, parameters) -> preview: [p, v] at t + k ts, k = 0..N, stacked (one loop over
    reference_sample in the generated code)."""
    sample = reference_sample_function()
    t, ts = ca.MX.sym("t"), ca.MX.sym("ts")
    prm = [ca.MX.sym(n, _SIZES[n]) for n in PARAM_NAMES]
    times = (t + ts * ca.DM(list(range(horizon + 1)))).T
    p, v = sample.map(horizon + 1)(times, *prm)
    return dense_function("reference_preview", [t, ts, *prm],
                          [ca.reshape(ca.vertcat(p, v), -1, 1)], ["t", "ts", *PARAM_NAMES],
                          ["preview"])
