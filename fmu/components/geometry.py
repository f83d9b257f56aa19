"""Grasp geometry from the controller's own arm model: sensor and pad frames in the world."""

from __future__ import annotations

import numpy as np

from controller.kinematics import gen3_urdf_path, load_chain

from .observer import _quat_to_R

DEFAULT_BASES = {"l": (0.0, 0.40, 0.10), "r": (0.0, -0.40, 0.10)}
PAD_OFFSET = 0.0775  # m, flange face to the pad's contact face along the flange z axis


def pose(box_pose) -> np.ndarray:
    """4x4 pose from a (position, quaternion w-x-y-z) 7-vector."""
    T = np.eye(4)
    T[:3, :3] = _quat_to_R(box_pose[3:])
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
