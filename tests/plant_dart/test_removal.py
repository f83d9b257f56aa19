"""Mass events that remove weights: which masses leave (most recent first, in part), the
errors, and the box's mass, centre of mass and inertia against the composition of point
masses computed about the origin."""

import numpy as np
import pytest

from plant_dart.events import parse_events
from plant_dart.plant import Plant

HOLD = {"qd_l": np.zeros(7), "qd_r": np.zeros(7)}


def _skew2(x):
    """|x|^2 E - x x^T: the inertia of a unit point mass at x about the origin."""
    x = np.asarray(x, float)
    return (x @ x) * np.eye(3) - np.outer(x, x)


def composite(body, points):
    """Mass, centre and inertia about the centre of a body (m, c, I about c) and point
    masses (m_k, c_k), summed about the origin and then moved to the centre."""
    m, c, I = body
    J = I + m * _skew2(c)
    M, first = m, m * np.asarray(c, float)
    for mk, ck in points:
        J = J + mk * _skew2(ck)
        M += mk
        first = first + mk * np.asarray(ck, float)
    com = first / M
    return M, com, J - M * _skew2(com)


def test_a_removal_takes_the_most_recent_masses_first_and_in_part():
    ev = [{"type": "mass", "mass": 0.05, "start": 3.0, "offset": [0.02, 0.0, 0.0]},
          {"type": "mass", "mass": 0.10, "start": 5.0, "offset": [0.0, 0.03, 0.0]},
          {"type": "mass", "mass": 0.20, "start": 7.0},
          {"type": "mass", "mass": -0.25, "start": 9.0}]
    _, masses = parse_events(ev)
    rem = masses[-1]
    assert [m for m, _ in rem.parts] == pytest.approx([0.20, 0.05])
    np.testing.assert_array_equal(rem.parts[1][1], [0.0, 0.03, 0.0])  # the 100 g one's offset
    assert rem.total == pytest.approx(0.10)
    assert [e.total for e in masses] == pytest.approx([0.05, 0.15, 0.35, 0.10])


def test_events_at_one_start_apply_in_the_order_listed():
    add, out = ({"type": "mass", "mass": 0.1, "start": 2.0},
                {"type": "mass", "mass": -0.1, "start": 2.0})
    _, masses = parse_events([add, out])
    assert [e.total for e in masses] == pytest.approx([0.1, 0.0])
    with pytest.raises(ValueError, match=r"plant event 0 \(mass -0.1 kg at 2 s\): removes "
                                         r"0.1 kg but only 0 kg"):
        parse_events([out, add])


@pytest.mark.parametrize("events, match", [
    ([{"type": "mass", "mass": 0.1, "start": 3.0}, {"type": "mass", "mass": -0.15, "start": 4.0}],
     r"plant event 1 \(mass -0.15 kg at 4 s\): removes 0.15 kg but only 0.1 kg"),
    ([{"type": "mass", "mass": 0.1, "start": 5.0}, {"type": "mass", "mass": -0.1, "start": 4.0}],
     r"plant event 1 \(mass -0.1 kg at 4 s\)"),  # removed before it is added
    ([{"type": "mass", "mass": 0.0, "start": 1.0}], "plant event 0: mass must be a non-zero"),
    ([{"type": "mass", "mass": -200.0, "start": 1.0}], "plant event 0: mass must be"),
    ([{"type": "mass", "mass": 0.1, "start": 1.0},
      {"type": "mass", "mass": -0.1, "start": 2.0, "offset": [0, 0, 0]}],
     "plant event 1: a removal .* takes no offset"),
])
def test_impossible_removals_are_errors_naming_the_event(events, match):
    with pytest.raises(ValueError, match=match):
        Plant({"events": events})


def test_box_inertia_follows_the_point_masses_added_and_removed():
    """Two weights at offsets, then 0.25 kg out (all of the second, 0.05 kg of the first),
    then the rest: at each step the box's inertia is the box's own plus the masses then
    present, and it ends as it began; added_mass follows."""
    off1, off2 = np.array([0.04, -0.03, 0.02]), np.array([-0.05, 0.06, -0.01])
    dt = 0.001
    events = [{"type": "mass", "mass": 0.1, "start": 1 * dt, "offset": off1.tolist()},
              {"type": "mass", "mass": 0.2, "start": 2 * dt, "offset": off2.tolist()},
              {"type": "mass", "mass": -0.25, "start": 3 * dt},
              {"type": "mass", "mass": -0.05, "start": 4 * dt}]
    pl = Plant({"events": events, "time_step": dt, "substeps": 1})
    ine = pl.box_bn.getInertia()
    body = (ine.getMass(), np.asarray(ine.getLocalCOM()).copy(),
            np.asarray(ine.getMoment()).copy())
    present = [[], [(0.1, off1)], [(0.1, off1), (0.2, off2)], [(0.05, off1)], []]
    added = []
    for k in range(1, 6):
        out = pl.step(HOLD)
        added.append(out["added_mass"][0])
        # the events of tick k apply in the DART step from t = k dt: seen after step k + 1
        M, com, I = composite(body, present[min(k - 1, 4)])
        ine = pl.box_bn.getInertia()
        assert ine.getMass() == pytest.approx(M, abs=1e-12)
        np.testing.assert_allclose(ine.getLocalCOM(), com, atol=1e-12)
        np.testing.assert_allclose(ine.getMoment(), I, atol=1e-12)
    assert added == pytest.approx([0.0, 0.1, 0.3, 0.05, 0.0], abs=1e-12)
