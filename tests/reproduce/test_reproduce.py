"""`duet reproduce --quick`: the paper's outcomes, from the summaries of the runs it just made,
and a report that shows them (`test_reproduce_full.py`, marked slow, checks the full run)."""

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

from orchestrator.reproduce import tables

# The paper's outcomes (transport paper, Sec. V-B), as the quick run must reproduce them from
# the runs it makes: AC drops the box; MPC + AC drops it during the z push (A) and after the
# third weight (B); MPC + NESO + AC and the EMPC hold it. The paper-literal observer wiring
# (commanded force) is blind under admittance control and drops it. Beyond the paper, the
# grip reflex's mode holds both (the full run has it).
DROPS = {"A/mpc_ac": ("during the z push", 4.0, 6.5),
         "B/mpc_ac": ("after the third weight (200 g, 350 g in all)", 7.0, 9.0)}
HELD = ("A/mpc_neso_ac", "A/empc_neso_ac", "B/mpc_neso_ac", "B/empc_neso_ac")
BEYOND = ("A/mpc_neso_ac_grip", "B/mpc_neso_ac_grip")  # held; in the full run only
DROPPED = ("A/ac/mu m g/2 (literal)", "A/ac/m g/(2 mu)", "B/ac/mu m g/2 (literal)",
           "B/ac/m g/(2 mu)", "A/mpc_neso_ac_literal", "B/mpc_neso_ac_literal")


def reproduce(out, quick: bool) -> dict:
    """`duet reproduce` as CI runs it; the rows are read back from its results."""
    cmd = [sys.executable, "-m", "orchestrator.cli", "reproduce", "--out", str(out),
           "--workers", "2", "--no-progress"] + (["--quick"] if quick else [])
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=3600)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-4000:]
    rows = [json.loads(line) for line in (out / "results.jsonl").read_text().splitlines()]
    qual = json.loads((out / "qualitative.json").read_text())
    return {"rows": rows, "qualitative": qual, "out": out, "stdout": proc.stdout}


def check_the_papers_outcomes(run: dict) -> None:
    qual = run["qualitative"]
    full = any(r["group"] != "main" for r in run["rows"])
    for key in HELD + (BEYOND if full else ()):
        assert qual[key] == "held", key
    for key in DROPPED:
        assert qual[key] != "held", key
    rows = {f"{r['experiment']}/{r['mode']}": r for r in run["rows"] if r["group"] == "main"}
    for key, (where, t1, t2) in DROPS.items():
        assert qual[key] == where, key
        assert t1 <= rows[key]["dropped_at"] <= t2, (key, rows[key]["dropped_at"])


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    return reproduce(tmp_path_factory.mktemp("report"), quick=True)


def test_every_run_succeeded(quick):
    failed = [(r["name"], r["error"]) for r in quick["rows"] if r["status"] != "completed"]
    assert not failed
    assert len(quick["rows"]) == 12  # 2 experiments x (ac twice + 4 of the paper's modes)


def _rows(quick):
    return {r["name"]: r for r in quick["rows"]}


def test_the_papers_outcomes(quick):
    check_the_papers_outcomes(quick)


def test_the_proposed_controller_barely_slips_and_knows_the_disturbance(quick):
    rows = _rows(quick)
    for exp in ("A", "B"):
        r = rows[f"{exp}-mpc_neso_ac"]
        assert r["max_slip_mm"] <= 5.0
        assert r["rms_disturbance_error_n"] <= 0.5
        assert r["rms_disturbance_error_n"] <= 0.6 * r["rms_true_disturbance_n"]
        assert r["min_friction_reserve_n"] is not None
        assert r["unsolved_qps"] == 0


@pytest.mark.xfail(reason="the Gen3's joint-speed limits: at 0.4 m/s near the end of the path "
                          "the arms saturate and the box falls ~35 mm behind (with the limits "
                          "x 3 the same run tracks to 1.3 mm; report: 'Where experiment A's "
                          "tracking error comes from')", strict=True)
def test_experiment_a_tracks_within_10_mm(quick):
    assert _rows(quick)["A-mpc_neso_ac"]["rms_tracking_error_mm"] <= 10.0


def test_the_report_shows_tables_and_existing_figures(quick):
    out = Path(quick["out"])
    md = (out / "README.md").read_text()
    html = (out / "index.html").read_text()
    for title in ("outcomes", "Computation time", "centre of gravity", "contact points",
                  "sensor noise", "Model error", "holds or drops"):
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


