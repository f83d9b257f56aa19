"""A run's result files from its plan, its master and what the observers gathered:
``summary.json``, ``events.json``, ``timing.json`` and ``fmu.log`` (``signals.parquet`` is
the recorder's), and the last-resort summary of a run that could not write its own."""

from __future__ import annotations

import json
from pathlib import Path

from .mismatch import model_mismatch
from .plan import RunPlan
from .run_notes import FAILED, INTERRUPTED
from .signals import signal_name


def write_fmu_log(master, out: Path) -> None:
    """What the FMU components logged, into fmu.log in the run folder (not the terminal)."""
    parts = []
    for name, slot in master.slots.items():
        log = getattr(slot.component, "log", None)
        if log:
            parts.append(f"== {name} ({slot.component.path})\n" + "\n".join(log) + "\n")
    if parts:
        (out / "fmu.log").write_text("".join(parts))


def last_words(out: Path, master, exc: BaseException, noted: list[int]) -> None:
    """A summary.json that gives the status when the run ended on something that stopped it
    from writing its own (a bug in Duet, a full disk): ``failed`` naming the exception, or
    ``interrupted`` when a signal was ``noted``."""
    path = out / "summary.json"
    if path.exists():
        return
    try:
        reached = master.time_of(master.tick)
    except Exception:  # the master did not get as far as counting ticks
        reached = 0.0
    status = {"status": FAILED, "time_reached_s": reached,
              "error": f"{type(exc).__name__}: {exc}"}
    if noted:
        status = {"status": INTERRUPTED, "time_reached_s": reached,
                  "signal": signal_name(noted[0])}
    try:
        path.write_text(json.dumps(status, indent=1))
    except OSError:  # nothing more can be done; the exception that ended the run goes on
        pass


def _timing(master) -> tuple[dict, dict]:
    """Per component: calls and step-time figures (summary) and every call (timing.json)."""
    comps, timing = {}, {}
    for name, s in master.slots.items():
        period = s.period * master.h0
        st = s.step_times.stats_us()
        misses = s.step_times.misses
        comps[name] = {"calls": s.calls, "period_s": period, **st, "deadline_misses": misses}
        timing[name] = {"period_s": period, "budget_us": period * 1e6, **st,
                        "deadline_misses": misses, "step_us_every": s.step_times.every,
                        "step_us": [round(x * 1e6, 3) for x in s.step_times.series]}
    return comps, timing


def _execution(master) -> tuple[dict, dict]:
    """Per timed unit (a component, or the group named by its members joined with '+'): its
    figures (summary) and every job's release, start, finish and visible time (s; visible
    None for an abandoned job), execution time (s) and outcome (timing.json)."""
    h0 = master.h0
    figures = {name: job.figures() for name, job in master.jobs.items()}
    jobs = {}
    for name, job in master.jobs.items():
        log = job.log
        jobs[name] = {k: [None if v is None else master.time_of(v) for v in log[k]]
                      for k in ("release", "start", "finish", "visible")}
        jobs[name].update(execution_s=log["execution_s"], outcome=log["outcome"],
                          jobs=job.jobs, period_s=job.period * h0)
    return figures, jobs


def _events(plan: RunPlan, track: dict, comps: dict) -> list[dict]:
    """events.json: the drop, events that never happened, saturated and unsolved QPs,
    deadline misses."""
    events = []
    if plan.plant is not None:
        if track.get("dropped_at") is not None:
            events.append({"type": "dropped", "time": track["dropped_at"]})
        events += [{"type": "never_happened", "event": ev,
                    "reason": "starts at or after the stop time"}
                   for ev in plan.never_happening]
    events += [{"type": "saturated", "time": t} for t in track["saturated"]]
    for name, c in comps.items():
        if c["deadline_misses"]:
            events.append({"type": "deadline_misses", "component": name,
                           "count": c["deadline_misses"]})
    events += [{"type": "unsolved_qp", "component": c, "time": t}
               for c, t in track["unsolved"]]
    return events


def _figures(track: dict) -> dict:
    """The judged figures: max_slip_mm over the time the box was held;
    rms_tracking_error_mm, min_friction_reserve_n and rms_disturbance_error_n over the held
    time from the reference's t0."""
    dropped_at = track.get("dropped_at")
    return {"held": dropped_at is None, "dropped_at": dropped_at,
            "max_slip_mm": track.get("max_slip"),
            "rms_tracking_error_mm": track.get("rms_tracking_mm"),
            "max_friction_cone_violation": max(track.get("max_cone") or 0.0, 0.0),
            "min_friction_reserve_n": track.get("min_reserve"),
            "min_friction_reserve_at_s": track.get("min_reserve_at"),
            "rms_disturbance_error_n": track.get("rms_dist"),
            "rms_true_disturbance_n": track.get("rms_true"),
            "liftoff_at_s": track.get("liftoff_at"),
            "liftoff_slip_mm": track.get("liftoff_slip"),
            "mean_squeeze_n": track.get("mean_squeeze"),
            "joint_torques": track.get("joint_torques")}


def write_results(plan: RunPlan, master, out: Path, wall: float, track: dict) -> dict:
    """summary.json, events.json and timing.json; returns the summary."""
    reached = track["time_reached_s"]
    comps, timing = _timing(master)
    plant = plan.plant
    component = plant and master.slots[plant.name].component
    extra = component.extra() if hasattr(component, "extra") else {}  # in-process only
    status = {"status": track["status"], "time_reached_s": reached}
    status.update({k: track[k] for k in ("error", "signal") if k in track})
    rtf = reached / wall if wall > 0 else None
    summary = {**status, **_figures(track), "rtf": rtf, "wall_s": wall, "mode": plan.mode,
               "model_mismatch": model_mismatch(plan, {n: sl.component
                                                       for n, sl in master.slots.items()}),
               "saturated_qps": len(track["saturated"]),
               "unsolved_qps": len(track["unsolved"]), **extra, "components": comps}
    if "realtime" in track:
        summary["realtime"] = track["realtime"]
    if track.get("stopped_after_drop"):
        summary["stopped_after_drop"] = True
    files = {"rtf": rtf, "components": timing}
    if master.jobs:  # (a run without a model writes what it wrote before)
        summary["execution_timing"], files["execution_timing"] = _execution(master)
    (out / "events.json").write_text(json.dumps(_events(plan, track, comps), indent=1))
    (out / "timing.json").write_text(json.dumps(files))
    (out / "summary.json").write_text(json.dumps(summary, indent=1))
    return summary
