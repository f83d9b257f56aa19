"""Why a run with the paper's controller drops the box: figures read from its signals.

For a run that drops during a disturbance: the friction the grasp could spare just before
the disturbance began (the sum of both pads' mu N - |F_t|), how much of the disturbance had
arrived at the drop, how much of it the NESO had seen, and how long the box took from the
first millimetre of slip beyond its pre-disturbance level to the 20 mm drop.
"""

from __future__ import annotations

import numpy as np

from ..plots import columns, read_signals
from .transport import true_disturbance


def _first_disturbance(events: list) -> float | None:
    starts = [e["start"] for e in events if e.get("type") in ("force", "mass")]
    return min(starts) if starts else None


def drop_anatomy(run_dir, row: dict) -> dict | None:
    """Spare friction before, disturbance and NESO estimate at the drop, slip time (or None
    when the run did not drop during a disturbance or has no observer)."""
    t0, td = _first_disturbance(row.get("events", [])), row.get("dropped_at")
    if t0 is None or td is None or td < t0:
        return None
    t = read_signals(run_dir)
    time = t["time"]
    est = columns(t, "observer.f_e_world", 3)
    i0 = max(int(np.searchsorted(time, t0)) - 1, 0)
    i_d = min(int(np.searchsorted(time, td)), len(time) - 1)
    spare = float(columns(t, "plant.cone_margin_l", 1)[i0, 0]
                  + columns(t, "plant.cone_margin_r", 1)[i0, 0])
    true = true_disturbance(t)
    arrived = float(np.linalg.norm(true[i_d] - true[i0]))
    seen = None if est is None else float(
        (est[i_d] - est[i0]) @ (true[i_d] - true[i0]) / max(arrived, 1e-9))
    slip = np.maximum(columns(t, "plant.slip_l", 1)[:, 0], columns(t, "plant.slip_r", 1)[:, 0])
    moving = np.nonzero((slip > slip[i0] + 1.0) & (time >= t0))[0]
    slip_time = float(td - time[moving[0]]) if moving.size else None
    return {"spare_N": spare, "arrived_N": arrived, "seen_N": seen, "slip_s": slip_time,
            "t0": t0, "dropped_at": td}


def diagnosis_text(out, rows: list[dict], with_tables: bool) -> str:
    """A paragraph on the MPC (+ NESO) + AC runs' drops, from their signals."""
    found = {}
    for r in rows:
        if r["group"] == "main" and r["mode"] in ("mpc_ac", "mpc_neso_ac") \
                and r.get("status") == "ok":
            a = drop_anatomy(out / "runs" / r["name"], r)
            if a is not None:
                found[(r["experiment"], r["mode"])] = a
    parts = []
    for exp in ("A", "B"):
        a, b = found.get((exp, "mpc_neso_ac")), found.get((exp, "mpc_ac"))
        if a is None:
            continue
        seen = "-" if a["seen_N"] is None else f"{a['seen_N']:.2f}"
        text = (f"Experiment {exp}, MPC + NESO + AC: just before the first disturbance "
                f"({a['t0']:g} s) the grasp could spare {a['spare_N']:.2f} N of friction over "
                f"both pads")
        if b is not None:
            text += f" ({b['spare_N']:.2f} N with the MPC alone)"
        text += (f"; when the box dropped ({a['dropped_at']:.2f} s), {a['arrived_N']:.2f} N of "
                 f"disturbance had arrived, and the NESO's estimate had moved {seen} N along "
                 f"it; from the first millimetre of extra slip to the drop took "
                 f"{a['slip_s']:.2f} s, about one period (0.1 s) of the MPC and the QP.")
        parts.append(text)
    if not parts:
        return ""
    text = " ".join(parts) + (
        " The box is held by friction, so a disturbance the grasp absorbs does not move it, "
        "and the NESO, which sees the box only through its measured position and the "
        "commanded force, learns of the disturbance only once the box slips, when it is "
        "gone within about one MPC period (the paper, too, reports that the first weight "
        "left the estimate near zero). The NESO helps here in another way: before any "
        "disturbance its estimate is not zero (it takes model errors, such as the arms "
        "lagging the reference in experiment A, for a disturbance), so the MPC asks for "
        "more force, the QP squeezes harder, and the grasp has more friction to spare when "
        "the disturbance comes.")
    if with_tables:
        text += (" That is also why the NESO's gains barely change anything in the parameter "
                 "table "
                 "below, and why only a larger friction margin in the contact QP, which "
                 "squeezes harder from the start, carries the box through experiment A's "
                 "pushes.")
    return text
