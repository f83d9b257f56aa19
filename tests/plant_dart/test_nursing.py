"""The estimation paper's scene: geometry from its tables and the statics of the held cylinder.

Tolerances sit at two to three times what the plant reaches (measured when they were set),
so that a change of the scene or the estimator shows."""

import numpy as np
import pytest

from controller.contact_estimation import estimate_cylinder_contact
from plant_dart.nursing import NursingPlant, paper_axes

M, G = 3.8, 9.8


@pytest.mark.parametrize("u", [0.10, 0.25])
def test_sensor_readings_equal_the_hand_statics(u):
    pl = NursingPlant({"u": u})
    p0 = pl.read()["object_pos"]
    out = pl.step(1.0)
    # It stays on the forearms, but rolls slowly along them, with a roughly constant
    # acceleration: 0.58 mm (u = 0.10) and 0.35 mm (u = 0.25) in the first second.
    assert np.linalg.norm(out["object_pos"] - p0) < 1.5e-3
    F = np.array([0.0, 0.0, -M * G / 2])  # each forearm carries half the weight
    for arm, s in (("left", "l"), ("right", "r")):
        T = pl.frame(arm, "S")
        R, o = T[:3, :3], T[:3, 3]
        pc = pl.forearm_point(arm, u)
        expected = np.concatenate([R.T @ F, R.T @ np.cross(pc - o, F)])
        # reached: 5.9e-4 of the largest channel
        np.testing.assert_allclose(out[f"ft_{s}"], expected, rtol=0,
                                   atol=1.5e-3 * np.abs(expected).max())


def test_geometry_follows_table_1():
    pl = NursingPlant()
    for arm in ("left", "right"):
        S, H = pl.frame(arm, "S"), pl.frame(arm, "H")
        assert np.linalg.norm(H[:3, 3] - S[:3, 3]) == pytest.approx(0.045 + 0.07)
        A = pl.frame(arm, "A")
        assert abs(A[1, 3]) == pytest.approx(0.2)
    # The contact points of both arms, 0.2 m out from O and then 0.425 m (A->H) + u along
    # arms turned 80 deg forward and horizontal, are 2 (0.2 + 0.525 cos 80 deg) = 0.582 m
    # apart (the paper's L_RL: 0.597 m).
    d = np.linalg.norm(pl.forearm_point("left", 0.1) - pl.forearm_point("right", 0.1))
    assert d == pytest.approx(2 * (0.2 + (0.425 + 0.1) * np.cos(np.radians(80))), abs=1e-12)


def test_the_paper_axes_follow_table_1():
    """The paper's frame O: Table 1's O->A is +0.2 m (left) and -0.2 m (right) on its z, which
    is Duet's y (shoulder to shoulder); x points down and y backwards (the plant's reading)."""
    P = paper_axes()
    np.testing.assert_allclose(P.T @ P, np.eye(3), atol=1e-15)
    assert np.linalg.det(P) == pytest.approx(1.0)
    np.testing.assert_allclose(P, np.column_stack([(0, 0, -1), (-1, 0, 0), (0, 1, 0)]),
                               atol=0)
    pl = NursingPlant()
    O = np.array([0.0, 0.0, pl.p.torso_height])
    for arm, oa in (("left", 0.2), ("right", -0.2)):
        np.testing.assert_allclose((pl.frame(arm, "A")[:3, 3] - O) @ P, [0, 0, oa],
                                   atol=1e-15)


@pytest.mark.parametrize("u", [0.10, 0.25])
def test_the_controller_finds_the_contact_from_the_plant_sensor(u):
    """Against the contact DART reports: the single contact force passes through it, so the
    closed form finds it to rounding (reached: 3.5e-10 m)."""
    pl = NursingPlant({"u": u})
    out = pl.step(0.5)
    for arm, s in (("left", "l"), ("right", "r")):
        S, H = pl.frame(arm, "S"), pl.frame(arm, "H")
        R_HS = H[:3, :3].T @ S[:3, :3]
        p_HS = H[:3, :3].T @ (S[:3, 3] - H[:3, 3])
        f, m = out[f"ft_{s}"][:3], out[f"ft_{s}"][3:]
        F_H = R_HS @ f
        M_H = R_HS @ m + np.cross(p_HS, F_H)
        est = estimate_cylinder_contact(F_H, M_H, 0.05)
        assert est.in_contact and est.case == 1
        (link, point, _), = pl.contacts(arm)
        assert link == "H"
        np.testing.assert_allclose(est.point, H[:3, :3].T @ (point - H[:3, 3]), rtol=0,
                                   atol=1e-9)


