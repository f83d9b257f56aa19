"""Experiment A with the real components: call counts, results on disk, determinism."""

import json
import subprocess
import sys

import pyarrow.parquet as pq
import pytest

from .test_config import EXP_A, ROOT


@pytest.fixture(scope="module")
def two_runs(tmp_path_factory):
    """Two runs of the same configuration, each in a fresh process (as `duet run` does).

    Within one long-lived process, runs after unrelated DART worlds can differ in the last
    bit (seen after the whole test suite; suspected: state the collision library keeps
    between worlds), so bit-identity is promised per process start, like the CLI.
    """
    outs = [tmp_path_factory.mktemp(f"run{k}") for k in range(2)]
    procs = [subprocess.Popen([sys.executable, "-m", "orchestrator.cli", "run", str(EXP_A),
                               "--set", "simulation.stop_time=10", "--out", str(o),
                               "--no-progress", "--no-plots"], cwd=ROOT,
                              stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
             for o in outs]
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
    a, b = (pq.read_table(o / "signals.parquet") for o in two_runs)
    assert a.num_rows == 1001  # t = 0 .. 10 s every 10 ms
    assert "time" in a.column_names and "plant.ft_l[1]" in a.column_names
    assert a.equals(b)
