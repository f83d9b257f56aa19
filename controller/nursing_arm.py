"""The controller's model of the nursing-care arms of the estimation paper (its Tables 1-2):
forward kinematics of the frames the estimation needs (sensor S, flexion axis H, elbow E)
from the joint encoders, and the posture's contact geometry.

The model follows the reading of the tables that the plant documents (plant_dart/nursing.py):
link vectors along z; O-A elevates the arm about the lateral axis, A-B turns it forward at
the shoulder, B-D and S-E roll, D-S is the sensor mount, E-H flexes the elbow. It is the
controller's own copy, so that it can differ from the plant (``radius``, ``link_lengths``):
the paper traces its experimental error to exactly such a model error.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .spatial import homogeneous, rot_axis

LINKS = ("A", "B", "D", "S", "E", "H")
# Table 1 (lengths, m): O->A, A->B, B->D, D->S, S->E, E->H.
TABLE1_LENGTHS = (0.2, 0.1, 0.1, 0.11, 0.045, 0.07)


def _hom(R=None, p=(0.0, 0.0, 0.0)) -> np.ndarray:
    return homogeneous(np.eye(3) if R is None else R, p)


@dataclass
class NursingArmModel:
    """Geometry the estimator assumes for both arms (defaults: the paper's Tables 1-2)."""

    link_lengths: tuple = TABLE1_LENGTHS
    elbow_extension: float = 0.0  # m added to S->E (the plant's posture (2) uses 0.06)
    torso_height: float = 1.0  # m, height of O
    radius: float = 0.05  # m, the arm's cylinder radius r
    object_radius: float = 0.0825  # m, the held cylinder's R
    lengths_override: dict = field(default_factory=dict)  # per arm: 6 lengths
    joint_offsets: tuple = (0.0, 0.0, 0.0, 0.0, 0.0)  # rad added to the encoders' angles

    def lengths(self, arm: str) -> list[float]:
        L = list(self.lengths_override.get(arm, self.link_lengths))
        L[4] += self.elbow_extension
        return L

    def frames(self, arm: str, q) -> dict[str, np.ndarray]:
        """4x4 world poses of the link frames A..H for the 5 joint angles q (rad) of one arm,
        O-A, A-B, B-D, S-E, E-H."""
        q = np.asarray(q, float)
        if q.shape != (5,) or not np.all(np.isfinite(q)):
            raise ValueError(f"nursing arm model: q_{arm} must be 5 finite joint angles")
        q = q + np.asarray(self.joint_offsets, float)
        side = 1.0 if arm == "left" else -1.0
        L = self.lengths(arm)
        R0 = np.column_stack([(0, 0, -1), (-side, 0, 0), (0, side, 0)]).astype(float)
        axes = [(0, 0, -side), (0, -side, 0), (0, 0, 1), None, (0, 0, 1), (1, 0, 0)]
        T = _hom(R0, (0.0, 0.0, self.torso_height))
        out, k = {}, 0
        for i, name in enumerate(LINKS):
            if axes[i] is None:
                T = T @ _hom(p=(0, 0, L[i]))
            elif i == 1:  # the shoulder's turn acts at A, B lies along the turned arm
                T = T @ _hom(rot_axis(axes[i], q[k])) @ _hom(p=(0, 0, L[i]))
                k += 1
            else:
                T = T @ _hom(p=(0, 0, L[i])) @ _hom(rot_axis(axes[i], q[k]))
                k += 1
            out[name] = T
        return out


def cradle_geometry(frames: dict, radius: float, axis=(0.0, 1.0, 0.0)):
    """Posture (2): for the upper-arm link (A) and the forearm (B), the direction of the
    contact force on the link and the line on its surface where an object lying along
    ``axis`` touches it (estimation paper, Fig. 4 and eq. 29-30): the force is normal to
    both axes, pointing down into the link; each line starts at the crook's corner (the
    flexion axis H, shifted by r towards the object) and runs away from it, back along the
    upper arm and out along the forearm, its direction scaled to unit length in the plane
    normal to ``axis`` (where eq. 30's two distances are equal). Returns
    {"A": (dir, (origin, direction)), "B": ...}.
    """
    y = np.asarray(axis, float)
    corner = frames["H"][:3, 3]
    out = {}
    for key, d in (("A", -frames["E"][:3, 2]), ("B", frames["H"][:3, 2])):
        n = np.cross(y, d)
        n = n / np.linalg.norm(n)
        if n[2] < 0:
            n = -n  # towards the object, up
        out[key] = (-n, (corner + radius * n, d / np.linalg.norm(d - (d @ y) * y)))
    return out
