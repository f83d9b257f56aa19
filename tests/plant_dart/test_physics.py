"""The physics the experiments rest on, in the full two-arm scene."""

import numpy as np
import pytest

from plant_dart.plant import Plant

M, MU, G = 0.28, 0.18, 9.81
N_STAR = M * G / (2 * MU)
HOLD = {"qd_l": np.zeros(7), "qd_r": np.zeros(7)}


def run(params, seconds):
    pl = Plant(params)
    out = [pl.step(HOLD) for _ in range(int(round(seconds / 1e-3)))]
    return pl, out


def test_box_held_above_the_slip_threshold():
    _, out = run({"pad_preload": 1.1 * N_STAR, "table": False}, 1.2)
    z = np.array([o["box_pos"][2] for o in out])
    assert abs(z[-1] - z[199]) < 1e-4  # less than 0.1 mm in 1 s after settling
    assert out[-1]["dropped"][0] == 0


def test_box_slides_below_the_threshold_with_the_coulomb_acceleration():
    N = 0.9 * N_STAR
    _, out = run({"pad_preload": N, "table": False}, 0.2)
    t = np.arange(1, len(out) + 1) * 1e-3
    vz = np.array([o["box_twist"][2] for o in out])
    # Normal force of each pad as the contacts report it (DART's contact softness lets it
    # build up over the first ~0.2 s towards the preload).
    Nt = np.array([0.5 * abs(o["pad_force_l"][1]) + 0.5 * abs(o["pad_force_r"][1]) for o in out])
    sel = t > 0.05
    assert np.all(Nt[sel] > 0.9 * N) and np.all(Nt[sel] < 1.01 * N)
    dv = vz[sel][-1] - vz[sel][0]
    expected = np.trapezoid(-(G - 2 * MU * Nt[sel] / M), t[sel])
    assert dv < 0
    assert dv == pytest.approx(expected, rel=0.03)


def test_sensors_carry_the_weight_and_see_an_added_100_g():
    params = {"pad_preload": 15.0, "table": False,
              "events": [{"type": "mass", "mass": 0.1, "start": 0.5}]}
    pl = Plant(params)

    def vertical():
        total = 0.0
        for s in ("l", "r"):
            R = pl.sensor_pose(s)[:3, :3]
            total += (R @ pl.read()[f"ft_{s}"][:3])[2]
        return -total  # the box pushes the tools down

    for _ in range(400):
        pl.step(HOLD)
    before = vertical()
    for _ in range(600):
        pl.step(HOLD)
    after = vertical()
    assert before == pytest.approx(M * G, rel=0.01)
    assert after - before == pytest.approx(0.1 * G, rel=0.01)


def test_same_seed_same_outputs_and_other_seeds_other_noise():
    params = {"pad_preload": 10.0, "ft_force_noise": 0.05, "ft_torque_noise": 0.002,
              "camera_noise": 0.001}
    a, b, c = Plant(params), Plant(params), Plant(params)
    a.reset(3)
    b.reset(3)
    c.reset(4)
    for _ in range(50):
        oa, ob, oc = a.step(HOLD), b.step(HOLD), c.step(HOLD)
    for k in oa:
        np.testing.assert_array_equal(oa[k], ob[k])
    assert not np.array_equal(oa["ft_l"], oc["ft_l"])


def test_commands_beyond_the_velocity_limits_are_clipped_and_counted():
    pl = Plant({"pad_preload": 5.0})
    cmd = {"qd_l": np.full(7, 5.0), "qd_r": np.zeros(7)}
    out = pl.step(cmd, 0.002)
    assert pl.clipped == 7  # counted once per command
    assert np.all(np.abs(out["qd_meas_l"]) <= np.array([1.39] * 4 + [1.22] * 3) + 1e-6)


def test_fbf_solver_keeps_the_slip_threshold():
    """The FBF option gives the same vertical slip threshold as Dantzig's boxed LCP."""
    _, held = run({"pad_preload": 1.1 * N_STAR, "table": False, "lcp_solver": "fbf"}, 1.2)
    z = np.array([o["box_pos"][2] for o in held])
    assert abs(z[-1] - z[199]) < 1e-4
    _, slid = run({"pad_preload": 0.9 * N_STAR, "table": False, "lcp_solver": "fbf"}, 0.2)
    assert slid[-1]["box_pos"][2] < slid[0]["box_pos"][2] - 5e-3


@pytest.mark.parametrize("solver, holds", [("dantzig", True), ("fbf", False)])
def test_a_diagonal_load_tells_the_friction_pyramid_from_the_cone(solver, holds):
    """Weight plus an equal horizontal push: a tangential load of sqrt(2) m g at 45 degrees.
    With 2 mu N = 1.2 m g, Dantzig's box (each axis up to mu N) holds it, the isotropic cone
    (|f_t| <= mu N) does not."""
    N = 1.2 * M * G / (2 * MU)
    push = {"type": "force", "direction": [1.0, 0.0, 0.0], "magnitude": M * G, "start": 0.3,
            "duration": 5.0, "ramp": 0.0, "frame": "world"}
    _, out = run({"pad_preload": N, "table": False, "lcp_solver": solver, "events": [push]}, 1.0)
    moved = np.linalg.norm(out[-1]["box_pos"] - out[299]["box_pos"])
    if holds:
        assert moved < 2e-3  # the pads' shear springs only (0.7 mm)
    else:
        assert moved > 0.05


def test_unknown_solver_is_named():
    with pytest.raises(ValueError, match="lcp_solver"):
        Plant({"lcp_solver": "pgs"})
