"""`duet reproduce --quick`: the qualitative outcomes of the full run, from the summaries of
the runs it just made, and a report that shows them."""

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

from orchestrator.reproduce import tables

# What the full run shows (the quick run makes the same main runs: same configuration, same
# seed). A change here is a change of what the controller does: look before you edit.
EXPECTED = {
    "A/ac/mu m g/2 (literal)": "while lifting",
    "A/ac/m g/(2 mu)": "before the first push",
    "A/mpc_ac": "during the z push",
    "A/mpc_neso_ac": "during the z push",
    "A/empc_neso_ac": "during the z push",
    "B/ac/mu m g/2 (literal)": "while lifting",
    "B/ac/m g/(2 mu)": "before the first weight",
    "B/mpc_ac": "after the first weight (50 g, 50 g in all)",
    "B/mpc_neso_ac": "after the second weight (100 g, 150 g in all)",
    "B/empc_neso_ac": "after the second weight (100 g, 150 g in all)",
}


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    """`duet reproduce --quick` as CI runs it; the rows are read back from its results."""
    out = tmp_path_factory.mktemp("report")
    proc = subprocess.run([sys.executable, "-m", "orchestrator.cli", "reproduce", "--quick",
                           "--out", str(out), "--workers", "2", "--no-progress"],
                          capture_output=True, text=True, timeout=1200)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-4000:]
    rows = [json.loads(line) for line in (out / "results.jsonl").read_text().splitlines()]
    qual = json.loads((out / "qualitative.json").read_text())
    return {"rows": rows, "qualitative": qual, "out": out, "stdout": proc.stdout}


def test_every_run_succeeded(quick):
    failed = [(r["name"], r["error"]) for r in quick["rows"] if r["status"] != "ok"]
    assert not failed
    assert len(quick["rows"]) == 10


def test_the_qualitative_outcomes_of_the_full_run(quick):
    assert quick["qualitative"] == EXPECTED


def test_the_observer_delays_the_drop(quick):
    """The paper's direction: the NESO's estimate keeps the box longer than the MPC alone."""
    rows = {r["name"]: r for r in quick["rows"]}
    for exp in ("A", "B"):
        assert rows[f"{exp}-mpc_neso_ac"]["dropped_at"] > rows[f"{exp}-mpc_ac"]["dropped_at"]
        assert rows[f"{exp}-mpc_neso_ac"]["dist_rms_N"] is not None


def test_the_report_shows_tables_and_existing_figures(quick):
    out = Path(quick["out"])
    md = (out / "README.md").read_text()
    html = (out / "index.html").read_text()
    for title in ("outcomes", "Computation time", "centre of gravity", "contact points",
                  "sensor noise", "Model error", "disagrees with the paper"):
        assert title in md and title in html
    figs = re.findall(r"\]\(([^)]+\.png)\)", md)
    assert len(figs) >= 8
    for f in figs:
        assert (out / f).is_file() and (out / f).stat().st_size > 1000, f
    assert tables.qualitative(quick["rows"]) == quick["qualitative"]
    # the timing table has the paper's figures beside the measured ones
    header, body = tables.timing_table(quick["rows"])
    assert [row[5] for row in body] == ["76.4, 857", "77.1, 901"]
    assert all(row[2] != "-" and row[3] != "-" for row in body)


def test_the_estimation_errors_stay_small_with_the_exact_model(quick):
    """Table of the estimation: the z error stays well under the paper's 0.2 mm (single
    contact); x and y carry the noise (mm)."""
    # the report's table is rebuilt from the same results, so check its numbers' range
    md = (Path(quick["out"]) / "README.md").read_text()
    rows = [line for line in md.splitlines()
            if line.startswith("| single u=") and line.count(" / ") == 4]  # the CoG table
    assert len(rows) == 4
    for line in rows:
        z_max = float(line.split("|")[3].split("/")[2])
        assert z_max < 0.2
