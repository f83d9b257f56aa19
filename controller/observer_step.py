"""The observer component's whole 1 kHz step as one casadi Function (transport paper, eq. 7).

``observer_step_function()`` maps (state, inputs, parameters) to (next state, outputs):

    R        = R(q)                       (the measured box quaternion, normalised)
    released = released_prev or (y_z - z_first >= release_height)     (the release gate)
    U        = (R f_applied + m_box g) / m                            (known acceleration)
    z+       = eq. 7 at period h; before the release the z3 row is held, or (one_sided)
               z3 = (z3_x, z3_y, min(-U_z, 0)): the box at rest on the table, eq. 6 with
               zero acceleration, of which only a downward force is the box's
               (fmu/components/observer.py derives the rule)
    f_e      = m R^T z3,  f_e_world = m z3,  x_est = [z1, R^T z2]

with m the observed mass (the box plus the tools when the force is measured, see
fmu/components/observer.py) and m_box the box's mass whose weight is the known gravity.
Every parameter is an input, so one compiled library serves any values (and a native FMU
can set them). ``pose_ok`` and ``force_ok`` are 1 when the pose is a pose
(controller.pose_checks) and the force finite; the caller raises on 0 and discards the step.

Inputs:  z (3x3: rows z1, z2, z3; a column per world axis), box_pose (7), f_applied (3),
         released (1), z_first (1), beta (3), alpha (2), delta, mass, box_mass,
         release_height, one_sided (1 or 0), period.
Outputs: z_next (3x3), released_next, f_e (3), f_e_world (3), x_est (6), pose_ok,
         force_ok.
"""

from __future__ import annotations

import casadi as ca

from .box_model import GRAVITY
from .casadi_call import dense_function
from .finite import entries_finite_sx
from .pose_checks import pose_ok_sx
from .spatial import quat_to_matrix_sx

IN_NAMES = ("z", "box_pose", "f_applied", "released", "z_first", "beta", "alpha", "delta",
            "mass", "box_mass", "release_height", "one_sided", "period")
OUT_NAMES = ("z_next", "released_next", "f_e", "f_e_world", "x_est", "pose_ok", "force_ok")


def fal_sx(e, alpha, delta):
    """Han's gain gamma(e, alpha, delta) of eq. 7 with symbolic alpha and delta."""
    lin = e / ca.fabs(delta) ** (1.0 - alpha)
    return ca.if_else(ca.fabs(e) <= delta, lin, ca.fabs(e) ** alpha * ca.sign(e))


def observer_step_function() -> ca.Function:
    """One step of the observer component: release gate, known force, eq. 7, outputs."""
    s = {n: ca.SX.sym(n, *shape) for n, shape in (
        ("z", (3, 3)), ("box_pose", (7, 1)), ("f_applied", (3, 1)), ("released", (1, 1)),
        ("z_first", (1, 1)), ("beta", (3, 1)), ("alpha", (2, 1)), ("delta", (1, 1)),
        ("mass", (1, 1)), ("box_mass", (1, 1)), ("release_height", (1, 1)),
        ("one_sided", (1, 1)), ("period", (1, 1)))}
    z, pose, f, h = s["z"], s["box_pose"], s["f_applied"], s["period"]
    beta, alpha, delta, m = s["beta"], s["alpha"], s["delta"], s["mass"]
    y = pose[:3]
    R = quat_to_matrix_sx(pose[3:])
    released = ca.logic_or(s["released"], y[2] - s["z_first"] >= s["release_height"])
    f_w = ca.mtimes(R, f) + s["box_mass"] * ca.DM(GRAVITY)
    u = f_w / m
    z1, z2, z3 = z[0, :].T, z[1, :].T, z[2, :].T
    e = z1 - y
    z1n = z1 + h * (z2 - beta[0] * e)
    z2n = z2 + h * (z3 + u - beta[1] * fal_sx(e, alpha[0], delta))
    z3_free = z3 + h * (-(beta[2] * fal_sx(e, alpha[1], delta)))
    # Before the release: x, y held; z from the box at rest (one_sided) or held.
    z3_table = ca.vertcat(z3[0], z3[1],
                          ca.if_else(s["one_sided"], ca.fmin(-u[2], 0.0), z3[2]))
    z3n = ca.if_else(released, z3_free, z3_table)
    z_next = ca.horzcat(z1n, z2n, z3n).T
    f_world = m * z3n
    pose_ok = pose_ok_sx(pose)
    outs = [z_next, released, ca.mtimes(R.T, f_world), f_world,
            ca.vertcat(z1n, ca.mtimes(R.T, z2n)), pose_ok, entries_finite_sx(f)]
    return dense_function("observer_step", [s[n] for n in IN_NAMES], outs, list(IN_NAMES),
                          list(OUT_NAMES))
