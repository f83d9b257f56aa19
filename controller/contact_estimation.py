"""Where an object touches a cylindrical link, from one 6-axis force sensor (estimation
paper, Sec. 3.1-3.2, eq. 1-27).

Frame: the flexion-axis frame {H}; the link is a cylinder of radius r about its z axis
through the origin. F and M are the contact force on the link and its moment about the
origin of {H} (M = P x F without noise, eq. 2). S = diag(1, 1, 0) projects onto the xy plane.
The estimate minimizes ||F x P + M||^2 over the surface ||S P|| = r with the force pointing
into the link, (S P)' F <= 0 (eq. 6). Its closed form (eq. 7-27) has two cases:

* case 1 (lambda = 0, eq. 14-18): the line of action of F meets the cylinder; P is the point
  where it enters, P = (F x M)/|F|^2 + s F with the root s of ||S P|| = r for which
  (S P)' F <= 0 (eq. 17-18);
* case 2 ((S P)' F = 0, eq. 20-27): the line misses the cylinder (noisy data). Then
  p_z = e_z'(F x M)/|S F|^2 (eq. 22-23; the text prints ||S P||^2 in the denominator, which
  the derivation from eq. 22 does not give), C = -(F' l_z) F + |F|^2 l_z - F x M (horizontal
  and orthogonal to F), S P = -r C/|C| (eq. 24, 27, second-order condition) and
  P = S P + l_z.

The alpha criterion (eq. 19) chooses the case: case 1 when the discriminant
W = (F'S(F x M))^2 - |S F|^2 (|S(F x M)|^2 - r^2 |F|^4) is non-negative, i.e.
r |F|^2 >= alpha = sqrt(N)/|S F| with N = |S F|^2 |S(F x M)|^2 - (F'S(F x M))^2 (the
text prints |S F|^2 under the root; W >= 0 is the condition the closed form needs).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .spatial import wrench_transform

_S = np.diag([1.0, 1.0, 0.0])
_EZ = np.array([0.0, 0.0, 1.0])


@dataclass(frozen=True)
class CylinderContact:
    """Estimated contact point on the link (in the frame the wrench was given in)."""

    point: np.ndarray  # (3,)
    case: int  # 1 or 2; 0 when not in contact
    in_contact: bool
    alpha: float  # eq. 19's alpha
    residual: float  # ||F x P + M||


def _no_contact() -> CylinderContact:
    return CylinderContact(np.zeros(3), 0, False, float("nan"), float("nan"))


def estimate_cylinder_contact(force, moment, radius: float,
                              force_threshold: float = 1e-6) -> CylinderContact:
    """Contact point on a cylinder of ``radius`` about z (estimation paper, eq. 6-27)."""
    F = np.asarray(force, dtype=float)
    M = np.asarray(moment, dtype=float)
    if F.shape != (3,) or M.shape != (3,) or not math.isfinite(F @ F + M @ M):
        raise ValueError("estimate_cylinder_contact: force and moment must be 3 finite values")
    if not (math.isfinite(radius) and radius > 0):
        raise ValueError(f"estimate_cylinder_contact: radius must be positive, got {radius}")
    F2 = F @ F
    SF = _S @ F
    SF2 = SF @ SF
    # No contact: no force, or one (nearly) along the axis, which cannot press on the side.
    if F2 <= force_threshold**2 or SF2 <= (force_threshold**2) * 1e-6 + 1e-12 * F2:
        return _no_contact()
    FxM = np.cross(F, M)
    SFxM = _S @ FxM
    b = SF @ SFxM  # F' S (F x M)
    N = SF2 * (SFxM @ SFxM) - b * b
    alpha = math.sqrt(max(N, 0.0)) / math.sqrt(SF2)
    W = b * b - SF2 * (SFxM @ SFxM - radius**2 * F2 * F2)
    if W >= 0.0:
        # Case 1 (eq. 16-18): entry point of the line of action, (S P)' F = -sqrt(W)/|F|^2.
        s = (-b - math.sqrt(W)) / (SF2 * F2)
        P = FxM / F2 + s * F
        case = 1
    else:
        # Case 2 (eq. 20-27).
        pz = FxM[2] / SF2
        lz = pz * _EZ
        C = -(F @ lz) * F + F2 * lz - FxM
        nC = math.sqrt(C @ C)
        if nC == 0.0:
            return _no_contact()
        P = -radius * C / nC + lz
        case = 2
    # Constraint II: the force must point into the link (or be tangent to it).
    if (_S @ P) @ F > 1e-9 * math.sqrt(F2) * radius:
        return _no_contact()
    res = float(np.linalg.norm(np.cross(F, P) + M))
    return CylinderContact(P, case, True, alpha, res)


def sensor_to_flexion(F_s, M_s, R_HE, p_HE, R_ES, p_ES):
    """Wrench from the sensor frame {S} to the flexion-axis frame {H} (estimation paper, eq. 1).

    ``R_ab`` rotates b-coordinates into a; ``p_ab`` is b's origin in a. The moment is about
    each frame's origin; the map is [[R, 0], [S(p) R, R]] applied twice (S -> E -> H).
    """
    w = wrench_transform(R_HE, p_HE) @ wrench_transform(R_ES, p_ES) @ np.concatenate(
        [F_s, M_s])
    return w[:3], w[3:]


def flexion_to_sensor(P_H, F_H, R_HE, p_HE, R_ES, p_ES):
    """Contact point and force from {H} back to the sensor frame (estimation paper, eq. 31)."""
    R_HE, R_ES = np.asarray(R_HE, float), np.asarray(R_ES, float)
    # P_S = R_SE (R_EH P_H + p_EH) + p_SE with p_EH = -R_EH p_HE, p_SE = -R_SE p_ES.
    R_EH, R_SE = R_HE.T, R_ES.T
    P_E = R_EH @ (np.asarray(P_H, float) - np.asarray(p_HE, float))
    P_S = R_SE @ (P_E - np.asarray(p_ES, float))
    return P_S, R_SE @ R_EH @ np.asarray(F_H, float)
