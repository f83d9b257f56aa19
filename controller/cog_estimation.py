"""Two-point contact on a link and the held object's centre of gravity from both arms
(estimation paper, Sec. 3.3-3.4, eq. 28-33).

Two-point contact (eq. 28-30): one sensor sees F = F_A + F_B and M = P_A x F_A + P_B x F_B.
With the directions of the two contact forces known from the posture (the paper's angles
theta_1, theta_2 give ||F_A|| = ||F|| cos theta_3 and ||F_B|| = ||F|| cos theta_4, eq. 29),
the magnitudes follow from F, and the positions of A and B along their link axes from M
(three equations, two unknowns: solved in the least-squares sense).

Centre of gravity (eq. 31-33): in static equilibrium the contact forces on the object
balance its weight, sum f_i = -m g, and their moments balance the weight's moment,
sum p_i x f_i + p_G x m g = 0. These determine the mass and the CoG only up to a line
along gravity: the CoG's height is not observable from static wrenches (any point on the
vertical line through it gives the same moments). What is recovered is the horizontal
position of the CoG, and the point where the vertical line through it meets the segment
between the two contacts (the paper's lever rule, eq. 32-33:
L_R = ||F_L|| / (||F_L|| + ||F_R||) L_RL, exact for vertical contact forces).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .box_model import GRAVITY


@dataclass(frozen=True)
class TwoPointContact:
    """Contact points and forces at A and B, and the fit's moment residual."""

    point_a: np.ndarray
    point_b: np.ndarray
    force_a: np.ndarray
    force_b: np.ndarray
    residual: float


def estimate_two_point_contact(force, moment, dir_a, dir_b, line_a, line_b,
                               equal_distance: bool = False,
                               distance: float | None = None) -> TwoPointContact:
    """Two contacts from one wrench with known force directions (estimation paper, eq. 28-30).

    ``dir_a``, ``dir_b``: unit directions of the contact forces at A and B. ``line_a`` and
    ``line_b`` = (origin, axis): the line each contact point lies on (the contact line of the
    link surface, at the link radius on the side the force comes from). With
    ``equal_distance`` the points are origin + s axis with the same s on both lines (eq. 30,
    ||P_HCA|| = ||P_HCB|| with the origins at the crook's corner; the axes' lengths set the
    scale of s on each line): one unknown instead of two. That is needed when both links lie
    in one plane with the forces: then the moment only tells the sum of the two lever arms.
    ``distance`` fixes that s instead of fitting it (eq. 30 as the paper writes it,
    s = (R + r) tan theta_5 from the geometry); the residual then checks the moment.
    Returns points and forces in the frame of the inputs.
    """
    F = np.asarray(force, float)
    M = np.asarray(moment, float)
    da = np.asarray(dir_a, float) / np.linalg.norm(dir_a)
    db = np.asarray(dir_b, float) / np.linalg.norm(dir_b)
    # Magnitudes: F = a da + b db (eq. 28-29), least squares in the plane of da, db.
    D = np.column_stack([da, db])
    (a, b), *_ = np.linalg.lstsq(D, F, rcond=None)
    Fa, Fb = a * da, b * db
    oa, ua = (np.asarray(v, float) for v in line_a)
    ob, ub = (np.asarray(v, float) for v in line_b)
    if not equal_distance and distance is None:
        ua = ua / np.linalg.norm(ua)
        ub = ub / np.linalg.norm(ub)
    # M = (oa + sa ua) x Fa + (ob + sb ub) x Fb, linear in (sa, sb).
    A = np.column_stack([np.cross(ua, Fa), np.cross(ub, Fb)])
    rhs = M - np.cross(oa, Fa) - np.cross(ob, Fb)
    if distance is not None:
        sa = sb = float(distance)
    elif equal_distance:
        col = A.sum(axis=1)
        sa = sb = float(col @ rhs / (col @ col))
    else:
        (sa, sb), *_ = np.linalg.lstsq(A, rhs, rcond=None)
    Pa, Pb = oa + sa * ua, ob + sb * ub
    res = float(np.linalg.norm(np.cross(Pa, Fa) + np.cross(Pb, Fb) - M))
    return TwoPointContact(Pa, Pb, Fa, Fb, res)


@dataclass(frozen=True)
class CoGEstimate:
    """Mass, the observable CoG (horizontal position), and the lever-rule point (eq. 33)."""

    mass: float
    horizontal: np.ndarray  # (2,): CoG coordinates orthogonal to gravity (x, y for g along -z)
    lever_point: np.ndarray  # (3,): the vertical through the CoG met on the contact segment
    moment_residual: float  # component of the moments along gravity (0 in equilibrium)


def estimate_cog(points, forces_on_arms, gravity=GRAVITY) -> CoGEstimate:
    """Mass and observable CoG of an object held at contact points (estimation paper, eq. 31-33).

    ``points`` (k, 3) contact points and ``forces_on_arms`` (k, 3) the forces the object exerts
    on the arms (what the sensors measure), all in one world frame whose gravity is
    ``gravity`` (along -z by default). The height of the CoG is not observable (docstring of
    the module); ``lever_point`` is meaningful for two contacts.
    """
    P = np.asarray(points, float)
    f_obj = -np.asarray(forces_on_arms, float)  # forces on the object
    g = np.asarray(gravity, float)
    gn = np.linalg.norm(g)
    if P.shape != f_obj.shape or P.ndim != 2 or P.shape[1] != 3:
        raise ValueError("estimate_cog: points and forces must both be (k, 3)")
    if not gn > 0:
        raise ValueError("estimate_cog: gravity must be non-zero")
    ghat = g / gn
    total = f_obj.sum(axis=0)  # = -m g
    mass = float(-(total @ ghat) / gn)
    if not mass > 0:
        raise ValueError(f"estimate_cog: the forces do not carry a weight (mass {mass:.3g} kg)")
    tau = np.cross(P, f_obj).sum(axis=0)  # = -p_G x m g
    # p_G x ghat = tau / (m gn): the component of p_G orthogonal to ghat.
    c = tau / (mass * gn)
    p_perp = np.cross(c, ghat)  # c = g^ x p_G, so c x g^ = p_G - (p_G . g^) g^
    if abs(ghat[2]) > 0.999999:  # gravity along z: report x, y directly
        horizontal = p_perp[:2]
    else:
        e1 = np.cross(ghat, [0.0, 0.0, 1.0])
        e1 /= np.linalg.norm(e1)
        e2 = np.cross(ghat, e1)
        horizontal = np.array([p_perp @ e1, p_perp @ e2])
    residual = float(abs(tau @ ghat))
    if len(P) >= 2:
        a, b = P[0], P[-1]
        d = b - a
        d_perp = d - (d @ ghat) * ghat
        denom = d_perp @ d_perp
        t = ((p_perp - (a - (a @ ghat) * ghat)) @ d_perp) / denom if denom > 0 else 0.0
        lever = a + t * d
    else:
        lever = P[0].copy()
    return CoGEstimate(mass, horizontal, lever, residual)


def lever_rule(force_left, force_right, p_left, p_right) -> np.ndarray:
    """CoG on the segment from the two contacts by the lever rule (estimation paper, eq. 32-33)."""
    nl, nr = np.linalg.norm(force_left), np.linalg.norm(force_right)
    pl, pr = np.asarray(p_left, float), np.asarray(p_right, float)
    L = np.linalg.norm(pr - pl)
    L_R = nl / (nl + nr) * L  # distance from the right contact
    return pr + (pl - pr) / L * L_R
