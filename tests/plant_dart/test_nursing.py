"""The estimation paper's scene: geometry from its tables and the statics of the held cylinder."""

import numpy as np
import pytest

from controller.contact_estimation import estimate_cylinder_contact
from plant_dart.nursing import NursingPlant

M, G = 3.8, 9.8


@pytest.mark.parametrize("u", [0.10, 0.25])
def test_sensor_readings_equal_the_hand_statics(u):
    pl = NursingPlant({"u": u})
    p0 = pl.read()["object_pos"]
    out = pl.step(1.0)
    assert np.linalg.norm(out["object_pos"] - p0) < 5e-3  # it stays on the forearms
    F = np.array([0.0, 0.0, -M * G / 2])  # each forearm carries half the weight
    for arm, s in (("left", "l"), ("right", "r")):
        T = pl.frame(arm, "S")
        R, o = T[:3, :3], T[:3, 3]
        pc = pl.forearm_point(arm, u)
        expected = np.concatenate([R.T @ F, R.T @ np.cross(pc - o, F)])
        np.testing.assert_allclose(out[f"ft_{s}"], expected, rtol=0,
                                   atol=0.01 * np.abs(expected).max())


def test_geometry_follows_table_1():
    pl = NursingPlant()
    for arm in ("left", "right"):
        S, H = pl.frame(arm, "S"), pl.frame(arm, "H")
        assert np.linalg.norm(H[:3, 3] - S[:3, 3]) == pytest.approx(0.045 + 0.07)
        A = pl.frame(arm, "A")
        assert abs(A[1, 3]) == pytest.approx(0.2)
    # The contact points of both arms are about the paper's L_RL = 0.597 m apart.
    d = np.linalg.norm(pl.forearm_point("left", 0.1) - pl.forearm_point("right", 0.1))
    assert 0.55 < d < 0.65


@pytest.mark.parametrize("u", [0.10, 0.25])
def test_the_controller_finds_the_contact_from_the_plant_sensor(u):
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
        assert est.in_contact
        true_H = H[:3, :3].T @ (pl.forearm_point(arm, u) - H[:3, 3])
        np.testing.assert_allclose(est.point, true_H, atol=5e-3)


def test_bad_parameters_are_named():
    with pytest.raises(ValueError, match="posture"):
        NursingPlant({"posture": 2})
    with pytest.raises(ValueError, match="u must"):
        NursingPlant({"u": 0.5})
    with pytest.raises(ValueError, match="unknown"):
        NursingPlant({"radius": 0.05})
