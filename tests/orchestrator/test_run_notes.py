"""A short run says what it shows: its plots span its own time with only the events that
happened, the terminal names the events that did not, and every figure is named and
explained where it is shown."""

import json
import os
import subprocess
import sys

import matplotlib.pyplot as plt
import pytest

from orchestrator import plots
from orchestrator.run_notes import SUMMARY, TIMING

from .test_config import EXP_A, ROOT

STOP = 0.3  # s: before experiment A's pushes (4 s and 8 s)


@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("short") / "run"
    done = subprocess.run([sys.executable, "-m", "orchestrator.cli", "run", str(EXP_A),
                           "--mode", "ac", "--set", f"simulation.stop_time={STOP}",
                           "--out", str(out), "--no-progress", "--no-plots"],
                          cwd=ROOT, capture_output=True, text=True, timeout=600,
                          env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert done.returncode == 0, done.stderr
    return out, done.stdout


def test_the_terminal_names_the_events_that_did_not_happen_and_explains_the_table(short_run):
    out, stdout = short_run
    missed = [e["event"]["start"] for e in json.loads((out / "events.json").read_text())
              if e["type"] == "never_happened"]
    assert missed == [4.0, 8.0]
    line = next(ln for ln in stdout.splitlines() if "did not happen" in ln)
    assert "force at 4.0 s" in line and "force at 8.0 s" in line
    for head, _ in TIMING:  # every column of the timing table is explained under it
        assert any(ln.strip().startswith(f"{head}: ") for ln in stdout.splitlines())
    assert "misses: " in stdout and "--realtime" in stdout
    assert "real-time factor" in stdout and "simulated s per wall s" in stdout


def test_plots_span_the_run_and_shade_no_event_after_it(short_run, monkeypatch):
    out, _ = short_run
    seen = {}

    def keep(fig, path, **kw):
        seen[os.path.basename(str(path))] = [(ax.get_xlim(), len(ax.patches))
                                             for ax in fig.axes]
    monkeypatch.setattr(plt.Figure, "savefig", keep)
    plots.plot_run(out)
    series = {k: v for k, v in seen.items() if k != "timing.png"}
    assert {"position.png", "slip.png", "contact_forces.png"} <= set(series)
    for name, axes in series.items():
        for (lo, hi), patches in axes:
            assert lo == 0.0 and hi == pytest.approx(STOP, abs=0.011), name
            assert patches == 0, name  # the pushes' grey spans are past the end


def test_a_push_inside_the_span_is_shaded_up_to_the_runs_end():
    fig, ax = plt.subplots()
    push = {"type": "force", "start": 0.2, "duration": 2.0}
    later = {"type": "force", "start": 4.0, "duration": 2.0}
    plots.shade_events(ax, [push, later], (0.0, 0.3))
    assert len(ax.patches) == 1
    span = ax.patches[0]
    assert (span.get_x(), span.get_x() + span.get_width()) == pytest.approx((0.2, 0.3))
    plt.close(fig)


def test_index_html_names_and_explains_every_summary_figure(short_run):
    out, _ = short_run
    plots.plot_run(out)
    page = (out / "index.html").read_text()
    summary = json.loads((out / "summary.json").read_text())
    shown = [k for k in summary if k not in ("components", "realtime")]
    for k in shown:
        assert k in SUMMARY, f"summary key {k} has no name and explanation"
        name, what = SUMMARY[k]
        assert name in page and what.split()[0] in page
    assert "<td>rtf</td>" not in page and "real-time factor" in page
    for _, what in TIMING:
        assert what.split(":")[0] in page
