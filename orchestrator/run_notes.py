"""What a run's figures mean, in the words ``duet run`` and ``index.html`` show them with.

One place names and explains every figure of a run's ``summary.json`` and of its timing
table, so the terminal and the page say the same; and the line that says which scenario
events never happened (``events.json``'s ``never_happened``).
"""

from __future__ import annotations

import json
from pathlib import Path

#: the timing table's columns: (heading, what it is)
TIMING = (
    ("calls", "steps the component took"),
    ("period ms", "its period: simulated time between its steps"),
    ("median us", "wall time of one step, median over the run"),
    ("p99 us", "wall time of one step, 99th percentile"),
    ("misses", "steps whose own wall time exceeded the period: counted in every run, paced "
     "(--realtime) or not, they say whether the component could keep its rate in real time "
     "on this machine"),
)

#: a run's ``status`` (summary.json) and a batch row's: the one vocabulary
COMPLETED = "completed"  # the run reached its stop time (or ended as its job expected)
FAILED = "failed"  # a component failed, a bug in Duet, a timeout, a worker that died
INTERRUPTED = "interrupted"  # a signal stopped it
STATUSES = (COMPLETED, FAILED, INTERRUPTED)

#: summary.json's keys: (name, what it is); units are in the names' suffixes
SUMMARY = {
    "status": ("status", "completed, failed (a component failed: error) or interrupted "
               "(a signal)"),
    "error": ("error", "the component, the time and why the run failed"),
    "signal": ("signal", "the signal that interrupted the run"),
    "time_reached_s": ("simulated to [s]", "the simulated time the run reached"),
    "held": ("held", "the box never dropped"),
    "dropped_at": ("dropped at [s]", "when the box slipped more than drop_slip or left the "
                   "pads"),
    "max_slip_mm": ("max slip [mm]", "largest slip of the box relative to a pad while held"),
    "rms_tracking_error_mm": ("RMS tracking error [mm]", "box position against the "
                              "reference, from the reference's t0 while held"),
    "max_friction_cone_violation": ("max friction-cone violation [N]", "largest |F_t| - "
                                    "mu N of a pad's total force (0: always inside)"),
    "min_friction_reserve_n": ("min friction reserve [N]", "smallest margin to slip under "
                               "the contact solver's friction model, from t0 while held"),
    "min_friction_reserve_at_s": ("min friction reserve at [s]", "when it was smallest"),
    "rms_disturbance_error_n": ("disturbance estimate error, RMS [N]", "the NESO's f_e "
                                "against the true external force, from t0 while held"),
    "rms_true_disturbance_n": ("true disturbance, RMS [N]", "the external force itself, "
                               "over the same time"),
    "liftoff_at_s": ("lift-off at [s]", "when the box was half the reference's lift above "
                     "its start"),
    "liftoff_slip_mm": ("slip until lift-off [mm]", "the pads' slip until then"),
    "mean_squeeze_n": ("mean squeeze per pad [N]", "mean normal force of the pads from t0 "
                       "to the end or the drop"),
    "joint_torques": ("joint torques", "largest |tau| per joint a torque-driven arm would "
                      "need (g + C - J'F) against the Gen3's limits"),
    "rtf": ("real-time factor", "simulated seconds per wall-clock second (above 1: faster "
            "than real time)"),
    "wall_s": ("wall time [s]", "wall-clock time of the run"),
    "mode": ("mode", "the control mode (configs/modes/)"),
    "model_mismatch": ("model mismatch", "where the controller's models differ from the "
                       "plant ({}: nowhere)"),
    "saturated_qps": ("saturated QPs", "contact-QP steps whose demand was out of reach"),
    "unsolved_qps": ("unsolved QPs", "QP steps without an optimum (the last solved output "
                     "was kept)"),
    "clipped_commands": ("clipped joint commands", "joint velocity commands cut to the arms' "
                         "speed limits (joint-steps)"),
    "limit_hits": ("joint-limit contacts", "joint-steps at a position limit"),
    "execution_timing": ("execution times", "per component (or Gauss-Seidel group, its "
                         "members joined by +) with an execution-time model: the model, the "
                         "overrun policy, jobs, overruns (jobs longer than the period), "
                         "skipped releases, aborted jobs (abort), latency_ms p50/p99/max "
                         "(visible time - release time) and bit_identical (false for a "
                         "measured model: reruns differ); under --realtime a component in a "
                         "worker process also has unfinished (jobs still computing at the "
                         "end, never shown) and cores (this machine's)"),
}

#: summary.json's ``realtime`` (a ``--realtime`` run only: orchestrator.observers.Pacing):
#: (name, what it is). Tick k's deadline is d_k = t_0 + k h0 / X on the wall clock, its
#: lateness L_k = (the clock reading that ended its wait) - d_k >= 0, recorded for every
#: tick that completed; quantiles come from a log histogram (to within 1.2 %, the sorted
#: value at rank floor(q (n - 1))), maxima and counts are exact.
REALTIME = {
    "ticks": ("paced ticks", "ticks that completed under pacing (formerly: the ticks "
              "planned)"),
    "late_ticks": ("late ticks", "ticks that started more than one base step of wall time "
                   "(h0 / X) after their deadline (formerly: the ticks that started "
                   "after it at all, now behind_ticks)"),
    "behind_ticks": ("ticks behind", "ticks whose deadline had passed when their wait "
                     "began (the previous tick ended late): they started at once"),
    "jitter_us_median": ("lateness of ticks behind, median [us]", "L_k over the ticks "
                         "behind only (0 when none), as formerly"),
    "jitter_us_p99": ("lateness of ticks behind, p99 [us]", "the same, 99th percentile"),
    "jitter_us_max": ("lateness of ticks behind, max [us]", "the same, largest"),
    "lateness_us": ("tick start lateness [us]", "p50, p99 and max of L_k over every tick "
                    "(an early tick's is the sleep's overshoot, or under --spin-us the last "
                    "clock reading's)"),
    "rtf_total": ("real-time factor, total", "simulated time of the paced ticks per wall "
                  "second from d_0 to the end of the last tick (X when every tick kept up, "
                  "to within a tick)"),
    "rtf_rolling": ("real-time factor, last second", "the same over the last rtf_window_s "
                    "of simulated time, from the end of the tick before it"),
    "rtf_window_s": ("rolling window [s]", "simulated time of rtf_rolling's window: the "
                     "whole run when shorter than 1 s"),
    "factor": ("real-time factor asked", "X of --realtime-factor: simulated seconds per "
               "wall-clock second (2: twice as fast as real time)"),
    "spin_us": ("spin window [us]", "--spin-us: the last microseconds before a deadline "
                "spent reading the clock instead of sleeping"),
}


def name_of(key: str) -> tuple[str, str]:
    """(readable name, explanation) of a summary key (the key itself when unknown)."""
    return SUMMARY.get(key, (key, ""))


def timing_legend() -> list[str]:
    return [f"  {head}: {what}" for head, what in TIMING]


def never_happened_line(run_dir: str | Path) -> str | None:
    """One line naming the scenario events the run never reached (None: all happened, or
    no events.json)."""
    path = Path(run_dir) / "events.json"
    try:
        events = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    missed = [e for e in events if isinstance(e, dict) and e.get("type") == "never_happened"]
    if not missed:
        return None
    what = []
    for e in missed:
        ev = e.get("event", {})
        what.append(f"{ev.get('type', '?')} at {ev.get('start', '?')} s")
    why = missed[0].get("reason", "outside the run")
    return f"scenario events that did not happen ({why}): {', '.join(what)}"
