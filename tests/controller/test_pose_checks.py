"""The shared rules (controller.pose_checks, controller.finite, controller.spatial's
quaternion matrix, controller.qp.daqp_bounds_sx) against independent references: scipy's
rotation, poses built with a known quaternion norm, entries of known magnitude, np.clip."""

import math

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from controller.finite import entries_finite_sx, squares_finite, squares_finite_sx
from controller.pose_checks import check_pose, inputs_refused_sx, pose_ok_sx
from controller.qp import DAQPSolver, daqp_bounds_sx
from controller.spatial import quat_to_matrix, quat_to_matrix_sx

EPS = np.finfo(float).eps
quaternions = st.lists(st.floats(-1.0, 1.0), min_size=4, max_size=4).filter(
    lambda q: np.linalg.norm(q) > 0.1).map(np.array)


def _sx(expr_of, n: int) -> ca.Function:
    x = ca.SX.sym("x", n)
    return ca.Function("f", [x], [expr_of(x)])


def _mx(expr_of, n: int) -> ca.Function:
    x = ca.MX.sym("x", n)
    return ca.Function("f", [x], [expr_of(x)])


QUAT_SX = _sx(quat_to_matrix_sx, 4)
POSE_OK_SX, POSE_OK_MX = _sx(pose_ok_sx, 7), _mx(pose_ok_sx, 7)


@settings(max_examples=60, deadline=None)
@given(quaternions)
def test_the_quaternion_matrix_is_scipys_rotation(q):
    """(w, x, y, z), normalised first: scipy takes (x, y, z, w) and normalises too."""
    want = Rotation.from_quat([q[1], q[2], q[3], q[0]]).as_matrix()
    np.testing.assert_allclose(quat_to_matrix(q), want, rtol=0, atol=16 * EPS)
    np.testing.assert_allclose(np.array(QUAT_SX(q)), want, rtol=0, atol=16 * EPS)


#: | ||q|| - 1 | of the drawn poses, kept 1e-9 away from the rule's 1e-6 (rounding of the
#: norm is ~1e-16, so the reference below cannot sit on the edge)
offsets = st.floats(-1e-5, 1e-5).filter(lambda e: abs(abs(e) - 1e-6) > 1e-9)
#: entries whose finiteness and square are known without computing: 0, 1, 1e100 (its
#: square finite), 1e200 (finite, its square not), inf, NaN, with either sign
MAGNITUDES = (0.0, 1.0, 1e100, 1e200, math.inf, math.nan)
entries = st.tuples(st.sampled_from(MAGNITUDES), st.sampled_from((1.0, -1.0))).map(
    lambda t: t[0] * t[1])


@settings(max_examples=150, deadline=None)
@given(quaternions, offsets, st.lists(entries, min_size=3, max_size=3),
       st.one_of(st.none(), st.tuples(st.integers(3, 6), st.sampled_from((math.inf, math.nan)))))
def test_pose_validity_agrees_in_numpy_sx_and_mx_with_a_built_pose(q, offset, p, spoil):
    """A pose built with ||q|| = 1 + offset, positions of known class and perhaps one
    quaternion entry inf or NaN: valid exactly when |offset| <= 1e-6 and every entry is
    finite (1e200 is), in check_pose and pose_ok_sx (SX and MX) alike."""
    pose = np.concatenate([p, q / np.linalg.norm(q) * (1.0 + offset)])
    if spoil is not None:
        pose[spoil[0]] = spoil[1]
    want = abs(offset) <= 1e-6 and all(math.isfinite(v) for v in pose)
    try:
        check_pose("test", pose)
        got_np = True
    except ValueError as e:
        got_np = False
        assert "test: input box_pose must be a position and a unit quaternion" in str(e)
    assert got_np == want
    assert float(POSE_OK_SX(pose)) == float(POSE_OK_MX(pose)) == float(want)


def test_check_pose_refuses_a_wrong_size():
    with pytest.raises(ValueError, match="unit quaternion"):
        check_pose("x", [0, 0, 0, 1, 0, 0])


@settings(max_examples=150, deadline=None)
@given(st.lists(entries, min_size=5, max_size=5), st.lists(entries, min_size=2, max_size=2))
def test_the_two_finiteness_rules_against_entries_of_known_class(a, b):
    """Entry by entry: NaN and inf fail, 1e200 passes. By the square: 1e200 fails too."""
    a, b = np.array(a), np.array(b)
    entries_ok = all(math.isfinite(v) for v in a)
    squares_ok = all(abs(v) <= 1e100 for v in [*a, *b])  # NaN compares False
    assert float(_sx(entries_finite_sx, 5)(a)) == float(entries_ok)
    assert float(_mx(entries_finite_sx, 5)(a)) == float(entries_ok)
    x, y = ca.SX.sym("x", 5), ca.SX.sym("y", 2)
    f = ca.Function("f", [x, y], [squares_finite_sx(x, y)])
    assert float(f(a, b)) == float(squares_ok)
    with np.errstate(over="ignore"):  # 1e200 squared overflows: that is the point
        assert squares_finite(a, b) == squares_ok


@settings(max_examples=100, deadline=None)
@given(quaternions, offsets, st.lists(entries, min_size=3, max_size=3),
       st.lists(entries, min_size=4, max_size=4))
def test_inputs_refused_is_the_pose_rule_with_squares(q, offset, p, other):
    """Refused when the quaternion is off by more than 1e-6 or an entry of the pose or of
    another input is too large to square (1e200, inf, NaN)."""
    pose = np.concatenate([p, q / np.linalg.norm(q) * (1.0 + offset)])
    want = not (abs(offset) <= 1e-6 and all(abs(v) <= 1e100 for v in [*p, *other]))
    x, y = ca.SX.sym("pose", 7), ca.SX.sym("other", 4)
    f = ca.Function("f", [x, y], [inputs_refused_sx(x, [y])])
    assert float(f(pose, np.array(other))) == float(want)


def test_daqp_bounds_clip_as_the_daqp_solver_clips():
    v = np.array([-math.inf, -1e30, -1.5, 0.0, 2.0, 1e25, math.inf])
    got = np.array(_sx(daqp_bounds_sx, 7)(v)).ravel()
    assert np.array_equal(got, np.clip(v, -DAQPSolver.BIG, DAQPSolver.BIG))
