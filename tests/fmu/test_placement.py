"""The controller's arm model placed as the plant places its arms ([scene]), pitch included.

References: the plant's own posing (DART's IK puts each pad on its box face, so the pad face
centre is the face centre and its normal points into the box), and the world frame rebuilt
from the base's rotation by hand."""

import numpy as np
import pytest

from fmu.components.geometry import ArmModels, geometry_parameters, grasp_function, grasp_in_box
from fmu.components.placement import DEFAULTS
from plant_dart.plant import Plant

SCENE = {"base_offset": 0.42, "base_x": 0.02, "base_z": 0.12, "base_pitch": 0.15}
BOX = (0.45, 0.0, 0.30)
HALF_WIDTH = 0.125  # half the box's y edge (0.250 m)


@pytest.fixture(scope="module")
def pitched_plant():
    plant = Plant({**SCENE, "box_position": BOX})
    return plant.reset(0)


def _pad_faces(arms, out):
    """Each pad's face centre and normal (world) from the arm model at the plant's joints."""
    faces = {}
    for s in ("l", "r"):
        T = arms.pad(arms.sensor(s, out[f"q_{s}"]))
        faces[s] = (T[:3, 3], T[:3, 2])
    return faces


def test_the_plant_finds_a_grasp_at_pitch_and_the_arm_model_puts_the_pads_on_the_faces(
        pitched_plant):
    faces = _pad_faces(ArmModels(SCENE), pitched_plant)
    for s, side in (("l", 1.0), ("r", -1.0)):
        centre, normal = faces[s]
        np.testing.assert_allclose(centre, np.add(BOX, (0.0, side * HALF_WIDTH, 0.0)),
                                   rtol=0, atol=1e-6)
        np.testing.assert_allclose(normal, (0.0, -side, 0.0), rtol=0, atol=1e-6)


def test_the_default_placement_is_wrong_for_the_pitched_plant(pitched_plant):
    """The same check fails with the old fixed bases (so it can fail)."""
    faces = _pad_faces(ArmModels(), pitched_plant)
    err = np.linalg.norm(faces["l"][0] - np.add(BOX, (0.0, HALF_WIDTH, 0.0)))
    assert err > 0.02


def test_the_sensor_pose_is_the_base_rotation_times_the_base_frame_pose():
    """T_ws = [R_y(a), p] T_bs, with R_y written out here from its columns: the y axis kept,
    x tilted to (cos a, 0, -sin a) and z to (sin a, 0, cos a)."""
    a = SCENE["base_pitch"]
    arms, flat = ArmModels(SCENE), ArmModels()
    q = np.array([0.1, 0.9, -0.2, 2.2, 1.5, 1.4, 1.3])
    R = np.column_stack([(np.cos(a), 0, -np.sin(a)), (0, 1, 0), (np.sin(a), 0, np.cos(a))])
    T_bs = flat.sensor("l", q)
    T_bs[:3, 3] -= (DEFAULTS["base_x"], DEFAULTS["base_offset"], DEFAULTS["base_z"])
    want = R @ T_bs[:3, :3], R @ T_bs[:3, 3] + (0.02, 0.42, 0.12)
    got = arms.sensor("l", q)
    np.testing.assert_allclose(got[:3, :3], want[0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(got[:3, 3], want[1], rtol=0, atol=1e-12)


def test_the_casadi_grasp_rows_match_the_numpy_grasp_at_pitch(pitched_plant):
    """grasp_function's contact points (from its moment rows, skew(p_i)) against grasp_in_box's
    (numpy path), at the pitched plant's joints and a tilted box pose."""
    arms = ArmModels(SCENE)
    pose = np.array([*BOX, np.cos(0.05), 0.0, 0.0, np.sin(0.05)])
    q_l, q_r = pitched_plant["q_l"], pitched_plant["q_r"]
    grasp, _ = grasp_in_box(arms, pose, q_l, q_r, (0.08, 0.05))
    friction = [0.18, 0.12, 0.0, 15.0, 1.5]
    G = np.asarray(grasp_function(True, True)(np.zeros(6), pose, q_l, q_r,
                                              geometry_parameters(arms, (0.08, 0.05)),
                                              friction)[0])
    S = G[3:].reshape(3, 8, 3).transpose(1, 0, 2)  # S[i] = skew(p_i)
    points = np.stack([(s[2, 1], s[0, 2], s[1, 0]) for s in S])
    np.testing.assert_allclose(points, grasp.points, rtol=0, atol=1e-12)
    flat, _ = grasp_in_box(ArmModels(), pose, q_l, q_r, (0.08, 0.05))
    assert np.max(np.abs(flat.points - grasp.points)) > 0.01  # the pitch moves them
