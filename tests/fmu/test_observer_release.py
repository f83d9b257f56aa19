"""The observer component's release rule on the table (fmu/components/observer.py): the box
at rest, so the vertical estimate is the F/T's balance, one-sided; nothing horizontal."""

import numpy as np
import pytest

from fmu.components.observer import TOOL_MASS, ObserverComponent

G = 9.81
POSE = np.array([0.3, 0.0, 0.3, 1.0, 0.0, 0.0, 0.0])


def _observer(**params):
    c = ObserverComponent()
    c.setup(params)
    c.initialize()
    return c


def _hold(c, f_applied, pose=POSE, steps=20):
    for k in range(steps):
        c.set_inputs({"box_pose": pose, "f_applied": np.asarray(f_applied, float)})
        c.do_step(k * 1e-3, 1e-3)
    return c.get_outputs()


@pytest.mark.parametrize("lift,expected", [(4.0, -(4.0 - 0.28 * G)), (2.0, 0.0),
                                           (0.28 * G, 0.0)])
def test_on_the_table_the_estimate_is_the_load_the_pads_lack(lift, expected):
    """Pads carrying 4 N of a box modelled at 0.28 kg (2.75 N) that stays down: the box is
    at least 4 N heavy, f_e,z = -(4 - 2.75) N at once; carrying less: 0 (table support)."""
    out = _hold(_observer(), [0.5, 0.0, lift])  # 0.5 N sideways: the table's friction
    assert out["released"][0] == 0.0
    np.testing.assert_allclose(out["f_e_world"], [0.0, 0.0, expected], rtol=0, atol=1e-12)


def test_the_camera_rule_learns_nothing_before_the_release():
    out = _hold(_observer(release_rule="camera"), [0.0, 0.0, 4.0])
    np.testing.assert_array_equal(out["f_e_world"], np.zeros(3))


def test_after_the_release_eq_7_runs_from_the_one_sided_estimate():
    """Once the camera sees the box 6 mm up, the NESO integrates from where the rule left
    z3 (no jump): the first released step moves the estimate by one step of eq. 7 only,
    m h beta3 e / delta^(1 - alpha2) with e = 6 mm in fal's linear zone (Table I's gains)."""
    c = _observer()
    held = _hold(c, [0.0, 0.0, 4.0])["f_e_world"][2]
    up = POSE.copy()
    up[2] += 0.006
    c.set_inputs({"box_pose": up, "f_applied": np.array([0.0, 0.0, 4.0])})
    c.do_step(0.02, 1e-3)
    out = c.get_outputs()
    assert out["released"][0] == 1.0
    step = (0.28 + TOOL_MASS) * 1e-3 * 100.0 * 0.006 / 0.1 ** 0.75
    # to 1 %: the rule's first step (z3 set before z2 saw it) leaves z1 some 20 um off
    assert out["f_e_world"][2] - held == pytest.approx(step, rel=0.01)


def test_a_bad_release_rule_is_named():
    with pytest.raises(ValueError, match="release_rule"):
        _observer(release_rule="sometimes")


def test_on_the_commanded_force_the_rule_is_the_cameras():
    """The paper-literal wiring has no measured force to read the load off: the MPC's own
    command would come back as a load, so nothing is learnt before the release."""
    out = _hold(_observer(force_input="commanded"), [0.0, 0.0, 4.0])
    np.testing.assert_array_equal(out["f_e_world"], np.zeros(3))
