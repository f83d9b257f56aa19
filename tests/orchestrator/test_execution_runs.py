"""Execution-time models on short runs of experiment A: a model of zero changes nothing, a
distribution reruns bit for bit, and an MPC that takes 0.3 s under skip drops two releases
in three and publishes each answer 0.3 s after its release."""

import json
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from orchestrator.config import load
from orchestrator.run import run

ROOT = Path(__file__).resolve().parents[2]
EXP_A = ROOT / "configs" / "experiment_a.toml"
NORMAL = 'components.mpc.timing.execution={distribution = "normal", mean = 0.12, std = 0.05}'


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    root = tmp_path_factory.mktemp("timed")
    cases = {"none": [], "zero": ["components.mpc.timing.execution=0.0"],
             "normal": [NORMAL], "normal_again": [NORMAL],
             "normal_seed2": [NORMAL, "simulation.seed=2"],
             "skip": ["components.mpc.timing.execution=0.3", "simulation.stop_time=1.0"]}
    out = {}
    for name, sets in cases.items():
        cfg = load(EXP_A, overrides=["simulation.stop_time=0.5", *sets])
        summary = run(cfg, root / name, progress=False)
        assert summary["status"] == "completed", summary
        out[name] = root / name
    return out


def signals(folder):
    return pq.read_table(folder / "signals.parquet")


def figures(folder, name):
    return json.loads((folder / name).read_text()).get("execution_timing")


def test_a_model_of_zero_seconds_changes_no_signal(runs):
    assert signals(runs["zero"]).equals(signals(runs["none"]))
    assert figures(runs["none"], "summary.json") is None  # a run without one says nothing
    zero = figures(runs["zero"], "summary.json")["mpc"]
    assert (zero["overruns"], zero["skipped"], zero["latency_ms"]["max"]) == (0, 0, 0.0)


def test_a_distribution_reruns_bit_for_bit_and_its_draws_follow_the_seed(runs):
    a, b = runs["normal"], runs["normal_again"]
    assert signals(a).equals(signals(b))
    assert figures(a, "summary.json") == figures(b, "summary.json")
    assert figures(a, "timing.json") == figures(b, "timing.json")
    drawn = figures(a, "timing.json")["mpc"]["execution_s"]
    assert drawn != figures(runs["normal_seed2"], "timing.json")["mpc"]["execution_s"]
    assert len(drawn) >= 2 and min(drawn) >= 0.0
    assert not signals(a).equals(signals(runs["none"]))  # the delays act on the loop
    assert figures(a, "summary.json")["mpc"]["bit_identical"] is True


def test_an_mpc_of_0_3_s_skips_two_releases_in_three_and_answers_late(runs):
    mpc = figures(runs["skip"], "summary.json")["mpc"]
    # releases at 0, 0.1, ..., 0.9 s: jobs at 0, 0.3, 0.6 and 0.9 s, the others skipped
    assert (mpc["jobs"], mpc["overruns"], mpc["skipped"]) == (4, 4, 6)
    assert mpc["latency_ms"] == {"p50": 300.0, "p99": 300.0, "max": 300.0}
    jobs = figures(runs["skip"], "timing.json")["mpc"]
    assert jobs["release"] == jobs["start"] == pytest.approx([0.0, 0.3, 0.6, 0.9])
    assert jobs["visible"] == pytest.approx([0.3, 0.6, 0.9, 1.2])
    table = signals(runs["skip"])
    t = table.column("time").to_numpy()
    f = np.column_stack([table.column(c).to_numpy() for c in table.column_names
                         if c.startswith("mpc.f_body")])
    changed = t[1:][np.any(f[1:] != f[:-1], axis=1)]
    assert changed[0] == pytest.approx(0.3)  # the answer computed from t = 0 appears at 0.3 s
    assert set(np.round(changed, 6)) <= {0.3, 0.6, 0.9}
    untimed = signals(runs["none"])
    g = np.column_stack([untimed.column(c).to_numpy() for c in untimed.column_names
                         if c.startswith("mpc.f_body")])
    assert np.any(g[1:11] != g[:10])  # without a model it is there within the first 0.1 s
