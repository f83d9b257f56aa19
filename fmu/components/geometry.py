"""Grasp geometry from the controller's own arm model: sensor and pad frames in the world."""

from __future__ import annotations

import casadi as ca
import numpy as np

from controller.contact_qp import Grasp, grasp_from_pads, sensor_wrench
from controller.kinematics import gen3_urdf_path, load_chain
from controller.spatial import quat_to_matrix

DEFAULT_BASES = {"l": (0.0, 0.40, 0.10), "r": (0.0, -0.40, 0.10)}
PAD_OFFSET = 0.0775  # m, flange face to the pad's contact face along the flange z axis


def check_pose(owner: str, box_pose) -> np.ndarray:
    """``box_pose`` if it is a pose: 3 finite positions and a unit quaternion (w, x, y, z),
    to 1e-6; otherwise a ValueError that says so (not a misleading error further on)."""
    v = np.asarray(box_pose, dtype=float)
    if v.shape != (7,) or not np.all(np.isfinite(v)) or abs(np.linalg.norm(v[3:]) - 1) > 1e-6:
        raise ValueError(f"{owner}: input box_pose must be a position and a unit quaternion "
                         f"(w, x, y, z), got {v.tolist()}")
    return v


def pose(box_pose) -> np.ndarray:
    """4x4 pose from a (position, quaternion w-x-y-z) 7-vector."""
    T = np.eye(4)
    T[:3, :3] = quat_to_matrix(box_pose[3:])
    T[:3, 3] = box_pose[:3]
    return T


class ArmModels:
    """Both arms' kinematics (the controller's URDF) placed at their base positions."""

    def __init__(self, bases: dict | None = None, pad_offset: float = PAD_OFFSET):
        self.chain = load_chain(gen3_urdf_path(), "base_link", "end_effector_link")
        self.kin = {s: self.chain.fast() for s in ("l", "r")}
        bases = bases or DEFAULT_BASES
        self.base = {}
        for s in ("l", "r"):
            T = np.eye(4)
            T[:3, 3] = bases[s]
            self.base[s] = T
        self.pad_offset = pad_offset

    def sensor(self, side: str, q) -> np.ndarray:
        """4x4 world pose of the F/T sensor frame (the tool flange)."""
        T, _ = self.kin[side].evaluate(q)
        return self.base[side] @ T

    def pad(self, T_sensor: np.ndarray) -> np.ndarray:
        """4x4 world pose of the pad's contact face (z into the object)."""
        T = T_sensor.copy()
        T[:3, 3] = T_sensor[:3, 3] + self.pad_offset * T_sensor[:3, 2]
        return T


def grasp_in_box(arms: ArmModels, box_pose, q_l, q_r, pad_size) -> tuple[Grasp, dict]:
    """The grasp (pad corners, normals) in the box frame from the measured box pose and the
    joint positions, and each sensor's pose in the box frame."""
    T_bw = np.linalg.inv(pose(box_pose))
    sensors, pads = {}, []
    for s, q in (("l", q_l), ("r", q_r)):
        Ts = arms.sensor(s, q)
        sensors[s] = T_bw @ Ts
        Tp = T_bw @ arms.pad(Ts)
        pads.append((Tp[:3, 3], Tp[:3, :3]))
    return grasp_from_pads(pads, pad_size), sensors


def desired_readings(grasp: Grasp, forces, sensors: dict) -> dict:
    """Desired F/T readings of both arms from the contact forces (eq. 21, reading sign)."""
    out = {}
    for k, s in enumerate(("l", "r")):
        T_bs = sensors[s]
        R_sb = T_bs[:3, :3].T
        pts = (grasp.points[4 * k:4 * k + 4] - T_bs[:3, 3]) @ R_sb.T
        out[f"wrench_des_{s}"] = -sensor_wrench(forces[4 * k:4 * k + 4], pts, R_sb)
    return out


def quat_matrix_sx(q) -> ca.SX:
    """R of a (w, x, y, z) quaternion, normalised first, as a casadi expression (the formula
    of controller.spatial.quat_to_matrix)."""
    w, x, y, z = ca.vertsplit(q / ca.sqrt(ca.sumsqr(q)))
    return ca.blockcat([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def pose_checks_sx(box_pose, others) -> ca.SX:
    """1 when ``box_pose`` is not a finite position and unit quaternion (to 1e-6, as
    :func:`check_pose`) or an entry of ``others`` is not finite, else 0 (casadi)."""
    finite = ca.SX(1)
    for v in [box_pose, *others]:
        finite = ca.logic_and(finite, ca.dot(v, v) < ca.inf)  # false for inf and NaN
    unit = ca.fabs(ca.sqrt(ca.sumsqr(box_pose[3:])) - 1) <= 1e-6
    return 1 - ca.logic_and(finite, unit)
