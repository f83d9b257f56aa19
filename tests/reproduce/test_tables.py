"""The report's reading of a run: which part of the scenario a drop falls in, and the
inline TOML the reproduction's overrides are written in."""

import math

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