def _crook_statics(pl, arm):
    """Hand statics of posture (2): the frictionless split of half the weight between the
    normals of the two links (in the plane normal to the cylinder's axis), the contacts at
    the feet of the common normals, the reaction on the arm and its moment about S."""
    c = pl.read()["object_com"]
    y = np.array([0.0, 1.0, 0.0])
    lines, normals, points = pl.link_lines(arm), [], []
    for o, d in lines.values():
        n = np.cross(y, d)
        n = n / np.linalg.norm(n) * np.sign(n[2])
        # foot on the link's axis of the common normal through the cylinder's axis
        t = np.linalg.solve(np.array([[d @ d, -(d @ y)], [d @ y, -1.0]]),
                            np.array([(c - o) @ d, (c - o) @ y]))[0]
        points.append(o + t * d + 0.05 * n)
        normals.append(n)
    N = np.column_stack(normals)[[0, 2]]
    fa, fb = np.linalg.solve(N, [0.0, M * G / 2])
    forces = [-fa * normals[0], -fb * normals[1]]  # on the arm
    T = pl.frame(arm, "S")
    R, o = T[:3, :3], T[:3, 3]
    F = forces[0] + forces[1]
    Mo = np.cross(points[0] - o, forces[0]) + np.cross(points[1] - o, forces[1])
    return np.concatenate([R.T @ F, R.T @ Mo]), normals, points


def test_two_point_posture_sensor_readings_equal_the_hand_statics():
    pl = NursingPlant({"posture": 2})
    p0 = pl.read()["object_com"]
    out = pl.step(1.0)
    assert np.linalg.norm(out["object_com"] - p0) < 3e-8  # the crooks hold it (1.2e-8 m)
    for arm, s in (("left", "l"), ("right", "r")):
        expected, normals, _ = _crook_statics(pl, arm)
        # Fig. 6: the contact normals at theta_1 = 30 and theta_2 = 60 deg from the vertical
        angles = [np.degrees(np.arccos(n[2])) for n in normals]
        np.testing.assert_allclose(angles, [30.0, 60.0], atol=1e-9)
        # reached: 1.04e-3 of the largest channel
        np.testing.assert_allclose(out[f"ft_{s}"], expected, rtol=0,
                                   atol=2.5e-3 * np.abs(expected).max())


def test_two_point_contacts_lie_on_the_sensed_links():
    pl = NursingPlant({"posture": 2})
    pl.step(0.2)
    for arm in ("left", "right"):
        found = pl.contacts(arm)
        assert sorted(link for link, _, _ in found) == ["H", "S"]  # both distal of the sensor
        _, _, points = _crook_statics(pl, arm)
        for (link, pt, _), ref in zip(sorted(found, key=lambda c: c[0] != "S"), points,
                                      strict=True):
            assert np.linalg.norm(pt - ref) < 3e-5, link  # reached: 1.24e-5 m


@pytest.mark.parametrize("posture", [1, 2])
def test_the_controller_arm_model_matches_the_plant(posture):
    from controller.nursing_arm import NursingArmModel

    pl = NursingPlant({"posture": posture})
    out = pl.read()
    model = NursingArmModel(elbow_extension=pl.p.elbow_extension)
    for arm in ("left", "right"):
        frames = model.frames(arm, out[f"q_{arm}"])
        for link in "ABDSEH":
            np.testing.assert_allclose(frames[link], pl.frame(arm, link), atol=1e-12)


