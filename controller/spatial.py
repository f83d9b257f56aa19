"""Small spatial-algebra helpers shared by the laws: skew matrices, rotations, wrench maps."""

from __future__ import annotations

import casadi as ca
import numpy as np


def skew(v) -> np.ndarray:
    """Skew-symmetric matrix S(v) with S(v) @ w == cross(v, w) (transport paper, eq. 1)."""
    x, y, z = v
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def rot_axis(axis, angle: float) -> np.ndarray:
    """Rotation matrix about a unit axis by ``angle`` (Rodrigues' formula)."""
    a = np.asarray(axis, dtype=float)
    a = a / np.linalg.norm(a)
    K = skew(a)
    return np.eye(3) + np.sin(angle) * K + (1.0 - np.cos(angle)) * (K @ K)


def rpy_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """URDF roll-pitch-yaw rotation, R = Rz(yaw) Ry(pitch) Rx(roll)."""
    return rot_axis((0, 0, 1), yaw) @ rot_axis((0, 1, 0), pitch) @ rot_axis((1, 0, 0), roll)


def quat_to_matrix(q) -> np.ndarray:
    """Rotation matrix of a (w, x, y, z) quaternion (normalised first)."""
    w, x, y, z = np.asarray(q, float) / np.linalg.norm(q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def homogeneous(R, p) -> np.ndarray:
    """4x4 homogeneous transform from a rotation and a translation."""
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = p
    return T


def wrench_transform(R_ab, p_ab) -> np.ndarray:
    """6x6 map of a wrench (force, moment about the origin) from frame b to frame a.

    ``R_ab`` rotates b-coordinates into a; ``p_ab`` is b's origin in a. This is the block
    matrix [[R, 0], [S(p) R, R]] of the estimation paper's eq. 1 and of the transport paper's
    gravity-wrench map.
    """
    R_ab = np.asarray(R_ab, dtype=float)
    X = np.zeros((6, 6))
    X[:3, :3] = R_ab
    X[3:, 3:] = R_ab
    X[3:, :3] = skew(p_ab) @ R_ab
    return X


def twist_transform(R_ab, p_ab) -> np.ndarray:
    """6x6 map of a twist (velocity of the origin, angular velocity) from frame b to frame a.

    Same conventions as :func:`wrench_transform`; the two are dual: w_a . t_a == w_b . t_b.
    """
    R_ab = np.asarray(R_ab, dtype=float)
    X = np.zeros((6, 6))
    X[:3, :3] = R_ab
    X[3:, 3:] = R_ab
    X[:3, 3:] = skew(p_ab) @ R_ab
    return X


def quat_to_matrix_sx(q):
    """Rotation matrix of a (w, x, y, z) quaternion, normalised first, as casadi SX (the
    same expression as :func:`quat_to_matrix`)."""
    n = ca.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    w, x, y, z = q[0] / n, q[1] / n, q[2] / n, q[3] / n
    return ca.vertcat(
        ca.horzcat(1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)),
        ca.horzcat(2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)),
        ca.horzcat(2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)))
