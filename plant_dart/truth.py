"""The ground truth that judges a run, from what DART holds after a step: each pad's force on
the box, its normal force, cone margin and friction reserve, the joint torques.

Scalar Python on pose rows (:mod:`plant_dart.frames`). These values only judge a run (no law
reads them); they agree with a readable numpy version to round-off.
"""

from __future__ import annotations

import math

import numpy as np

#: a contact within this distance of a y face plane of the box is that face's pad's (m)
FACE_TOL = 2e-3


def pad_forces(contacts, box, half_y: float) -> tuple:
    """Force of each pad (left, right) on the box, world: the sum over the contacts on the
    box's y faces, each taken as pushing into the box.

    ``box``: the box's pose rows; ``half_y``: half its width along y. A contact on the face at
    +y (within FACE_TOL of its plane) is the left pad's, at -y the right pad's; contacts only
    push, whichever body DART lists first. (Telling the bodies apart by shape name costs ~12
    us per dartpy call.) An arm link touching a y face would be counted with the pad.
    """
    ax, ay, az = box[0][1], box[1][1], box[2][1]  # the box's y axis, world
    oa = box[0][3] * ax + box[1][3] * ay + box[2][3] * az  # the box origin along it
    lx = ly = lz = rx = ry = rz = 0.0
    for c in contacts:
        px, py, pz = c.point.tolist()
        yb = px * ax + py * ay + pz * az - oa
        if not abs(abs(yb) - half_y) < FACE_TOL:
            continue
        fx, fy, fz = c.force.tolist()
        # Into the box: the left pad (at +y) pushes it towards -y, the right one to +y.
        push = fx * ax + fy * ay + fz * az
        if yb > 0.0:
            k = 1.0 if push <= 0.0 else -1.0
            lx, ly, lz = lx + k * fx, ly + k * fy, lz + k * fz
        elif yb < 0.0:
            k = 1.0 if push >= 0.0 else -1.0
            rx, ry, rz = rx + k * fx, ry + k * fy, rz + k * fz
    return (lx, ly, lz), (rx, ry, rz)


def grip(f, pad, slip, mu: float, cone: bool) -> list:
    """One pad's truth from its force F on the box, its pose rows and the slip d (box in pad
    less at the start): [F (3), 1e3 |d_xy| (mm), cone margin mu N - |F_t|, friction reserve,
    N], N = max(F.n, 0); the reserve is mu N - max(|F_x|, |F_y|) under Dantzig's pyramid
    (``cone`` False), the cone margin under FBF's cone."""
    nx, ny, nz = pad[0][2], pad[1][2], pad[2][2]  # the pad's normal, world
    fn = f[0] * nx + f[1] * ny + f[2] * nz
    tx, ty, tz = f[0] - fn * nx, f[1] - fn * ny, f[2] - fn * nz
    normal = max(fn, 0.0)
    held = mu * normal
    margin = held - math.sqrt(tx * tx + ty * ty + tz * tz)
    if cone:
        return [*f, 1e3 * math.hypot(slip[0], slip[1]), margin, margin, normal]
    # Dantzig's boxed LCP: |F_t| <= mu N along each pad axis
    fx = f[0] * pad[0][0] + f[1] * pad[1][0] + f[2] * pad[2][0]
    fy = f[0] * pad[0][1] + f[1] * pad[1][1] + f[2] * pad[2][1]
    return [*f, 1e3 * math.hypot(slip[0], slip[1]), margin, held - max(abs(fx), abs(fy)),
            normal]


def joint_torques(arm) -> np.ndarray:
    """The arm joints' torques a torque-driven arm would need in this state,
    tau = g(q) + C(q, qdot) - tau_c (tau_c: the contacts' and the pad joints' constraint
    forces in joint space, i.e. J' F), quasi-static (M qddot left out: the velocity commands
    step at 1 kHz, a real arm's inner loop smooths them). DART's velocity-driven joints need
    no torque, so this is what the run asks of a real arm."""
    return (arm.getCoriolisAndGravityForces() - arm.getConstraintForces())[:7]