def test_the_two_point_estimate_finds_the_contacts_and_the_centre_of_gravity():
    from controller.held_cylinder import estimate_held_cylinder
    from controller.nursing_arm import NursingArmModel

    pl = NursingPlant({"posture": 2})
    out = pl.step(0.5)
    est = estimate_held_cylinder(NursingArmModel(elbow_extension=0.06), 2, out["ft_l"],
                                 out["ft_r"], out["q_left"], out["q_right"])
    assert est.mass == pytest.approx(M, rel=2e-6)  # reached: 6.8e-7
    for arm, s in (("left", "L"), ("right", "R")):
        truth = {link: pt for link, pt, _ in pl.contacts(arm)}
        assert np.linalg.norm(est.contacts[s + "A"] - truth["S"]) < 3e-5  # reached: 9.2e-6 m
        assert np.linalg.norm(est.contacts[s + "B"] - truth["H"]) < 3e-5  # 1.24e-5 m
    # After 0.5 s the split of the weight between the crooks still settles: the lever rule
    # is 7.2e-5 m off along the axis (paper z); across it the CoG is 7.9e-8 m (paper x) and
    # 2.3e-9 m (paper y) off.
    P = paper_axes()
    for k in ("LA", "LB", "RA", "RB"):
        e = np.abs((est.cog[k] - out["object_com"]) @ P)
        assert e[0] < 2e-7 and e[1] < 6e-9 and e[2] < 2e-4, (k, e)


def test_bad_parameters_are_named():
    with pytest.raises(ValueError, match="posture"):
        NursingPlant({"posture": 3})
    with pytest.raises(ValueError, match="angles.left"):
        NursingPlant({"angles": {"left": (0, 0)}})
    with pytest.raises(ValueError, match="mu"):
        NursingPlant({"mu": -0.1})
    with pytest.raises(ValueError, match="u must"):
        NursingPlant({"u": 0.5})
    with pytest.raises(ValueError, match="unknown"):
        NursingPlant({"radius": 0.05})
    with pytest.raises(ValueError, match="ft_force_noise"):
        NursingPlant({"ft_force_noise": (0.1, 0.2)})
    with pytest.raises(ValueError, match="ft_torque_noise"):
        NursingPlant({"ft_torque_noise": -0.1})
    for bad in (0.0, -100.0, float("nan"), 2000.0, 300.0):  # 2000, 300: not whole steps
        with pytest.raises(ValueError, match="ft_rate must"):
            NursingPlant({"ft_rate": bad})


def test_the_sensor_samples_at_its_rate_and_holds_between():
    """At the default 100 Hz (the FT 300's) a noisy reading changes once per 10 steps of
    1 ms, at 10 ms, 20 ms, ...; ft_samples(n) gives n fresh samples 10 ms apart."""
    pl = NursingPlant({"ft_force_noise": 1.0})
    assert pl.p.ft_rate == 100.0 and pl.steps_per_sample == 10
    reads = [pl.step()["ft_l"] for _ in range(30)]  # steps 1 .. 30
    changed = [k + 1 for k in range(1, 30) if not np.array_equal(reads[k], reads[k - 1])]
    assert changed == [10, 20, 30]
    t0 = pl.time
    got = pl.ft_samples(5)
    assert pl.time == pytest.approx(t0 + 0.05, abs=1e-12)
    assert len({tuple(o["ft_l"]) for o in got}) == 5


def test_the_sensor_noise_has_the_std_of_each_channel():
    """Per-axis noise (as a datasheet gives it): the readings minus the noise-free ones of the
    same scene have the given std on each channel (4000 samples: 1.1 % standard error)."""
    std = np.array([1.2, 0.6, 0.3, 0.02, 0.01, 0.05])
    noisy = NursingPlant({"ft_force_noise": tuple(std[:3]), "ft_torque_noise": tuple(std[3:]),
                          "ft_rate": 1000.0})  # a sample every step
    clean = NursingPlant({"ft_rate": 1000.0})
    d = np.array([noisy.step()["ft_l"] - clean.step()["ft_l"] for _ in range(4000)])
    np.testing.assert_allclose(d.std(axis=0), std, rtol=0.04)
    assert np.all(np.abs(d.mean(axis=0)) < 4 * std / np.sqrt(len(d)))


@pytest.mark.parametrize("posture", [1, 2])
def test_a_static_hold_reads_steadily(posture):
    """No one-step wrench spikes in a static hold (FCL's cylinder contacts gave 6 N ones)."""
    pl = NursingPlant({"posture": posture})
    pl.step(0.2)
    F = np.array([[np.linalg.norm(o["ft_l"][:3]), np.linalg.norm(o["ft_r"][:3])]
                  for o in (pl.step() for _ in range(1000))])
    assert np.abs(F - M * G / 2).max() < {1: 1e-3, 2: 0.05}[posture]  # 4.5e-4, 0.034 N
