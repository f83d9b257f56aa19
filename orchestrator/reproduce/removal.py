"""Experiment B with weights taken out again (the ``removal`` job of :mod:`.transport`): per
mass event, the load before and after it and how long the NESO's estimate takes to come
back within a tolerance of the true disturbance (computed from the run's signals)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..plots import columns, read_signals
from .tables import _f, outcome
from .transport import true_disturbance

TOLERANCE_N = 0.1  # N: "the estimate is back" when its error norm stays below this


def settle_time(time: np.ndarray, err: np.ndarray, start: float, end: float,
                tol: float = TOLERANCE_N) -> float | None:
    """Seconds from ``start`` until the error norm stays below ``tol`` up to ``end`` (None:
    it does not within the interval)."""
    sel = (time >= start) & (time < end)
    t, e = time[sel], err[sel]
    if not len(t) or e[-1] >= tol:
        return None
    above = np.nonzero(e >= tol)[0]
    return 0.0 if not len(above) else float(t[above[-1] + 1] - start)


def removal_rows(out: Path, rows: list[dict]) -> list[dict]:
    """Per mass event of the removal run: start, change, load after, the estimate's settle
    time and its error 0.1 s before the next event (or the end)."""
    row = next((r for r in rows if r["group"] == "removal" and r.get("status") == "completed"),
               None)
    if row is None:
        return []
    t = read_signals(out / "runs" / row["name"])
    time = t["time"]
    err = np.linalg.norm(columns(t, "observer.f_e_world", 3) - true_disturbance(t), axis=1)
    masses = sorted((e for e in row["events"] if e.get("type") == "mass"),
                    key=lambda e: e["start"])
    end = row["dropped_at"] or row["stop_time"]
    res, load = [], 0.0
    for i, ev in enumerate(masses):
        nxt = masses[i + 1]["start"] if i + 1 < len(masses) else end
        load += ev["mass"]
        k = int(np.searchsorted(time, nxt - 0.1))
        res.append({"start": ev["start"], "mass": ev["mass"], "load": load,
                    "settle_s": settle_time(time, err, ev["start"], nxt),
                    "err_n": float(err[min(k, len(err) - 1)])})
    return res


def removal_table(out: Path, rows: list[dict]):
    """The removal run's outcome, then one line per mass event."""
    row = next((r for r in rows if r["group"] == "removal"), None)
    header = ["event", "time [s]", "change [g]", "load after [g]",
              f"estimate within {TOLERANCE_N:g} N after [s]",
              "estimate error 0.1 s before the next event [N]"]
    if row is None:
        return header, []
    body = [["run: " + outcome(row), "-", "-", "-", "-",
             f"RMS {_f(row.get('rms_disturbance_error_n'), '{:.2f}')}"]]
    for e in removal_rows(out, rows):
        body.append(["removal" if e["mass"] < 0 else "weight", f"{e['start']:g}",
                     f"{e['mass'] * 1e3:+.0f}", f"{e['load'] * 1e3:.0f}",
                     _f(e["settle_s"], "{:.2f}") if e["settle_s"] is not None else "not within",
                     f"{e['err_n']:.3f}"])
    return header, body


def removal_note() -> str:
    """What the removal run is (transport._removal_events) and what its table gives."""
    return ("Experiment B's six weights (750 g by 13 s), then 250 g taken out at 15 s (the "
            "last 100 g weight and 150 g of the 200 g one before it, which keeps its other "
            "50 g: a removal takes the most recent masses first) and 400 g at 17 s, leaving "
            "100 g; the run goes on to 19 s. A removal makes the box lighter, so the grip "
            "has more to spare than before: what it tests is that the NESO's estimate comes "
            f"back down. Per event: when the estimate's error (norm, world frame, against "
            f"the applied load) comes and stays within {TOLERANCE_N:g} N, and its error just "
            "before the next event.")
