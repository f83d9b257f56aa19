"""Maths on world poses given as rows of floats (``T[i][j]`` of a 4x4 pose, read once from
DART per step): scalar Python, as numpy's call costs more than the work for 3-vectors."""

from __future__ import annotations

import math


def quat_wxyz(R) -> list:
    """Unit quaternion (w, x, y, z) of a rotation matrix given as rows (Shepperd's method)."""
    r00, r11, r22 = R[0][0], R[1][1], R[2][2]
    t = r00 + r11 + r22
    if t > 0:
        s = math.sqrt(t + 1.0) * 2
        return [0.25 * s, (R[2][1] - R[1][2]) / s, (R[0][2] - R[2][0]) / s,
                (R[1][0] - R[0][1]) / s]
    i = 0 if r00 >= r11 and r00 >= r22 else (1 if r11 >= r22 else 2)  # first largest
    j, k = (i + 1) % 3, (i + 2) % 3
    s = math.sqrt(1.0 + R[i][i] - R[j][j] - R[k][k]) * 2
    q = [0.0] * 4
    q[0] = (R[k][j] - R[j][k]) / s
    q[i + 1] = 0.25 * s
    q[j + 1] = (R[j][i] + R[i][j]) / s
    q[k + 1] = (R[k][i] + R[i][k]) / s
    return q if q[0] >= 0 else [-x for x in q]


def in_frame(T, x) -> tuple:
    """A world point in a frame given by its pose rows T: R^T (x - o)."""
    v0, v1, v2 = x[0] - T[0][3], x[1] - T[1][3], x[2] - T[2][3]
    return (T[0][0] * v0 + T[1][0] * v1 + T[2][0] * v2,
            T[0][1] * v0 + T[1][1] * v1 + T[2][1] * v2,
            T[0][2] * v0 + T[1][2] * v1 + T[2][2] * v2)
