"""The mean wrench over a window (controller.wrench_window): the mean against closed forms,
white noise's std against 1/sqrt(n), the window's validation, and a constant wrench averaged
giving the one-sample estimate."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from controller.contact_estimation import estimate_cylinder_contact
from controller.wrench_window import WrenchWindow, mean_wrench, window_samples

finite = st.floats(-1e3, 1e3, allow_nan=False)


@settings(max_examples=60, deadline=None)
@given(n=st.integers(1, 500), c=st.lists(finite, min_size=6, max_size=6),
       d=st.lists(st.floats(-10, 10), min_size=6, max_size=6))
def test_the_mean_of_an_arithmetic_sequence_is_its_midpoint(n, c, d):
    """Samples c + k d, k = 0 .. n-1: their mean is c + (n - 1)/2 d."""
    c, d = np.array(c), np.array(d)
    w = c + np.arange(n)[:, None] * d
    expect = c + 0.5 * (n - 1) * d
    scale = np.abs(c) + n * np.abs(d) + 1.0
    np.testing.assert_allclose(mean_wrench(w), expect, rtol=0, atol=1e-12 * scale.max())


def test_the_mean_of_two_known_windows():
    np.testing.assert_array_equal(mean_wrench([[1, 2], [3, 6]]), [2.0, 4.0])
    np.testing.assert_array_equal(mean_wrench([[1.5, -2.0, 0.25]]), [1.5, -2.0, 0.25])


@settings(max_examples=60, deadline=None)
@given(w=st.lists(finite, min_size=6, max_size=6), n=st.integers(1, 2000))
def test_a_constant_wrench_averages_to_itself_bit_for_bit(w, n):
    assert np.array_equal(mean_wrench(np.tile(w, (n, 1))), np.array(w, float))


@pytest.mark.parametrize("n", [1, 4, 16, 100])
def test_white_noise_std_falls_as_one_over_sqrt_n(n):
    """2000 windows of n samples of unit white noise on 6 channels: the std of the window
    means is 1/sqrt(n) within 3 % (12 000 means: the std's standard error is 0.65 %)."""
    rng = np.random.default_rng(20230 + n)
    means = np.array([mean_wrench(rng.normal(0.0, 1.0, (n, 6))) for _ in range(2000)])
    assert means.std() == pytest.approx(1.0 / np.sqrt(n), rel=0.03)
    assert np.abs(means.mean(axis=0)).max() < 4 / np.sqrt(2000 * n)


def test_the_window_is_a_whole_number_of_the_sensors_samples():
    assert window_samples(0.0, 100.0) == 1  # one raw sample
    assert window_samples(0.01, 100.0) == 1
    assert window_samples(0.1, 100.0) == 10  # 0.1 * 100 = 10.000000000000002
    assert window_samples(1, 100) == 100
    assert window_samples(10.0, 100.0) == 1000
    assert window_samples(0.003, 1000.0) == 3


@pytest.mark.parametrize("window, rate, match", [
    (0.105, 100.0, "window must be a whole number of the sensor's samples"),
    (0.005, 100.0, "window must be a whole number"),
    (-0.1, 100.0, "window must be a finite time >= 0"),
    (float("nan"), 100.0, "window must be"),
    (float("inf"), 100.0, "window must be"),
    (True, 100.0, "window must be"),
    ("1", 100.0, "window must be"),
    (1.0, 0.0, "sensor_rate must be a positive rate"),
    (1.0, -100.0, "sensor_rate"),
    (1.0, float("nan"), "sensor_rate"),
])
def test_bad_windows_and_rates_are_refused_by_name(window, rate, match):
    with pytest.raises(ValueError, match=match):
        window_samples(window, rate)


def test_the_parameter_names_in_the_error_are_the_callers():
    with pytest.raises(ValueError, match="^ft_window must"):
        window_samples(0.015, 100.0, name="ft_window")
    with pytest.raises(ValueError, match="^ft_rate must"):
        window_samples(1.0, 0.0, rate_name="ft_rate")


def test_bad_samples_are_refused():
    for bad in ([], [[np.nan] * 6], np.zeros(6), np.zeros((0, 6))):
        with pytest.raises(ValueError, match="mean_wrench"):
            mean_wrench(bad)


def test_the_window_keeps_the_last_n_samples():
    rng = np.random.default_rng(5)
    samples = rng.normal(size=(23, 6))
    win = WrenchWindow(7)
    with pytest.raises(ValueError, match="no sample"):
        win.mean()
    for k, s in enumerate(samples):
        win.push(s)
        held = samples[max(0, k - 6):k + 1]
        np.testing.assert_array_equal(win.samples(), held)
        np.testing.assert_allclose(win.mean(), held.sum(axis=0) / len(held), rtol=0,
                                   atol=1e-14)
        assert win.full == (k >= 6)
    other = WrenchWindow(7)
    other.set_state(win.state())
    np.testing.assert_array_equal(other.mean(), win.mean())
    with pytest.raises(ValueError, match="n must be"):
        WrenchWindow(0)


def test_a_windowed_constant_wrench_gives_the_one_sample_contact():
    """Noise-free constant wrench: the estimate from the window's mean is the one-sample
    estimate (eq. 6-27), exactly."""
    P, F = np.array([0.03, -0.04, 0.12]), np.array([-1.0, 2.5, 0.3])
    M = np.cross(P, F)
    w = np.concatenate([F, M])
    one = estimate_cylinder_contact(w[:3], w[3:], 0.05)
    avg = mean_wrench(np.tile(w, (100, 1)))
    many = estimate_cylinder_contact(avg[:3], avg[3:], 0.05)
    assert one.in_contact and one.case == 1
    np.testing.assert_array_equal(many.point, one.point)
    np.testing.assert_allclose(one.point, P, atol=1e-12)
