"""The report's reading of a run: which part of the scenario a drop falls in, and the
inline TOML the reproduction's overrides are written in."""

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from orchestrator.config import parse_override, toml_value
from orchestrator.reproduce.tables import phase
from orchestrator.reproduce.transport import jobs

PUSHES = [{"type": "force", "direction": [0, 0, -1], "magnitude": 2, "start": 4.0,
           "duration": 2.0, "ramp": 0.5},
          {"type": "force", "direction": [1, 0, 0], "magnitude": 2, "start": 8.0,
           "duration": 2.0, "ramp": 0.5}]
WEIGHTS = [{"type": "mass", "mass": m, "start": t} for m, t in ((0.05, 3.0), (0.1, 5.0),
                                                               (0.2, 7.0))]


def test_phase_names_the_disturbance():
    assert phase(None, PUSHES) == "held"
    assert phase(0.5, PUSHES) == "while lifting"
    assert phase(2.0, PUSHES) == "before the first push"
    assert phase(4.3, PUSHES) == "during the z push"
    assert phase(6.4, PUSHES) == "during the z push"  # the release's half second
    assert phase(7.0, PUSHES) == "between or after the pushes"
    assert phase(9.0, PUSHES) == "during the x push"
    assert phase(2.0, WEIGHTS) == "before the first weight"
    assert phase(7.5, WEIGHTS) == "after the third weight (200 g, 350 g in all)"


values = st.recursive(
    st.floats(allow_nan=False) | st.integers(-10**6, 10**6) | st.booleans()
    | st.text(st.characters(codec="ascii", exclude_categories=("Cc",)), max_size=8),
    lambda inner: st.lists(inner, max_size=3)
    | st.dictionaries(st.from_regex(r"[a-z_]{1,6}", fullmatch=True), inner, max_size=3),
    max_leaves=8)


@given(values)
def test_inline_toml_round_trips_through_set(v):
    _, parsed = parse_override(f"a.b={toml_value(v)}")

    def same(x, y):
        if isinstance(x, float) and math.isinf(x):
            return x == y
        if isinstance(x, dict):
            return x.keys() == y.keys() and all(same(x[k], y[k]) for k in x)
        if isinstance(x, list):
            return len(x) == len(y) and all(map(same, x, y))
        return x == y and type(x) is type(y)
    assert same(v, parsed)


def test_job_names_are_unique():
    names = [j.name for j in jobs(quick=False)]
    assert len(names) == len(set(names))
    assert {j.name for j in jobs(quick=True)} <= set(names)


def test_bad_reproduce_arguments_exit_2(tmp_path, capsys):
    from orchestrator.cli import main

    assert main(["reproduce", "--quick", "--workers", "0", "--out", str(tmp_path)]) == 2
    assert "--workers" in capsys.readouterr().err
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    assert main(["reproduce", "--quick", "--out", str(blocker), "--no-progress"]) == 2
    assert "reproduce" in capsys.readouterr().err


def _case(name, offset, n=4):
    """A CaseResult whose every estimate is the truth plus ``offset`` (m, Duet's world)."""
    import numpy as np

    from orchestrator.reproduce.estimation import CaseResult

    truth = np.tile([0.4, 0.0, 1.08], (n, 1))
    keys = ("LA", "LB", "RA", "RB") if name.startswith("two-point") else ("L", "R")
    est = {k: truth + np.asarray(offset, float) for k in keys}
    return CaseResult(name, np.arange(n) * 0.01, truth, est, np.full(n, 3.8), est,
                      {k: v.copy() for k, v in est.items()})


def test_the_estimation_table_reports_on_the_paper_axes():
    """An error along Duet's y (shoulder to shoulder) is the paper's z, Duet's -z its x and
    Duet's -x its y; the headline noise's columns come first, the noise-free one beside them,
    then the paper's figure of the posture."""
    from orchestrator.reproduce import estimation
    from orchestrator.reproduce.tables import estimation_table

    name, two = "single u=0.10", "two-point, A and B by eq. 30's geometry"
    cases = {name: _case(name, (0.0, 0.002, 0.0)), two: _case(two, (0.0, 0.0, -0.001))}
    free = {name: _case(name, (-0.003, 0.0, 0.0))}
    header, body = estimation_table(cases, free)
    assert estimation.SENSOR in header[2] and "paper x / y / z" in header[2]
    assert header[4].startswith("noise-free") and header[5].startswith("paper")
    rows = {(r[0], r[1]): r for r in body}
    assert rows[(name, "L")][2:] == ["0.000 / 0.000 / 2.000", "0.000 / 0.000 / 2.000",
                                     "0.000 / 3.000 / 0.000", "0.2 (z)"]
    assert rows[(two, "RB")][2:] == ["1.000 / 0.000 / 0.000", "1.000 / 0.000 / 0.000", "-",
                                     "about 0.3 (z)"]


def test_the_paper_noise_level_is_interpolated_in_the_sweep():
    from orchestrator.reproduce.tables import noise_table, paper_noise_level

    sweep = {(c, s): {"z_max": z, "z_rms": z / 2, "max": 2 * z, "rms": z}
             for c in ("single u=0.10", "single u=0.25", "two-point")
             for s, z in ((0.0, 0.0), (0.01, 0.1), (0.02, 0.3 if c != "two-point" else 9))}
    assert paper_noise_level(sweep, 0.2) == pytest.approx(0.015)
    assert paper_noise_level(sweep, 1.0) is None
    header, body = noise_table(sweep)
    assert header[1] == "single u=0.10: paper z, max / RMS [mm]"
    assert body[1][1:3] == ["0.100 / 0.050", "0.200 / 0.100"]


def test_the_estimation_text_gives_the_sensor_and_the_paper():
    from orchestrator.reproduce import estimation
    from orchestrator.reproduce.tables import estimation_note

    text = estimation_note()
    for part in (estimation.SENSOR, "1.2", "0.5 N", "0.02", "0.12 N m", "paper z = Duet +y",
                 "0.2 mm", "0.3 mm", "by construction", "dm_robotics"):
        assert part in text, part


def test_the_placement_table_gives_both_placements_of_experiment_a():
    """The full reproduction runs experiment A at the pitched placement (a valid run
    configuration), and the table puts it beside the main run, each with its own figures."""
    from orchestrator.config import load
    from orchestrator.reproduce.tables import placement_table
    from orchestrator.reproduce.transport import CONFIGS, EXPERIMENTS

    mine = [j for j in jobs(False) if j.group == "placement"]
    assert [j.overrides for j in mine] == [("scene.base_pitch=0.15",)]
    assert not [j for j in jobs(True) if j.group == "placement"]
    cfg = load(CONFIGS / EXPERIMENTS["A"], mine[0].mode, list(mine[0].overrides))
    assert cfg.data["scene"]["base_pitch"] == 0.15
    base = {"experiment": "A", "mode": "mpc_neso_ac", "status": "completed", "held": True,
            "dropped_at": None, "max_slip_mm": 0.7}
    rows = [{**base, "group": "main", "label": "", "rms_tracking_error_mm": 34.6,
             "rms_disturbance_error_n": 0.378},
            {**base, "mode": "mpc_ac", "group": "main", "label": "",
             "rms_tracking_error_mm": 1.0, "rms_disturbance_error_n": 9.0},
            {**base, "group": "placement", "label": mine[0].label,
             "rms_tracking_error_mm": 20.8, "rms_disturbance_error_n": 0.381}]
    _, body = placement_table(rows)
    assert [b[2:] for b in body] == [["34.6", "0.38"], ["20.8", "0.38"]]
