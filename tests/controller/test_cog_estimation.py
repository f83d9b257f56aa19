"""Two-point contact and the centre of gravity from both arms (estimation paper, eq. 28-33)."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from controller.cog_estimation import estimate_cog, estimate_two_point_contact, lever_rule

G = 9.81


@settings(max_examples=200, deadline=None)
@given(st.floats(0.5, 10.0), st.lists(st.floats(-0.4, 0.4), min_size=3, max_size=3),
       st.floats(0.2, 0.8), st.floats(-1.0, 1.0), st.floats(-20.0, 20.0))
def test_mass_and_observable_cog_from_two_arms(mass, cog, span, yaw, squeeze):
    c = np.array(cog)
    d = np.array([np.cos(yaw), np.sin(yaw), 0.1])  # contact line, slightly inclined
    d /= np.linalg.norm(d)
    pl, pr = c - 0.4 * span * d + [0, 0, -0.05], c + 0.6 * span * d + [0, 0, -0.05]
    # Vertical support by the lever rule plus an internal squeeze along the contact line.
    W = mass * G
    s = (c - pl)[:2] @ (pr - pl)[:2] / ((pr - pl)[:2] @ (pr - pl)[:2])
    fl_obj = np.array([0, 0, W * (1 - s)]) + squeeze * (pr - pl) / np.linalg.norm(pr - pl)
    fr_obj = np.array([0, 0, W * s]) - squeeze * (pr - pl) / np.linalg.norm(pr - pl)
    # Equilibrium needs the moment of the weight balanced too: project c onto the line.
    c_line = pl + s * (pr - pl)
    c_obs = np.array([c_line[0], c_line[1]])
    est = estimate_cog([pl, pr], [-fl_obj, -fr_obj])
    assert abs(est.mass - mass) < 1e-9
    np.testing.assert_allclose(est.horizontal, c_obs, atol=1e-9)
    np.testing.assert_allclose(est.lever_point, c_line, atol=1e-9)
    assert est.moment_residual < 1e-9


def test_height_is_not_observable():
    pl, pr = np.array([0.0, -0.3, 0.5]), np.array([0.0, 0.3, 0.5])
    f = [np.array([0, 0, -0.5 * 3.8 * G])] * 2
    a = estimate_cog([pl, pr], f)
    assert abs(a.mass - 3.8) < 1e-12
    np.testing.assert_allclose(a.horizontal, [0.0, 0.0], atol=1e-12)


def test_lever_rule_matches_moment_balance_for_vertical_forces():
    pl, pr = np.array([0.1, -0.3, 0.5]), np.array([0.1, 0.297, 0.5])
    fl, fr = np.array([0, 0, -12.0]), np.array([0, 0, -25.3])
    np.testing.assert_allclose(lever_rule(fl, fr, pl, pr),
                               estimate_cog([pl, pr], [fl, fr]).lever_point, atol=1e-12)


def test_two_point_contact_recovers_points_and_forces():
    rng = np.random.default_rng(5)
    for _ in range(100):
        da, db = rng.normal(size=3), rng.normal(size=3)
        da, db = da / np.linalg.norm(da), db / np.linalg.norm(db)
        oa, ua = rng.normal(size=3) * 0.1, rng.normal(size=3)
        ob, ub = rng.normal(size=3) * 0.1, rng.normal(size=3)
        ua, ub = ua / np.linalg.norm(ua), ub / np.linalg.norm(ub)
        sa, sb = rng.uniform(-0.2, 0.2, 2)
        Pa, Pb = oa + sa * ua, ob + sb * ub
        Fa, Fb = rng.uniform(1, 20) * da, rng.uniform(1, 20) * db
        F, M = Fa + Fb, np.cross(Pa, Fa) + np.cross(Pb, Fb)
        est = estimate_two_point_contact(F, M, da, db, (oa, ua), (ob, ub))
        np.testing.assert_allclose(est.force_a, Fa, atol=1e-9)
        np.testing.assert_allclose(est.point_a, Pa, atol=1e-8)
        np.testing.assert_allclose(est.point_b, Pb, atol=1e-8)


@settings(max_examples=60, deadline=None)
@given(theta1=st.floats(10, 45), spread=st.floats(15, 40), d=st.floats(0.05, 0.3),
       weight=st.floats(5, 40))
def test_planar_crook_needs_and_uses_eq_30(theta1, spread, d, weight):
    """A crook in the x-z plane: both lever arms act about y only, so the moment alone
    cannot place A and B; with eq. 30's equal distances from the corner it can (only in an
    asymmetric crook: in a symmetric one the two shifts' moments cancel), and the given
    distance reproduces the measured moment."""
    theta2 = theta1 + spread
    t1, t2 = np.radians(theta1), np.radians(theta2)
    na = np.array([np.sin(t1), 0.0, np.cos(t1)])  # normals at theta from the vertical
    nb = np.array([-np.sin(t2), 0.0, np.cos(t2)])
    ua = np.array([-np.cos(t1), 0.0, np.sin(t1)])  # from the corner along each link
    ub = np.array([np.cos(t2), 0.0, np.sin(t2)])
    corner = np.array([0.4, 0.3, 0.9])
    oa, ob = corner + 0.05 * na, corner + 0.05 * nb
    Pa, Pb = oa + d * ua, ob + d * ub
    # the frictionless split of a vertical load between the two normals (eq. 29)
    a, b = np.linalg.solve(np.column_stack([na, nb])[[0, 2]], [0.0, weight])
    Fa, Fb = -a * na, -b * nb
    F, M = Fa + Fb, np.cross(Pa, Fa) + np.cross(Pb, Fb)
    fitted = estimate_two_point_contact(F, M, -na, -nb, (oa, ua), (ob, ub),
                                        equal_distance=True)
    np.testing.assert_allclose(fitted.point_a, Pa, atol=1e-8)
    np.testing.assert_allclose(fitted.point_b, Pb, atol=1e-8)
    given_d = estimate_two_point_contact(F, M, -na, -nb, (oa, ua), (ob, ub), distance=d)
    assert given_d.residual < 1e-9
    wrong = estimate_two_point_contact(F, M, -na, -nb, (oa, ua), (ob, ub), distance=d + 0.01)
    assert wrong.residual > 1e-4
