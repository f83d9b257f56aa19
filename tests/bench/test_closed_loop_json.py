"""bench/closed_loop.py --json as a user runs it: one JSON object on stdout with the figures
issue #14 names (the values are timings and are not asserted; their consistency is)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
KINDS = {"plant", "reference", "observer", "mpc", "contact_qp", "admittance"}


def test_closed_loop_json_has_every_figure():
    p = subprocess.run([sys.executable, str(ROOT / "bench" / "closed_loop.py"), "--json",
                        "--seconds", "0.3", "--record", "0.3"],
                       capture_output=True, text=True, cwd=ROOT, timeout=600)
    assert p.returncode == 0, p.stderr
    d = json.loads(p.stdout)  # the whole of stdout is one object
    for key in ("median", "p99"):
        assert d["tick_us"][key] > 0
    assert set(d["components_us"]) == KINDS
    assert all(c["median"] > 0 and c["p99"] >= c["median"] for c in d["components_us"].values())
    assert set(d["fmu_call_overhead_us"]) == KINDS == set(d["trivial_pythonfmu_call_us"])
    assert d["tick_per_world_step"] == d["tick_us"]["median"] / d["world_step_us"]["median"]
    assert d["fmu_per_inprocess"] == d["fmu_tick_us"]["median"] / d["tick_us"]["median"]
    fast = ("plant", "reference", "observer", "admittance")
    assert d["fmu_overhead_per_trivial"] == max(
        d["fmu_call_overhead_us"][k] / d["trivial_pythonfmu_call_us"][k] for k in fast)
    assert d["rtf_in_process"] > 0 and d["rtf_all_fmu"] > 0
    # the tick holds the components' full calls, so the master's share is what is left
    assert d["master_us_per_tick"] > 0 and d["master_us_per_tick_alone"] > 0
    assert d["tick_us_alone"]["median"] > 0
    # both stacks held the box, and the FMUs gave the in-process outputs bit for bit
    assert d["held"] and d["held_all_fmu"] and d["fmu_outputs_identical"]
