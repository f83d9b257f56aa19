"""Robot kinematics against the published Gen3 data and finite differences."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from controller.kinematics import gen3_urdf_path, load_chain

CHAIN = load_chain(gen3_urdf_path(), "base_link", "end_effector_link")
FAST = CHAIN.fast()
angles = st.lists(st.floats(-2.0, 2.0), min_size=7, max_size=7).map(np.array)


def test_gen3_zero_pose_tool_flange():
    T = CHAIN.fk(np.zeros(7))
    np.testing.assert_allclose(T[:3, 3], [0.0, -0.02485, 1.18738], atol=1e-5)
    np.testing.assert_allclose(T[:3, :3], np.eye(3), atol=1e-12)


def test_gen3_chain_has_the_published_limits():
    assert CHAIN.dof == 7
    np.testing.assert_allclose(CHAIN.velocity_limits, [1.39] * 4 + [1.22] * 3)
    assert CHAIN.upper[1] == pytest.approx(2.24) and CHAIN.upper[3] == pytest.approx(2.57)


@settings(max_examples=50, deadline=None)
@given(angles)
def test_jacobian_matches_finite_differences(q):
    J = CHAIN.jacobian(q)
    h = 1e-6
    for i in range(7):
        dq = np.zeros(7)
        dq[i] = h
        Tp, Tm = CHAIN.fk(q + dq), CHAIN.fk(q - dq)
        v = (Tp[:3, 3] - Tm[:3, 3]) / (2 * h)
        dR = (Tp[:3, :3] - Tm[:3, :3]) / (2 * h) @ CHAIN.fk(q)[:3, :3].T
        w = np.array([dR[2, 1], dR[0, 2], dR[1, 0]])
        np.testing.assert_allclose(J[:3, i], v, atol=1e-6)
        np.testing.assert_allclose(J[3:, i], w, atol=1e-6)


@settings(max_examples=50, deadline=None)
@given(angles)
def test_generated_kinematics_equal_numpy_reference(q):
    T, J = FAST.evaluate(q)
    np.testing.assert_allclose(T, CHAIN.fk(q), atol=1e-12)
    np.testing.assert_allclose(J, CHAIN.jacobian(q), atol=1e-12)


def test_bad_urdf_and_links_are_named(tmp_path):
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot><link name='a'/>")
    with pytest.raises(ValueError, match="bad.urdf"):
        load_chain(bad, "a", "b")
    with pytest.raises(ValueError, match="tip link 'nowhere'"):
        load_chain(gen3_urdf_path(), "base_link", "nowhere")
    with pytest.raises(ValueError, match="joint positions"):
        CHAIN.fk(np.zeros(6))


@settings(max_examples=40, deadline=None)
@given(st.lists(st.floats(-1.0, 1.0), min_size=4, max_size=4).filter(
    lambda q: np.linalg.norm(q) > 0.1))
def test_the_casadi_quaternion_rotation_is_the_numpy_one_and_a_rotation(q):
    import casadi as ca

    from controller.spatial import quat_to_matrix, quat_to_matrix_sx

    x = ca.SX.sym("q", 4)
    R = np.array(ca.Function("R", [x], [quat_to_matrix_sx(x)])(q))
    # the same formula in casadi's operation order: a few ulp of entries of order 1
    np.testing.assert_allclose(R, quat_to_matrix(q), rtol=0, atol=8 * np.finfo(float).eps)
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-14)  # independent: orthonormal
    assert np.linalg.det(R) == pytest.approx(1.0, abs=1e-14)


def test_finite_sx_flags_nan_and_inf_only():
    import casadi as ca

    from controller.finite import entries_finite_sx as finite_sx

    x = ca.SX.sym("x", 3)
    f = ca.Function("ok", [x], [finite_sx(x)])
    assert float(f([1e308, -1e308, 0.0])) == 1.0
    for bad in ([np.nan, 0, 0], [0, np.inf, 0], [0, 0, -np.inf]):
        assert float(f(bad)) == 0.0
