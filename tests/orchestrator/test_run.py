"""Experiment A with the real components: call counts, results on disk, determinism."""

import json
import subprocess
import sys

import pyarrow.parquet as pq
import pytest

from .test_config import EXP_A, ROOT


@pytest.fixture(scope="module")
def two_runs(tmp_path_factory):
    """Experiment A for 10 s twice, each in a fresh process (as `duet run` does), plus two
    runs of it without the pushes.

    Bit-identity is asserted on the held box. With the pushes the box drops at 4.3 s and
    tumbles; runs then occasionally part in the last bit some seconds later (one run in five
    in a trial, first at 9.41 s). This is open: it is suspected to come from
    alignment-dependent vectorized sums in the native libraries, which vary with the
    process's memory layout.
    """
    outs = [tmp_path_factory.mktemp(f"run{k}") for k in range(4)]
    sets = [[], [], ["--set", "scenario.events=[]"], ["--set", "scenario.events=[]"]]
    procs = [subprocess.Popen([sys.executable, "-m", "orchestrator.cli", "run", str(EXP_A),
                               "--set", "simulation.stop_time=10", *extra, "--out", str(o),
                               "--no-progress", "--no-plots"], cwd=ROOT,
                              stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
             for o, extra in zip(outs, sets, strict=True)]
    for p in procs:
        _, err = p.communicate(timeout=600)
        assert p.returncode == 0, err.decode()
    return outs


def test_ten_seconds_call_the_mpc_100_times_and_the_admittance_10000(two_runs):
    s = json.loads((two_runs[0] / "summary.json").read_text())
    assert s["components"]["mpc"]["calls"] == 100
    assert s["components"]["admittance"]["calls"] == 10_000
    assert s["components"]["plant"]["period_s"] == 0.001
    for k in ("held", "dropped_at", "max_slip_mm", "rms_tracking_error_mm",
              "max_friction_cone_violation", "rtf"):
        assert k in s
    assert isinstance(s["held"], bool)
    for f in ("config.toml", "events.json", "timing.json", "signals.parquet"):
        assert (two_runs[0] / f).exists()


def test_same_seed_gives_identical_signals(two_runs):
    a, b = (pq.read_table(o / "signals.parquet") for o in two_runs[2:])
    assert a.num_rows == 1001  # t = 0 .. 10 s every 10 ms
    assert "time" in a.column_names and "plant.ft_l[1]" in a.column_names
    assert json.loads((two_runs[2] / "summary.json").read_text())["held"]
    assert a.equals(b)
    # With the pushes: identical at least while the box is held (until the drop).
    c, d = (pq.read_table(o / "signals.parquet") for o in two_runs[:2])
    drop = json.loads((two_runs[0] / "summary.json").read_text())["dropped_at"]
    n = int(drop / 0.01) if drop is not None else c.num_rows
    assert c.slice(0, n).equals(d.slice(0, n))
