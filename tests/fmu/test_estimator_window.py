"""The estimator component's averaging window: its validation, a constant wrench giving the
one-sample estimate, and a window of two alternating wrenches giving the one-sample
estimate of their mean (the closed form of the window's mean), state included."""

import numpy as np
import pytest

from controller.box_model import GRAVITY
from fmu.components import EstimatorComponent

Q = {"q_l": np.zeros(7), "q_r": np.zeros(7)}


def make(**params):
    est = EstimatorComponent()
    est.setup(params)
    est.initialize()
    return est


def wrenches(est, squeeze=6.0, weight=2.0, shift=0.0):
    """Sensor-frame wrenches of both pads holding a load: in the world each pad pushes
    ``squeeze`` N inwards (along y) and carries half of ``weight`` N, its centre of pressure
    ``shift`` m along the pad face."""
    out = {}
    for s, sign in (("l", -1.0), ("r", 1.0)):
        R = est.arms.sensor(s, Q[f"q_{s}"])[:3, :3]
        F = R.T @ np.array([0.0, sign * squeeze, -0.5 * weight])
        r = np.array([shift, 0.0, est.arms.pad_offset])
        out[f"ft_{s}"] = np.concatenate([F, np.cross(r, F)])
    return out


def step(est, inputs, k, h=1e-3):
    est.set_inputs({**Q, **inputs})
    est.do_step(k * h, h)
    return {n: np.array(v, float) for n, v in est.get_outputs().items()}


def test_a_constant_wrench_gives_the_one_sample_estimate_exactly():
    one, avg = make(), make(window=0.01)  # 10 samples at 1 kHz
    w = wrenches(one)
    for k in range(25):
        a, b = step(one, w, k), step(avg, w, k)
        for name in a:
            np.testing.assert_array_equal(a[name], b[name])
    assert a["mass"][0] > 0


def test_the_window_estimates_the_mean_of_its_samples():
    """Two wrenches alternating every sample, a window of 4 samples: once full, the estimate
    is the one-sample estimate of (w1 + w2) / 2, and a restored state repeats the steps."""
    avg, ref = make(window=0.004), make()
    w1, w2 = wrenches(avg, 6.0, 2.0, 0.01), wrenches(avg, 8.0, 3.0, -0.02)
    mean = {k: 0.5 * (w1[k] + w2[k]) for k in w1}
    expect = step(ref, mean, 0)
    assert expect["mass"][0] == pytest.approx(2.5 / np.linalg.norm(GRAVITY), rel=1e-12)  # 2.5 N
    seq = [w1, w2] * 6
    for k, w in enumerate(seq[:4]):
        got = step(avg, w, k)
    for name, v in expect.items():
        np.testing.assert_allclose(got[name], v, rtol=1e-12, atol=1e-12)
    saved = avg.get_state()
    later = [step(avg, w, 4 + k) for k, w in enumerate(seq[4:])]
    avg.set_state(saved)
    again = [step(avg, w, 4 + k) for k, w in enumerate(seq[4:])]
    for a, b in zip(later, again, strict=True):
        for name in a:
            np.testing.assert_array_equal(a[name], b[name])
    # a one-sample estimator sees w1 or w2, not their mean
    assert abs(step(ref, w2, 0)["mass"][0] - expect["mass"][0]) > 0.01


@pytest.mark.parametrize("params, match", [
    ({"window": 0.0015}, "estimator parameter window must be a whole number"),
    ({"window": -0.01}, "estimator parameter window must be a finite time"),
    ({"sensor_rate": 0.0}, "estimator parameter sensor_rate must be a positive rate"),
    ({"window": 0.015, "sensor_rate": 100.0}, "window must be a whole number"),
])
def test_bad_windows_are_refused_by_name(params, match):
    with pytest.raises(ValueError, match=match):
        make(**params)


def test_a_step_that_is_not_whole_samples_is_refused():
    est = make(window=0.01, sensor_rate=100.0)
    with pytest.raises(ValueError, match="sensor_rate"):
        step(est, wrenches(est), 0, h=1e-3)  # 0.1 sample
    step(est, wrenches(est), 0, h=0.01)  # one sample


@pytest.mark.parametrize("version", [2, 3])
def test_the_fmus_state_carries_the_windows_samples(fmus, version):
    """The estimator FMU with a window of 5 samples, fed a wrench that changes every step:
    saved mid-run, 8 steps on, restored (from the state and from its serialized bytes, in
    this instance and in one restored before anything was computed), the same 8 steps
    repeat bit for bit. The window's samples are what is restored: an instance that starts
    at the save point with an empty window gives other estimates until its window has
    refilled, and every FMU run gives the in-process component's outputs."""
    import json

    from fixtures.fmi_host import Host

    ref = make(window=0.005)
    seq = [wrenches(ref, 6.0 + 0.3 * k, 2.0 + 0.1 * (k % 3), 0.004 * (k % 5 - 2))
           for k in range(20)]
    k0 = 7
    sizes = {"contact_l": 3, "contact_r": 3, "mass": 1, "cog_xy": 2}
    outs = [f"{n}[{i + 1}]" if size > 1 else n for n, size in sizes.items()
            for i in range(size)]
    names = ("contact_l", "contact_r", "mass", "cog_xy")
    expect = np.array([np.concatenate([o[n] for n in names])
                       for o in (step(ref, w, k) for k, w in enumerate(seq))])

    def run(host, ks):
        rows = []
        for k in ks:
            host.set({f"{n}[{i + 1}]": x for n, v in {**Q, **seq[k]}.items()
                      for i, x in enumerate(v)})
            host.step(k * 1e-3, 1e-3)
            rows.append(host.get(outs))
        return np.array(rows)

    def start(name, restore=None):
        host = Host(fmus[version] / "estimator.fmu", name)
        host.enter_initialization()
        host.set({"window": 0.005})
        if restore is not None:
            host.set_state(host.deserialize(restore))
        host.fmu.exitInitializationMode()
        return host

    host = start("saved")
    before = run(host, range(k0))
    state = host.get_state()
    blob = host.serialize(state)
    saved = json.loads(blob.decode("utf-8"))["component"]["law"]["l"]["samples"]
    assert saved["shape"] == [5, 6]  # the window's samples, as an array
    first = run(host, range(k0, 20))
    host.set_state(state)
    again = run(host, range(k0, 20))
    host.set_state(host.deserialize(blob))
    third = run(host, range(k0, 20))
    other = start("other", blob)
    moved = run(other, range(k0, 20))
    fresh = start("fresh")
    empty = run(fresh, range(k0, 20))
    for x in (host, other, fresh):
        x.free()
    np.testing.assert_array_equal(np.vstack([before, first]), expect)
    for rows in (again, third, moved):
        np.testing.assert_array_equal(rows, first)
    assert not np.allclose(empty[:4], first[:4], rtol=0, atol=1e-9)  # an empty window differs
    np.testing.assert_array_equal(empty[5:], first[5:])  # until it holds the same 5 samples