# The quick run's CoG errors (max over the estimates and samples, mm) on the paper's axes
# x / y / z (z = Duet's y, shoulder to shoulder), with the FT 300's noise and without, at
# about 2.5 times what the run reaches (beside each bound). Same configuration and seed:
# the same figures every run, so a worse estimator shows.
ESTIMATION_BOUNDS_MM = {
    ("single u=0.10", "noise"): (25, 95, 110),  # 9.08 / 37.9 / 45.0
    ("single u=0.10", "noise_free"): (0.003, 0.09, 0.05),  # 0.0012 / 0.035 / 0.019
    ("single u=0.25", "noise"): (28, 175, 130),  # 11.2 / 70.5 / 51.4
    ("single u=0.25", "noise_free"): (0.003, 0.045, 0.03),  # 0.0012 / 0.017 / 0.012
    ("two-point, A and B by eq. 30's geometry", "noise"): (3e-5, 4e-6, 65),  # z: 26.2
    ("two-point, A and B by eq. 30's geometry", "noise_free"): (3e-5, 4e-6, 0.009),  # 0.0034
    ("two-point, A and B fitted to the moment", "noise"): (1000, 1000, 55),  # 420 / 420 / 22.1
    ("two-point, A and B fitted to the moment", "noise_free"): (1.8, 1.8, 0.002),  # 0.73, 7e-4
}


def test_the_estimation_errors_on_the_paper_axes(quick):
    """The CoG errors of the estimation table on the paper's axes, against DART's truth
    (estimation.json, what the report's table is made from): within the bounds above, and
    the table says which axes they are."""
    est = json.loads((Path(quick["out"]) / "estimation.json").read_text())
    assert "paper z = Duet +y" in est["axes"]
    for (case, mode), bound in ESTIMATION_BOUNDS_MM.items():
        errors = est["cases"][case][mode]
        worst = [max(e["max"][k] for e in errors.values()) for k in range(3)]
        assert all(w <= b for w, b in zip(worst, bound, strict=True)), (case, mode, worst)
    md = (Path(quick["out"]) / "README.md").read_text()
    assert "noise: max abs error, paper x / y / z [mm]" in md and "paper z = Duet +y" in md


def test_the_geometric_two_point_mode_holds_by_construction(quick):
    """A and B placed by eq. 30's geometry: the sensors only enter the lever rule along the
    axis (paper z), so the CoG's paper x and y errors are the same with and without noise."""
    case = json.loads((Path(quick["out"]) / "estimation.json").read_text())["cases"][
        "two-point, A and B by eq. 30's geometry"]
    for key, e in case["noise"].items():
        free = case["noise_free"][key]
        assert e["max"][:2] == pytest.approx(free["max"][:2], rel=0, abs=1e-9)
        assert e["max"][2] > 100 * free["max"][2]  # but the noise does reach z


def test_the_report_page_loads_every_image_in_a_browser(quick, tmp_path):
    from tests.orchestrator.browser import check_page

    seen = check_page(Path(quick["out"]) / "index.html", tmp_path / "report_page.png")
    assert len(seen["images"]) >= 8
    assert not seen["broken"] and not seen["failed"] and not seen["errors"], seen


def test_averaging_over_a_window_shrinks_the_estimation_error(quick):
    """The window table (estimation.json): at the FT 300's noise the paper-z RMS over 0.5 s
    (50 samples) is below a third of one sample's (the square-root law gives 1/7; the quick
    run's 4 estimates per window reach 1/3.6 to 1/12.5), and no window reaches the paper's
    figure. The note gives each case's hold by the square-root law from the 0.5 s row,
    (z_max / paper)^2 x 50 samples at 100 Hz, and says which are within a minute; it cites
    the strain-gauge sensor it compares."""
    est = json.loads((Path(quick["out"]) / "estimation.json").read_text())
    rows = {(r["case"], r["window_s"]): r for r in est["window_sweep"]}
    md = (Path(quick["out"]) / "README.md").read_text()
    near, far = [], []
    for case in dict.fromkeys(c for c, _ in rows):
        assert rows[(case, 0.5)]["n"] == 50
        assert rows[(case, 0.5)]["z_rms"] < rows[(case, 0.0)]["z_rms"] / 3, case
        paper = 0.2 if case.startswith("single") else 0.3
        assert rows[(case, 0.5)]["z_max"] > paper, case
        hold = (rows[(case, 0.5)]["z_max"] / paper) ** 2 * 50 / 100
        assert f"{hold:.3g} s" in md, (case, hold)
        (near if hold <= 60 else far).append(case)
    assert near and far  # the quick run has both kinds
    assert f"reached for {' and '.join(near)} (" in md
    assert f"but not for {' and '.join(far)} (" in md
    for part in ("against the averaging window", "no window here reaches", "ATI Gamma SI-65-5",
                 "1/80 N"):
        assert part in md, part
