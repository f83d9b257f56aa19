"""The engine-neutral sensors against closed forms: a sensor at rate r stepped every h takes
sample k at the first step at or after k / r and holds it; bias and noise are added as
w + b + s z with z the generator's standard normals; a frame is available latency after its
capture; a dropout holds or zeros the output and draws as without it."""

from dataclasses import dataclass

import numpy as np

from sensors import Camera, ForceTorqueSensor


@dataclass
class Fault:
    start: float
    end: float
    value: str = "hold"

    def active(self, t: float) -> bool:
        return self.start <= t < self.end


def _wrench(t: float) -> list:
    return [t, 2 * t, -t, 0.5, t * t, 1.0]


def _run_ft(sensor, times, rng):
    out = []
    for t in times:
        if sensor.due(t):
            sensor.take(_wrench(t), rng)
        out.append(sensor.output(t).copy())
    return out


def test_ft_samples_at_its_rate_and_holds_between_samples():
    times = [k * 1e-3 for k in range(20)]
    sensor = ForceTorqueSensor(250.0, bias=(1.0, 0, 0, 0, 0, -2.0))
    out = _run_ft(sensor, times, np.random.default_rng(0))
    for k in range(len(times)):
        sampled = times[4 * (k // 4)]  # 250 Hz at 1 ms steps: every 4th step
        want = np.array(_wrench(sampled)) + [1.0, 0, 0, 0, 0, -2.0]
        np.testing.assert_array_equal(out[k], want)


def test_ft_noise_is_the_scaled_standard_normals_of_the_generator():
    sensor = ForceTorqueSensor(1000.0, force_noise=0.5, torque_noise=0.01)
    out = _run_ft(sensor, [0.0, 1e-3], np.random.default_rng(4))
    z = np.random.default_rng(4).normal(0.0, 1.0, (2, 6))
    scale = np.array([0.5, 0.5, 0.5, 0.01, 0.01, 0.01])
    for k, t in enumerate((0.0, 1e-3)):
        np.testing.assert_allclose(out[k], np.array(_wrench(t)) + scale * z[k], rtol=0,
                                   atol=1e-15)


def test_ft_dropout_holds_then_zeros_and_keeps_the_random_stream():
    times = [k * 1e-3 for k in range(12)]
    faults = [Fault(3e-3, 6e-3, "hold"), Fault(8e-3, 10e-3, "zero")]
    plain = _run_ft(ForceTorqueSensor(1000.0, force_noise=0.1), times, np.random.default_rng(1))
    faulty = _run_ft(ForceTorqueSensor(1000.0, force_noise=0.1, dropouts=faults), times,
                     np.random.default_rng(1))
    for k in range(12):
        if 3 <= k < 6:
            np.testing.assert_array_equal(faulty[k], plain[2])  # the output before it
        elif 8 <= k < 10:
            np.testing.assert_array_equal(faulty[k], np.zeros(6))
        else:
            np.testing.assert_array_equal(faulty[k], plain[k])


def test_camera_frames_arrive_latency_after_capture_and_lost_ones_never():
    h, rate, latency = 1e-3, 100.0, 0.025
    cam = Camera(rate, latency=latency, losses=[Fault(0.0395, 0.0405)])  # frame 4 lost
    rng = np.random.default_rng(0)
    got = []
    for k in range(80):
        t = k * h
        pos = np.array([t, 0.0, 0.0])
        got.append(cam.frame(t, pos, [1.0, 0.0, 0.0, 0.0], rng)[0])
    for k in range(80):
        t = k * h
        # the newest frame j (captured at j / rate) available by t, frame 0 from the start
        avail = [j for j in range(8) if j == 0 or j / rate + latency <= t + 1e-12]
        avail = [j for j in avail if j != 4]
        assert got[k] == max(avail) / rate, (k, got[k])


def test_camera_noise_is_the_generator_draw_on_the_position_only():
    cam = Camera(30.0, noise=0.01)
    frame = cam.frame(0.0, np.array([1.0, 2.0, 3.0]), [0.0, 1.0, 0.0, 0.0],
                      np.random.default_rng(9))
    z = np.random.default_rng(9).normal(0.0, 0.01, 3)
    np.testing.assert_array_equal(frame, np.concatenate([[1.0, 2.0, 3.0] + z,
                                                         [0.0, 1.0, 0.0, 0.0]]))
