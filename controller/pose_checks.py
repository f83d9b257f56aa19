"""The rule of a box pose, written once: 3 finite positions and a unit quaternion.

A pose (x, y, z, w, qx, qy, qz) is valid when every entry is finite
(controller.finite.entries_finite_sx: a huge finite position passes) and
| ||q|| - 1 | <= :data:`UNIT_TOLERANCE`. The components refuse an invalid pose with
:func:`check_pose`'s message (the native FMUs with the same words, :data:`POSE_MESSAGE`);
the compiled step functions carry :func:`pose_ok_sx` so that the check costs nothing per
step. :func:`inputs_refused_sx` is the pose rule with the stricter finiteness of the QP data
(each input's square finite), for the functions that build a QP from the pose.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from .finite import entries_finite_sx, squares_finite_sx

#: largest | ||q|| - 1 | of a quaternion that counts as a unit one
UNIT_TOLERANCE = 1e-6
#: what a component says of a box pose that is none (after its name and a colon)
POSE_MESSAGE = "input box_pose must be a position and a unit quaternion (w, x, y, z)"


def check_pose(owner: str, box_pose) -> np.ndarray:
    """``box_pose`` as an array if it is a pose (7 finite values, | ||q|| - 1 | <= 1e-6),
    else a ValueError that says so (not a misleading error further on)."""
    v = np.asarray(box_pose, dtype=float)
    if (v.shape != (7,) or not np.all(np.isfinite(v))
            or abs(np.linalg.norm(v[3:]) - 1) > UNIT_TOLERANCE):
        raise ValueError(f"{owner}: {POSE_MESSAGE}, got {v.tolist()}")
    return v


def unit_quaternion_sx(q):
    """1 when | sqrt(q . q) - 1 | <= 1e-6, else 0 (casadi, SX or MX)."""
    return ca.fabs(ca.sqrt(ca.sumsqr(q)) - 1) <= UNIT_TOLERANCE


def pose_ok_sx(box_pose):
    """1 when ``box_pose`` is a pose (:func:`check_pose`'s rule), else 0 (casadi)."""
    return ca.logic_and(entries_finite_sx(box_pose), unit_quaternion_sx(box_pose[3:]))


def inputs_refused_sx(box_pose, others):
    """1 when the square of ``box_pose`` or of one of ``others`` is not finite
    (controller.finite.squares_finite_sx) or its quaternion is not a unit one, else 0."""
    finite = squares_finite_sx(box_pose, *others)
    return 1 - ca.logic_and(finite, unit_quaternion_sx(box_pose[3:]))
