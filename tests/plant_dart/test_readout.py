"""The lean read-out against the reference one (tests/plant_dart/reference_plant.py), step by
step with the same commands: what reaches DART and what the controller reads are bit for bit
the reference's, the ground truth that only judges a run agrees to 1e-12."""

import numpy as np
import pytest

from plant_dart.frames import quat_wxyz as lean_quat
from plant_dart.plant import INPUTS, OUTPUTS, Plant

from .reference_plant import ReferencePlant
from .reference_plant import _quat_wxyz as reference_quat

#: outputs a law reads, and the state of the DART world: bit-identical (a last-bit change in
#: either would feed back into the physics)
EXACT = ("q_l", "q_r", "qd_meas_l", "qd_meas_r", "ft_l", "ft_r", "box_pose_cam", "box_pos",
         "box_quat", "box_twist", "pad_slide_l", "pad_slide_r", "pad_tilt_l", "pad_tilt_r",
         "dropped", "external_force", "added_mass")
PUSHES = [
    {"type": "force", "direction": [0.0, 0.0, -1.0], "magnitude": 2.0, "start": 0.05,
     "duration": 0.1, "ramp": 0.02, "frame": "box"},
    {"type": "force", "direction": [1.0, 0.0, 0.0], "magnitude": 1.5, "start": 0.12,
     "duration": 0.1, "ramp": 0.02, "frame": "world"},
    {"type": "mass", "mass": 0.05, "start": 0.1, "offset": [0.01, 0.0, 0.0]},
    {"type": "ft_dropout", "side": "left", "start": 0.2, "duration": 0.02},
    {"type": "camera_loss", "start": 0.15, "duration": 0.03},
]
NOISE = {"ft_force_noise": 0.02, "ft_torque_noise": 0.001, "camera_noise": 2e-4,
         "encoder_noise": 1e-5, "ft_bias": (0.1, 0.0, -0.05, 0.0, 0.001, 0.0)}
CASES = {
    "held, pushed": ({"pad_preload": 10.0, "table": False, "events": PUSHES, **NOISE}, 1e-3),
    "fbf, two substeps": ({"pad_preload": 10.0, "table": False, "lcp_solver": "fbf",
                           "substeps": 2, "events": PUSHES[:2], **NOISE}, 2e-3),
    "slips and drops": ({"pad_preload": 3.0, "table": False, "drop_slip": 0.002}, 1e-3),
    "on the table": ({"pad_preload": 6.0, "ft_rate": 500.0, **NOISE}, 1e-3),
}


def commands(k: int) -> dict:
    """Joint velocity commands that move the arms (and now and then exceed the limits)."""
    w = np.array([0.3, -0.2, 0.25, 0.1, -0.15, 0.2, -0.1])
    a = 0.05 * np.sin(2 * np.pi * k / 80.0 + np.arange(7))
    big = 3.0 if k % 97 == 0 else 0.0
    return {"qd_l": a * w + big, "qd_r": -a * w[::-1]}


def plants(params: dict) -> tuple:
    """The lean plant and the reference, reset with the same seed."""
    new, ref = Plant(params), ReferencePlant(params)
    new.reset(7)
    ref.reset(7)
    return new, ref


def same_run(new, ref, dt: float, steps: int):
    """Step both plants with the same commands; yield their outputs, from the start's on."""
    yield new.read(), ref.read()
    for k in range(steps):
        cmd = commands(k)
        yield new.step(cmd, dt), ref.step(cmd, dt)


@pytest.mark.parametrize("case", CASES)
def test_lean_outputs_equal_the_reference_ones(case):
    params, dt = CASES[case]
    dropped = False
    new, ref = plants(params)
    for a, b in same_run(new, ref, dt, 250):
        assert set(a) == set(OUTPUTS) == set(b)
        for name in OUTPUTS:
            assert a[name].shape == b[name].shape == (OUTPUTS[name][0],), name
            if name in EXACT:
                np.testing.assert_array_equal(a[name], b[name], err_msg=name)
            else:
                np.testing.assert_allclose(a[name], b[name], rtol=0, atol=1e-12, err_msg=name)
        dropped = dropped or a["dropped"][0] == 1
    assert (new.clipped, new.limit_hits, new.dropped_at) == (ref.clipped, ref.limit_hits,
                                                             ref.dropped_at)
    assert new.clipped > 0
    assert dropped == (case == "slips and drops")


