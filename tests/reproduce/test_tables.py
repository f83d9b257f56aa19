"""The report's reading of a run: which part of the scenario a drop falls in, and the
inline TOML the reproduction's overrides are written in."""

import math

import numpy as np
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


def test_a_removal_is_named_in_the_phase():
    out = WEIGHTS + [{"type": "mass", "mass": -0.25, "start": 9.0}]
    assert phase(8.0, out) == "after the third weight (200 g, 350 g in all)"
    assert phase(9.5, out) == "after removing 250 g at 9 s (100 g left)"


def _rate_row(exp, mode, value, dropped_at, events):
    group = "main" if value == 4.0 else "rate"
    return {"experiment": exp, "mode": mode, "group": group, "label": "",
            "value": None if group == "main" else value, "status": "completed",
            "held": dropped_at is None, "dropped_at": dropped_at, "events": events,
            "stop_time": 15.0, "max_slip_mm": 0.7 if dropped_at is None else 20.0}


def test_the_rate_table_marks_each_outcome_against_the_paper(tmp_path):
    from orchestrator.reproduce import sensitivity

    rows = [_rate_row("A", "mpc_ac", 4.0, 4.6, PUSHES),
            _rate_row("A", "mpc_ac", 6.0, None, PUSHES),
            _rate_row("B", "mpc_ac", 3.5, 5.3, WEIGHTS),
            _rate_row("B", "mpc_ac", 4.0, 7.1, WEIGHTS),
            _rate_row("B", "mpc_neso_ac", 4.0, None, WEIGHTS)]
    header, body = sensitivity.rate_table(rows)
    by_r = {b[0]: dict(zip(header, b, strict=True)) for b in body}
    assert by_r["4 (default)"]["A: MPC + AC"] == "dropped at 4.60 s, during the z push (= paper)"
    assert by_r["6"]["A: MPC + AC"] == "held (0.7 mm slip) (not the paper's)"
    assert by_r["3.5"]["B: MPC + AC"].endswith("after the second weight (100 g, 150 g in all) "
                                               "(not the paper's)")
    assert by_r["4 (default)"]["B: MPC + NESO + AC"] == "held (0.7 mm slip) (= paper)"
    assert by_r["2"]["A: MPC + NESO + AC"] == "-"
    assert by_r["the paper"]["B: MPC + AC"] == "falls at the third weight"
    # R = r (lag + Ts): proportional to r
    assert float(by_r["8"]["reserve R [N]"]) == pytest.approx(
        2 * float(by_r["4 (default)"]["reserve R [N]"]), abs=0.01)
    assert sensitivity.rate_figure(rows, tmp_path / "rate.png").stat().st_size > 0


def test_the_settle_time_is_when_the_error_stays_below_the_tolerance():
    from orchestrator.reproduce.removal import settle_time

    time = np.arange(0.0, 3.0, 0.01)
    err = np.where(time < 1.5, 1.0, 0.01)
    err[time > 1.8] = np.where(time[time > 1.8] < 1.9, 0.5, 0.01)  # a bump: not yet settled
    assert settle_time(time, err, 1.0, 3.0) == pytest.approx(0.9)
    assert settle_time(time, np.ones_like(time), 1.0, 3.0) is None


def test_the_window_table_and_its_arithmetic():
    """The square-root law's column is the one-sample RMS over sqrt(n); the note gives the
    samples the paper's figure needs, n (e / target)^2, from the longest window."""
    from orchestrator.reproduce import estimation
    from orchestrator.reproduce.tables import window_note, window_table

    assert estimation.sqrt_law_samples(4.0, 100, 0.2) == pytest.approx(40000.0)
    name = "single u=0.10"
    wins = {(name, 0.0): {"z_max": 40.0, "z_rms": 20.0, "max": 40.0, "rms": 20.0, "n": 1,
                          "estimates": 4},
            (name, 1.0): {"z_max": 4.0, "z_rms": 2.0, "max": 4.0, "rms": 2.0, "n": 100,
                          "estimates": 4}}
    cases = {name: _case(name, (0.0, 0.01, 0.0))}  # one-sample RMS 10 mm on paper z
    header, body = window_table(wins, cases, {})
    assert body[1][1] == "1 (100)" and body[1][5] == "1.000"  # 10 / sqrt(100)
    text = window_note(wins)
    assert "no window here reaches" in text and "4e+04 samples, 400 s" in text
    assert "No practical hold (at most 60 s) reaches it in any case" in text
    # a two-point case at 0.6 mm over 1 s needs (0.6 / 0.3)^2 x 100 = 400 samples, 4 s:
    # within a practical hold, and the note says which case is which
    tp = "two-point, A and B by eq. 30's geometry"
    wins[(tp, 1.0)] = {**wins[(name, 1.0)], "z_max": 0.6}
    text = window_note(wins)
    assert "400 samples, 4 s" in text
    assert (f"the paper's figure is reached for {tp} (4 s of holding), but not for {name} "
            f"(6.67 min)") in text
    assert "No practical hold" not in text
    # a window that reaches it is named, and no square-root law is applied to that case
    wins[(tp, 0.0)] = {**wins[(name, 0.0)], "z_max": 0.25}
    text = window_note(wins)
    assert f"{tp}: reached at 0 s" in text and "no window here reaches" not in text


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


def _load_row(label, mode, held, slip, squeeze, dropped_at=None, events=()):
    return {"group": "load", "label": label, "mode": mode, "status": "completed",
            "held": held, "dropped_at": dropped_at, "events": list(events),
            "max_slip_mm": slip, "liftoff_at_s": 0.8, "liftoff_slip_mm": slip / 2,
            "mean_squeeze_n": squeeze,
            "torque_nearest": {"arm": "right", "joint": 2, "torque_nm": 35.3,
                               "fraction_of_limit": 0.905}}


def test_the_unknown_load_note_reads_its_figures_from_the_rows():
    from orchestrator.reproduce import unknown_load as ul

    w300 = [{"type": "mass", "mass": 0.3, "start": 3.0}]
    rows = [_load_row("A, box 0.8 kg", "mpc_neso_ac", True, 6.2, 34.5),
            _load_row("A, box 0.8 kg", "mpc_neso_ac_grip", True, 2.1, 34.5),
            _load_row("B, first weight 300 g", "mpc_neso_ac", False, 20.0, 11.9, 3.13, w300),
            _load_row("B, first weight 300 g", "mpc_neso_ac_grip", True, 2.2, 22.5, None, w300),
            _load_row("B, first weight 300 g, r = 8 N/s", "mpc_neso_ac", True, 1.0, 15.0),
            _load_row("A, no disturbance", "mpc_neso_ac", True, 0.7, 10.0),
            _load_row("A, no disturbance", "mpc_neso_ac_grip", True, 0.7, 10.1)]
    text = ul.load_note(rows)
    assert "lifts and holds every heavier box here; the most slip at lift-off is 3.1 mm" in text
    assert "First weight 300 g (2.94 N, above the reserve R = 1.52 N)" in text
    assert "; the grip reflex held with 2.2 mm of slip" in text
    assert "slides the box off in 0.13 s" in text
    assert "changes the mean squeeze by +1.00 %" in text
    assert "joint 2 at 90 %" in text
    assert "(R = 3.05 N, above the 2.94 N step) the same controller held the 300 g step " \
           "(1.0 mm of slip)" in text
    header, body = ul.load_table(rows)
    assert len(body) == 7 and body[2][2].startswith("dropped at 3.13 s")
    assert body[0][-1] == "right joint 2: 35.3 N m (90 %)"
    assert len(ul.load_jobs()) == 2 * len(ul.CASES)
