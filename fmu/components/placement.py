"""Where the two arms stand: the four numbers of a run's ``[scene]`` table, as component
parameters, and the base poses they mean.

Arm k (left +1, right -1) has its base frame at p_k = (base_x, k base_offset, base_z) in the
world, rotated by R_y(base_pitch) about the world y axis (plant_dart.scene.load_arm poses the
plant's arms the same way):

    T_wb,k = [R_y(base_pitch), p_k],   R_y(a) = [[cos a, 0, sin a], [0, 1, 0], [-sin a, 0, cos a]]

Every component with kinematics (and the plant) declares the four as parameters
(:func:`placement_variables`); the run configuration fills them from ``[scene]`` unless a
component's own parameters give them (orchestrator.config).
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np

from ..component import Variable

#: the placement parameters and their defaults (the plant's historical placement)
DEFAULTS = {"base_offset": 0.40, "base_x": 0.0, "base_z": 0.10, "base_pitch": 0.0}
NAMES = tuple(DEFAULTS)
_DOC = {"base_offset": ("m", "each arm base at (base_x, +-base_offset, base_z)"),
        "base_x": ("m", "arm bases' x"),
        "base_z": ("m", "arm bases' z"),
        "base_pitch": ("rad", "rotation of both bases about the world y axis")}
SIDES = {"l": 1.0, "r": -1.0}


def placement_variables() -> tuple[Variable, ...]:
    """The four placement parameters, with the default placement as their starts."""
    return tuple(Variable(n, "parameter", 1, _DOC[n][0], _DOC[n][1], start=DEFAULTS[n])
                 for n in NAMES)


def check_placement(owner: str, values: dict) -> dict:
    """The four placement numbers (defaults filled in) if they are finite and base_offset
    is positive; otherwise a ValueError naming the field."""
    out = {}
    for n in NAMES:
        v = values.get(n, DEFAULTS[n])
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            raise ValueError(f"{owner} {n} must be a finite number, got {v!r}")
        out[n] = float(v)
    if out["base_offset"] <= 0:
        raise ValueError(f"{owner} base_offset must be positive, got {out['base_offset']!r}")
    return out


def pitch_matrix(a: float) -> np.ndarray:
    """R_y(a): rotation by ``a`` about the y axis (module docstring)."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def pitch_matrix_sx(a) -> ca.SX:
    """R_y(a) as a casadi expression (the formula of :func:`pitch_matrix`)."""
    c, s = ca.cos(a), ca.sin(a)
    return ca.blockcat([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def base_position(placement: dict, side: str) -> np.ndarray:
    """p_k = (base_x, k base_offset, base_z) of arm ``side`` ('l' or 'r')."""
    return np.array([placement["base_x"], SIDES[side] * placement["base_offset"],
                     placement["base_z"]])


def base_positions_sx(offset, x, z):
    """(p_l, p_r) from casadi symbols of base_offset, base_x, base_z."""
    return ca.vertcat(x, offset, z), ca.vertcat(x, -offset, z)


def base_pose(placement: dict, side: str) -> np.ndarray:
    """T_wb of arm ``side``: 4x4, R_y(base_pitch) and p_k (module docstring)."""
    T = np.eye(4)
    T[:3, :3] = pitch_matrix(placement["base_pitch"])
    T[:3, 3] = base_position(placement, side)
    return T
