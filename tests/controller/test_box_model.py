"""Box model: gravity wrench, Newton-Euler accelerations, discretization and linearization."""

import numpy as np
import pytest

from controller.box_model import (
    BoxParams,
    body_acceleration,
    discrete_step,
    gravity_wrench_body,
    linearize,
    simulate_rigid_body,
)
from controller.spatial import rot_axis

P = BoxParams()


def test_gravity_wrench_has_weight_and_no_moment_about_the_centre():
    R = rot_axis((1, 2, 3), 0.7)
    w = gravity_wrench_body(R, np.array([0.3, -0.2, 0.5]), P)
    np.testing.assert_allclose(R @ w[:3], [0, 0, -P.mass * 9.81], atol=1e-12)
    np.testing.assert_allclose(w[3:], 0, atol=1e-12)


def test_free_rotation_conserves_angular_momentum_and_energy():
    state = {"p": np.zeros(3), "R": np.eye(3), "v": np.zeros(3), "w": np.array([0.3, 2.0, 0.1])}
    I = P.inertia
    L0 = state["R"] @ I @ state["w"]
    E0 = 0.5 * state["w"] @ I @ state["w"]
    for _ in range(2000):
        state = simulate_rigid_body(state, np.zeros(6), P, 1e-3)
    np.testing.assert_allclose(state["R"] @ I @ state["w"], L0, rtol=1e-6)
    assert 0.5 * state["w"] @ I @ state["w"] == pytest.approx(E0, rel=1e-6)


def test_acceleration_under_a_pure_force_is_f_over_m():
    acc = body_acceleration(np.zeros(3), np.zeros(3), [1.0, 0.0, -0.5, 0, 0, 0], P)
    np.testing.assert_allclose(acc[:3], np.array([1.0, 0.0, -0.5]) / P.mass)
    np.testing.assert_allclose(acc[3:], 0)


def test_linearization_is_exact_for_zero_angular_velocity():
    R = rot_axis((0, 0, 1), 0.4)
    x = np.array([0.1, 0.2, 0.3, 0.05, -0.02, 0.01])
    u = np.array([0.2, 0.1, 2.9])
    lm = linearize(x, u, R, np.zeros(3), P, 0.1)
    np.testing.assert_allclose(lm.A[:3, 3:], 0.1 * R, atol=1e-14)
    np.testing.assert_allclose(lm.B[3:], 0.1 / P.mass * np.eye(3), atol=1e-14)
    x2, u2 = x + 0.1, u - 0.3
    np.testing.assert_allclose(lm.A @ x2 + lm.B @ u2 + lm.c,
                               discrete_step(x2, u2, np.zeros(3), R, np.zeros(3), P, 0.1),
                               atol=1e-14)


def test_bad_box_parameters():
    with pytest.raises(ValueError, match="mass"):
        BoxParams(mass=-1.0)
