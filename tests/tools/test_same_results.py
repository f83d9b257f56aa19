"""tools/same_results.py: what it counts as a difference between two runs."""

import importlib.util
import json
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

_spec = importlib.util.spec_from_file_location(
    "same_results", Path(__file__).resolve().parents[2] / "tools" / "same_results.py")
same_results = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(same_results)


def _run(folder: Path, values, summary: dict, events=()) -> Path:
    folder.mkdir()
    pq.write_table(pa.table({"time": np.arange(len(values)) * 1e-3,
                             "plant.x": np.asarray(values, float)}),
                   folder / "signals.parquet")
    (folder / "summary.json").write_text(json.dumps(summary))
    (folder / "events.json").write_text(json.dumps(list(events)))
    return folder


def test_one_ulp_in_one_signal_is_a_difference(tmp_path):
    x = [0.1, 0.2, 0.3]
    y = [0.1, np.nextafter(0.2, 1.0), 0.3]
    a = _run(tmp_path / "a", x, {"held": True})
    b = _run(tmp_path / "b", y, {"held": True})
    diff = same_results.differences(a, b)
    assert len(diff) == 1 and "plant.x differs from row 1" in diff[0]


def test_signed_zero_and_nan_are_compared_as_bits(tmp_path):
    a = _run(tmp_path / "a", [0.0, np.nan], {})
    b = _run(tmp_path / "b", [-0.0, np.nan], {})
    c = _run(tmp_path / "c", [0.0, np.nan], {})
    assert same_results.differences(a, b) and not same_results.differences(a, c)


def test_wall_clock_fields_and_deadline_misses_are_left_out(tmp_path):
    a = _run(tmp_path / "a", [1.0], {"held": True, "rtf": 2.0, "wall_s": 3.0,
                                     "components": {"mpc": {"step_us_mean": 1}}},
             [{"type": "deadline_misses", "component": "mpc", "count": 1}])
    b = _run(tmp_path / "b", [1.0], {"held": True, "rtf": 5.0, "wall_s": 1.0,
                                     "components": {}})
    assert same_results.differences(a, b) == []
    c = _run(tmp_path / "c", [1.0], {"held": False, "rtf": 5.0})
    assert same_results.differences(a, c) == ["summary held: True against False"]


def test_a_dropped_event_is_a_difference(tmp_path):
    a = _run(tmp_path / "a", [1.0], {}, [{"type": "dropped", "time": 4.5}])
    b = _run(tmp_path / "b", [1.0], {}, [{"type": "dropped", "time": 4.501}])
    assert same_results.differences(a, b) == ["events differ (1 against 1)"]
