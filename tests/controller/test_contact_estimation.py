"""Contact point on a cylindrical link (estimation paper, eq. 1, 5-27, 31)."""

import numpy as np
import pytest
from scipy.optimize import minimize

from controller.contact_estimation import (
    estimate_cylinder_contact,
    flexion_to_sensor,
    sensor_to_flexion,
)
from controller.spatial import rot_axis

R_LINK = 0.05


def random_contacts(rng, n):
    """Points on the cylinder surface and forces pointing into it (constraint II)."""
    th = rng.uniform(0, 2 * np.pi, n)
    z = rng.uniform(-0.3, 0.3, n)
    P = np.column_stack([R_LINK * np.cos(th), R_LINK * np.sin(th), z])
    inward = -np.column_stack([np.cos(th), np.sin(th), np.zeros(n)])
    around = np.column_stack([-np.sin(th), np.cos(th), np.zeros(n)])
    axial = np.tile([0.0, 0.0, 1.0], (n, 1))
    a = rng.uniform(1.0, 40.0, n)[:, None]
    # Friction-like tangential parts up to 0.8 of the normal force: the radial part stays inward.
    F = a * (inward + rng.uniform(-0.55, 0.55, (n, 1)) * around
             + rng.uniform(-0.55, 0.55, (n, 1)) * axial)
    return P, F


def test_recovers_10000_noise_free_points_to_1e9():
    rng = np.random.default_rng(7)
    P, F = random_contacts(rng, 10_000)
    worst = 0.0
    for p, f in zip(P, F, strict=True):
        est = estimate_cylinder_contact(f, np.cross(p, f), R_LINK)
        assert est.in_contact and est.case == 1
        worst = max(worst, np.abs(est.point - p).max())
    assert worst < 1e-9


def constrained_ls(F, M, r, x0):
    """Generic reference for eq. 6: SLSQP on the surface with the inward-force constraint."""
    S = np.diag([1.0, 1.0, 0.0])
    cons = [{"type": "eq", "fun": lambda p: (S @ p) @ (S @ p) - r * r},
            {"type": "ineq", "fun": lambda p: -((S @ p) @ F)}]
    best = None
    for start in (np.array([r, 0, x0[2]]), np.array([-r, 0, x0[2]]),
                  np.array([0, r, x0[2]]), np.array([0, -r, x0[2]])):
        res = minimize(lambda p: np.sum((np.cross(F, p) + M) ** 2), start, constraints=cons,
                       method="SLSQP", options={"ftol": 1e-16, "maxiter": 500})
        if res.success and (best is None or res.fun < best.fun):
            best = res
    return best


def test_noisy_estimates_agree_with_generic_constrained_least_squares():
    rng = np.random.default_rng(11)
    P, F = random_contacts(rng, 100)
    cases = set()
    for p, f in zip(P, F, strict=True):
        Fn = f + rng.normal(0, 0.5, 3)
        Mn = np.cross(p, f) + rng.normal(0, 0.02, 3)
        est = estimate_cylinder_contact(Fn, Mn, R_LINK)
        if not est.in_contact:
            continue
        cases.add(est.case)
        ref = constrained_ls(Fn, Mn, R_LINK, est.point)
        obj = np.sum((np.cross(Fn, est.point) + Mn) ** 2)
        assert obj <= ref.fun * (1 + 1e-6) + 1e-12
        np.testing.assert_allclose(est.point, ref.x, atol=1e-5)
    assert cases == {1, 2}


def test_case_2_when_the_line_of_action_misses_the_cylinder():
    F = np.array([0.0, -10.0, 0.0])  # pushing along -y
    p_line = np.array([0.08, 0.0, 0.1])  # line x = 0.08 misses r = 0.05
    est = estimate_cylinder_contact(F, np.cross(p_line, F), R_LINK)
    assert est.in_contact and est.case == 2
    np.testing.assert_allclose(est.point, [R_LINK, 0.0, 0.1], atol=1e-12)
    assert est.alpha > R_LINK * (F @ F)


def test_no_contact_is_reported_without_nan():
    for F, M in ((np.zeros(3), np.zeros(3)), (np.array([0.0, 0.0, 5.0]), np.zeros(3))):
        est = estimate_cylinder_contact(F, M, R_LINK)
        assert not est.in_contact and np.all(np.isfinite(est.point))
    with pytest.raises(ValueError, match="finite"):
        estimate_cylinder_contact([np.nan, 0, 0], [0, 0, 0], R_LINK)


def test_frame_transforms_round_trip_and_preserve_the_wrench():
    R_HE, p_HE = rot_axis((0, 1, 0), 0.4), np.array([0.0, 0.0, 0.07])
    R_ES, p_ES = rot_axis((1, 0, 0), -0.3), np.array([0.0, 0.0, 0.045])
    P_H = np.array([0.05, 0.0, 0.12])
    F_H = np.array([-3.0, 0.5, 1.0])
    P_S, F_S = flexion_to_sensor(P_H, F_H, R_HE, p_HE, R_ES, p_ES)
    F2, M2 = sensor_to_flexion(F_S, np.cross(P_S, F_S), R_HE, p_HE, R_ES, p_ES)
    np.testing.assert_allclose(F2, F_H, atol=1e-12)
    np.testing.assert_allclose(M2, np.cross(P_H, F_H), atol=1e-12)
