"""Contact-force QP (eq. 18-21): exact demands, cones, saturation, two solvers."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from controller.contact_qp import (
    ContactQP,
    ContactQPParams,
    friction_pyramid,
    grasp_matrix,
    sensor_wrench,
)
from controller.qp import QPResult

from .conftest import box_grasp

GRASP = box_grasp()
PRM = ContactQPParams()
PROX = ContactQP(ContactQPParams(backend="proxsuite", fallback="daqp"))
DAQP = ContactQP(ContactQPParams(backend="daqp", fallback=None))
C, LO, HI = friction_pyramid(GRASP, PRM.mu_qp, PRM.f_lower, PRM.f_upper)
G = grasp_matrix(GRASP)

# Feasible set of body forces for this grasp: |f_x| <= mu_qp (N_l + N_r) ... bounded by
# the pyramid; demands inside a safe inner box are feasible.
CAP = 8 * PRM.mu_qp * PRM.f_upper  # largest tangential force along x or z
feasible = st.tuples(st.floats(-0.4 * CAP, 0.4 * CAP), st.floats(-5.0, 5.0),
                     st.floats(-0.4 * CAP, 0.4 * CAP)).map(np.array)


def assert_in_cones(f, tol=1e-8):
    r = C @ f.ravel()
    assert np.all(r >= LO - tol) and np.all(r <= HI + tol)


def _feasible_demand_is_met_exactly_inside_the_cones(d):
    a = PROX.solve(d, GRASP)
    assert not a.saturated
    np.testing.assert_allclose(G @ a.forces.ravel(), d, atol=1e-6)
    assert_in_cones(a.forces)
    b = DAQP.solve(d, GRASP)
    np.testing.assert_allclose(G @ a.forces.ravel(), G @ b.forces.ravel(), atol=1e-6)
    # ProxQP is off by up to 7.4e-8 near f_c = 0 (seen at f_c = (0, 0, 6.3e-9), before and
    # after issue 14: the same objectives from both versions)
    assert a.objective == pytest.approx(b.objective, abs=1.5e-7)


# ProxQP runs to its iteration limit (0.5 s) on many of the edge values hypothesis draws
# (the answer then comes from the DAQP fallback): 150 examples in make test, 1000 in the
# slow suite
test_feasible_demand_is_met_exactly_inside_the_cones = settings(
    max_examples=150, deadline=None)(given(feasible)(
        _feasible_demand_is_met_exactly_inside_the_cones))
test_feasible_demand_is_met_exactly_inside_the_cones_1000 = pytest.mark.slow(settings(
    max_examples=1000, deadline=None)(given(feasible)(
        _feasible_demand_is_met_exactly_inside_the_cones)))


@settings(max_examples=100, deadline=None)
@given(st.tuples(st.floats(-60.0, 60.0), st.floats(-60.0, 60.0), st.floats(-60.0, 60.0))
       .map(np.array).filter(lambda d: abs(d[0]) > 1.05 * CAP or abs(d[2]) > 1.05 * CAP))
def test_unreachable_demand_is_flagged_and_stays_in_the_cones(d):
    a = PROX.solve(d, GRASP)
    assert a.saturated and np.all(np.isfinite(a.forces))
    assert_in_cones(a.forces)
    b = DAQP.solve(d, GRASP)
    assert b.saturated
    np.testing.assert_allclose(a.achieved, b.achieved, atol=1e-3)


def test_gravity_hold_squeezes_exactly_enough():
    m, g = 0.28, 9.81
    res = PROX.solve(np.array([0.0, 0.0, m * g]), GRASP)
    fn = np.einsum("ij,ij->i", res.forces, GRASP.normals)
    np.testing.assert_allclose(fn, m * g / 8 / PRM.mu_qp, rtol=1e-6)


def test_moment_rows_are_met_too():
    qp = ContactQP(ContactQPParams(moment_rows=True))
    d = np.array([0.1, 0.0, 2.7, 0.0, 0.01, 0.02])
    res = qp.solve(d, GRASP)
    assert not res.saturated
    np.testing.assert_allclose(grasp_matrix(GRASP, True) @ res.forces.ravel(), d, atol=1e-6)


def test_sensor_wrench_balances_the_contact_forces():
    f = np.array([[0.0, 2.0, 0.3], [0.0, 2.0, 0.4], [0.1, 2.0, 0.3], [0.0, 2.0, 0.3]])
    pts_s = GRASP.points[:4] - np.array([0.0, -0.2, 0.0])  # sensor 75 mm behind the pad
    w = sensor_wrench(f, pts_s, np.eye(3))
    np.testing.assert_allclose(w[:3], f.sum(axis=0))
    np.testing.assert_allclose(w[3:], sum(np.cross(p, fi) for p, fi in zip(pts_s, f, strict=True)))


def test_bad_demand_is_named():
    with pytest.raises(ValueError, match="demand"):
        PROX.solve(np.array([np.nan, 0.0, 1.0]), GRASP)
    with pytest.raises(ValueError, match="mu"):
        ContactQPParams(mu=-0.1)


class _Failing:
    """A solver that neither solves nor proves infeasibility (e.g. ProxQP's max_iter)."""

    def solve(self, H, g, *args):
        return QPResult(np.full(len(g), 7.0), 0.0, False, "FAILED", 1000)


def test_solved_means_the_returned_phase_found_an_optimum():
    exact = DAQP.solve(np.array([0.0, 0.0, 2.0]), GRASP)
    assert exact.solved and not exact.saturated
    out = DAQP.solve(np.array([0.0, 0.0, 2.0 * CAP]), GRASP)
    assert out.solved and out.saturated  # a saturated least-squares optimum is solved
    qp = ContactQP(ContactQPParams(backend="daqp", fallback=None))
    qp._exact = [_Failing()]  # phase 1 fails: phase 2 still answers, saturated
    res = qp.solve(np.array([0.0, 0.0, 2.0]), GRASP)
    assert res.solved and res.saturated
    np.testing.assert_allclose(res.achieved, [0.0, 0.0, 2.0], atol=1e-2)  # eps ||f||^2
    qp._ls = [_Failing()]  # neither phase: not solved, whatever the forces are
    res = qp.solve(np.array([0.0, 0.0, 2.0]), GRASP)
    assert not res.solved and res.status == "FAILED"


def _reserve_along(forces, axis, mu):
    """Friction the contacts can still add along ``axis`` (a pad tangent), by the pyramid."""
    fn = np.einsum("ij,ij->i", forces, GRASP.normals)
    tangent = GRASP.tangents_t if abs(GRASP.tangents_t[0] @ axis) > 0.5 else GRASP.tangents_o
    along = np.einsum("ij,ij->i", forces, tangent) * np.sign(tangent @ axis)
    return float(np.sum(mu * fn - along))


def test_the_reserve_rule_in_numbers():
    """m g (1/margin - 1) = r (lag + delay) at the nominal load (controller.contact_qp)."""
    from controller.observer import ramp_lag

    r_lag = PRM.disturbance_rate * (ramp_lag() + PRM.command_delay)
    assert PRM.reserve == pytest.approx(r_lag, rel=1e-12)
    assert PRM.mass * 9.81 * (1 / PRM.margin - 1) == pytest.approx(r_lag, rel=1e-12)
    assert PRM.reserve == pytest.approx(1.5247, abs=1e-4) and PRM.margin == \
        pytest.approx(0.6431, abs=1e-4)


@pytest.mark.parametrize("load", [0.2, 1.0, 2.747, 4.0, 6.0])
def test_the_grip_keeps_the_reserve_at_any_load(load):
    """Below the nominal load the absolute reserve R decides, above it the margin does."""
    z = np.array([0.0, 0.0, 1.0])
    res = DAQP.solve(load * z, GRASP)
    assert not res.saturated
    up = _reserve_along(res.forces, z, PRM.mu)  # more load along +z before slip
    expected = max(PRM.reserve, load * (1 / PRM.margin - 1))
    assert up == pytest.approx(expected, rel=1e-6)


def test_without_the_absolute_reserve_a_light_load_relaxes_the_grip():
    light = ContactQP(ContactQPParams(reserve=0.0, fallback=None))
    z = np.array([0.0, 0.0, 1.0])
    res = light.solve(0.5 * z, GRASP)
    assert _reserve_along(res.forces, z, PRM.mu) == pytest.approx(
        0.5 * (1 / PRM.margin - 1), rel=1e-6)
