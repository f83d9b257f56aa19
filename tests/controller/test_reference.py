"""The clamped ramp reference and chained ramps."""

import numpy as np

from controller.reference import Ramp, RampSum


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