def test_reruns_are_bit_identical():
    params, dt = CASES["held, pushed"]
    runs = [[a for a, _b in same_run(*plants(params), dt, 120)] for _ in range(2)]
    for x, y in zip(*runs, strict=True):
        for name in OUTPUTS:
            np.testing.assert_array_equal(x[name], y[name], err_msg=name)


def test_outputs_are_never_touched_once_returned():
    """The master keeps the plant's outputs as they are: none changes in later steps (a held
    reading, the camera's frame say, may be the same array from step to step)."""
    pl = Plant(CASES["held, pushed"][0])
    hold = {k: np.zeros(7) for k in INPUTS}
    outs = [pl.read()] + [pl.step(hold) for _ in range(30)]
    kept = [{k: v.copy() for k, v in o.items()} for o in outs]
    for _ in range(30):
        pl.step(hold)
    for o, k in zip(outs, kept, strict=True):
        for name in OUTPUTS:
            np.testing.assert_array_equal(o[name], k[name], err_msg=name)


def test_quaternions_are_bit_for_bit_the_reference_ones():
    """Shepperd's method in scalars against the numpy one, on rotations that take each of
    its four branches (the largest of trace, R_xx, R_yy, R_zz)."""
    rng = np.random.default_rng(3)
    qs = np.vstack([rng.normal(size=(400, 4)), np.eye(4), [[0.0, 1.0, 1.0, 0.0]]])
    seen = set()
    for q in qs / np.linalg.norm(qs, axis=1)[:, None]:
        w, x, y, z = q
        R = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                      [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                      [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])
        seen.add(int(np.argmax([np.trace(R), *np.diag(R)])))
        np.testing.assert_array_equal(lean_quat(R.tolist()), reference_quat(R))
    assert seen == {0, 1, 2, 3}


@pytest.mark.parametrize("cmd, match", [
    ({"qd_l": np.zeros(7), "qd_r": np.array([0, 0, 0, np.inf, 0, 0, 0])}, "qd_r.*NaN or inf"),
    ({"qd_l": [0.0] * 7, "qd_r": np.zeros(7), "qd_x": np.zeros(7)}, "unknown.*qd_x"),
    ({"qd_l": np.zeros((7, 1)), "qd_r": np.zeros(7)}, "qd_l.*7 values"),
    ({}, "qd_l.*missing"),
])
def test_bad_commands_keep_their_clear_errors(cmd, match):
    with pytest.raises(ValueError, match=match):
        Plant().step(cmd)


def test_commands_as_lists_and_beyond_the_limits_are_taken_and_clipped():
    """As lists or arrays, far beyond the speed limits or just beyond: the same clipped
    commands, the same steps as the reference's."""
    new, ref = Plant(), ReferencePlant()
    cmd = {"qd_l": [0.1, -9.0, 0.0, 50.0, 0.0, 0.0, 0.2], "qd_r": [0] * 7}
    huge = {"qd_l": [0.1, -1e308, 0.0, 1e308, 0.0, 0.0, 0.2], "qd_r": np.zeros(7)}
    for _ in range(3):
        a, b = new.step(huge), ref.step({k: np.asarray(v, float) for k, v in cmd.items()})
        np.testing.assert_array_equal(a["qd_meas_l"], b["qd_meas_l"])
    assert new.clipped == ref.clipped == 6


def test_a_restored_state_continues_from_the_restored_joints():
    """After set_state the springs start from the restored joints, not from those the plant
    read at its last step: two restores of one state continue bit for bit alike, and as the
    run went on from the save up to the collision detector's round-off (get_state)."""
    pl = Plant(CASES["held, pushed"][0])
    for k in range(40):
        pl.step(commands(k))
    state = pl.get_state()
    runs = []
    for _ in range(3):
        runs.append([pl.step(commands(40 + k)) for k in range(30)])
        pl.set_state(state)
    for a, b, c in zip(*runs, strict=True):
        for name in EXACT:
            np.testing.assert_array_equal(b[name], c[name], err_msg=name)
        np.testing.assert_allclose(a["box_pos"], b["box_pos"], rtol=0, atol=1e-9)
        np.testing.assert_allclose(a["pad_slide_l"], b["pad_slide_l"], rtol=0, atol=1e-9)
