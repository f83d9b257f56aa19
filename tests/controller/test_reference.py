"""The clamped ramp reference and chained ramps."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from controller.reference import Ramp, RampSum
from controller.reference_casadi import reference_preview_function, reference_sample_function


def test_ramp_is_clamped_per_axis_and_previewed():
    r = Ramp((0.3, 0.0, 0.3), (0.72, 0.0, 0.35), (0.4, 0.0, 0.1), t0=1.0)
    p, v = r.sample(0.5)
    np.testing.assert_allclose(p, [0.3, 0.0, 0.3])
    np.testing.assert_allclose(v, 0)
    p, v = r.sample(1.25)
    np.testing.assert_allclose(p, [0.4, 0.0, 0.325])
    np.testing.assert_allclose(v, [0.4, 0.0, 0.1])
    p, v = r.sample(2.0)  # z stopped at 1.5 s, x at 2.05 s
    np.testing.assert_allclose(p, [0.7, 0.0, 0.35])
    np.testing.assert_allclose(v, [0.4, 0.0, 0.0])
    prev = r.preview(1.0, 10, 0.1)
    assert prev.shape == (11, 6)
    np.testing.assert_allclose(prev[3, :3], r.sample(1.3)[0])


def test_ramps_add_into_a_lift_then_a_transport():
    lift = Ramp((0, 0, 0), (0, 0, 0.02), (0, 0, 0.02 / 0.7), 0.3)
    move = Ramp((0.3, 0, 0.3), (0.72, 0, 0.35), (0.4, 0, 0.1), 1.0)
    path = RampSum((0.3, 0.0, 0.3), (lift, move))
    np.testing.assert_allclose(path.sample(1.0)[0], [0.3, 0.0, 0.32])
    np.testing.assert_allclose(path.sample(0.65)[1], [0.0, 0.0, 0.02 / 0.7])
    np.testing.assert_allclose(path.sample(3.0)[0], [0.72, 0.0, 0.37])


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(-0.5, 0.5), min_size=6, max_size=6),
       st.lists(st.one_of(st.just(0.0), st.floats(0.01, 0.5)), min_size=3, max_size=3),
       st.sampled_from([0.0, 0.3, 1.0, 4.0]), st.floats(0.2, 2.0),
       st.sampled_from([0.0, 0.01, -0.02]), st.floats(0.0, 0.15))
def test_the_casadi_ramp_with_its_parameters_as_inputs_equals_the_numpy_ramp(
        ends, speed, accel, t0, lift, lift_start):
    start, end = tuple(ends[:3]), tuple(ends[3:])
    transport = Ramp(start, end, tuple(speed), t0, accel)
    if lift == 0.0:
        path = transport
    else:
        T, D = t0 - lift_start, abs(lift)
        v = D / T if accel == 0 else (accel * T - np.sqrt(max((accel * T) ** 2
                                                               - 4 * accel * D, 0.0))) / 2
        path = RampSum(start, (Ramp((0, 0, 0), (0, 0, lift), (0, 0, v), lift_start, accel),
                               transport))
    prm = [start, end, speed, t0, accel, lift, lift_start]
    sample, preview = reference_sample_function(), reference_preview_function(10)
    for t in np.linspace(0.0, t0 + 3.0, 23):
        p, v = (np.array(x).ravel() for x in sample(t, *prm))
        p_np, v_np = path.sample(t)
        np.testing.assert_allclose(p, p_np, rtol=0, atol=1e-12)
        np.testing.assert_allclose(v, v_np, rtol=0, atol=1e-12)
    x = np.array(preview(0.7, 0.1, *prm)).ravel()
    np.testing.assert_allclose(x, path.preview(0.7, 10, 0.1).reshape(-1), rtol=0, atol=1e-12)
