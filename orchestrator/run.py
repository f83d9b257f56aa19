"""One run: resolve the configuration into a plan, build the master, run it with its
observers, write the results.

Results go straight into the output folder: ``config.toml`` (resolved), ``signals.parquet``
(time plus every recorded scalar, streamed to ``signals.arrows`` while the run goes:
:mod:`orchestrator.recorder`), ``events.json``, ``timing.json`` and ``summary.json`` (with
``status``: completed, failed or interrupted, and ``time_reached_s``;
:mod:`orchestrator.results`). A dropped box is an outcome, not an error; a failed component
or a signal ends the run with everything computed so far on disk.

The loop is the master's (:meth:`Master.run`); what a run does beside stepping is done by
observers (:mod:`orchestrator.observers`, :mod:`orchestrator.judge`): this module keeps the
folder, the signals, the call of ``master.run`` and the writing of the results.
"""

from __future__ import annotations

import gc
import time
from pathlib import Path

import pyarrow.parquet as pq
import tomli_w

from fmu.system.master import ComponentError, Connection, Master, Slot

from .config import ConfigError, RunConfig
from .execution_config import in_worker
from .judge import Judge, can_judge
from .observers import (
    Pacing,
    ProgressBar,
    QPEvents,
    RealTime,
    Recording,
    Signals,
    StopAfterDrop,
    recorded_signals,
)
from .plan import RunPlan, resolve
from .recorder import Recorder, write_csv, write_mat
from .results import last_words, write_fmu_log, write_results
from .run_folder import RunFolder
from .run_notes import COMPLETED, FAILED, INTERRUPTED
from .signals import Interrupted, noting, signal_name


def build_master(plan: RunPlan | RunConfig, strict: bool = False,
                 realtime: bool = False) -> Master:
    """The plan's components (set up with their parameters) and connections, as a master
    (``strict``: see Master; ``realtime``: the slow ones in workers, :func:`_slot`); a
    configuration is resolved first."""
    if isinstance(plan, RunConfig):
        plan = resolve(plan)
    slots = [_slot(plan, c, realtime) for c in plan.components.values()]
    conns = [Connection(c.source, c.output, c.target, c.input, c.delay)
             for c in plan.connections]
    master = Master(plan.base_step, slots, conns, order=list(plan.order) or None,
                    strict=strict, order_timing=plan.order_timing)
    for f in plan.faults:
        master.inject_fault(f.component, f.tick, f.why)
    return master


def _slot(plan: RunPlan, c, realtime: bool) -> Slot:
    """The component's slot; under ``realtime`` in a worker process if :func:`_in_worker`
    (a worker-only timing table is then no model; without ``realtime`` it is an execution
    time of 0, which changes nothing)."""
    group = plan.order if c.name in plan.order else (c.name,)
    worker = realtime and all(_in_worker(plan, plan.components[n]) for n in group)
    table = _timing_table(plan, c.name)[1]
    timing = None if worker and "execution" not in table else c.timing
    return Slot(c.name, c.build(), c.period, c.visible, c.latency, timing=timing,
                worker=worker, build=c.build if worker else None)


def _in_worker(plan: RunPlan, c) -> bool:
    """Whether ``c`` asks for a worker (:func:`orchestrator.execution_config.in_worker`);
    a Gauss-Seidel group computes in one when all its members do."""
    where, table = _timing_table(plan, c.name)
    return in_worker(where, table, c.period_s, c.is_plant, ConfigError)


def _timing_table(plan: RunPlan, name: str) -> tuple[str, dict]:
    """Where the timing of ``name`` is configured and its table: the group's for a member
    of the order with ``[simulation.order_timing]``, else the component's own."""
    if name in plan.order and plan.order_timing is not None:
        return (f"{plan.source}: [simulation.order_timing]",
                plan.config["simulation"]["order_timing"])
    return (f"{plan.source}: [components.{name}.timing]",
            plan.config["components"][name].get("timing", {}))


_SIGNALLED: list[int] = []  # signals noted during the run (checked after each tick; only
# noted, since raising inside a component's step, an FMU's Python code under pythonfmu's C++
# side or a solver, could leave it in a broken state)


def run(cfg: RunConfig | RunPlan, out_dir: str | Path, progress: bool = True,
        realtime: bool | RealTime = False, csv: bool = False, overwrite: bool = False,
        mat: bool = False) -> dict:
    """Run the configuration into ``out_dir``; returns the summary, whose ``status`` is
    ``completed``, ``failed`` (a component failed: ``error`` says which, where and why) or
    ``interrupted`` (SIGINT / SIGTERM / SIGHUP: ``signal`` names the first). Whatever was
    computed is on disk in every case, and ``summary.json`` with the status in every case a
    Python process can act on (not SIGKILL, the kernel's out-of-memory kill or a crash in
    native code): the signals are only noted from here until the summary is written, and a
    bug in Duet leaves a summary ``failed`` that names the exception before it propagates.

    ``realtime`` paces the run to the wall clock (True: in real time; a ``RealTime``: with
    its factor and spin, :class:`orchestrator.observers.Pacing`); ``csv`` also writes
    signals.csv, ``mat`` signals.mat; ``overwrite`` lets the run replace one in
    ``out_dir``. A component that fails while being set up raises :class:`ComponentError`;
    a bad folder :class:`FolderError`."""
    plan = cfg if isinstance(cfg, RunPlan) else resolve(cfg)
    _SIGNALLED.clear()
    # the folder first: a folder that cannot take the run is refused before the components
    # are built (seconds); one that can is given up again if they cannot be
    with noting(_SIGNALLED), RunFolder(out_dir, overwrite) as folder:
        try:
            master = build_master(plan, realtime=bool(realtime))
        except BaseException:
            folder.abandon()
            raise
        try:
            summary = _run_in(plan, master, folder.path, progress, realtime, csv, mat)
        except ComponentError as exc:
            if exc.phase == "initialize":  # rejected before anything ran
                folder.abandon()
            else:
                last_words(folder.path, master, exc, _SIGNALLED)
            raise
        except BaseException as exc:
            last_words(folder.path, master, exc, _SIGNALLED)
            raise
        folder.completed = summary["status"] == COMPLETED
    return summary


class _Watch:
    """The observers of one run, in the order they are told of each tick."""

    def __init__(self, plan: RunPlan, master: Master, out: Path, progress: bool,
                 realtime: bool | RealTime):
        self.judge = Judge(plan, master) if can_judge(plan) else None
        self.qp = QPEvents(master)
        self.recording = Recording(Recorder(out, recorded_signals(plan, master)),
                                   plan.record_every)
        self.stop = (StopAfterDrop(self.judge, plan.stop_after_drop)
                     if self.judge is not None and plan.stop_after_drop is not None else None)
        pace = realtime if isinstance(realtime, RealTime) else RealTime()
        self.pacing = Pacing(plan.stop_ticks, pace) if realtime else None
        every = [Signals(_SIGNALLED), self.judge, self.qp, self.recording,
                 ProgressBar(plan.stop_ticks) if progress else None, self.stop, self.pacing]
        self.observers = [o for o in every if o is not None]

    def track(self) -> dict:
        """What the observers gathered, for the results."""
        track = {"saturated": self.qp.saturated, "unsolved": self.qp.unsolved}
        if self.stop is not None and self.stop.stopped:
            track["stopped_after_drop"] = True  # the rest is the box falling
        if self.pacing is not None:
            track["realtime"] = self.pacing.report()
        if self.judge is not None:
            track.update(self.judge.figures())
        return track


def _run_in(plan: RunPlan, master: Master, out: Path, progress: bool, realtime: bool | RealTime,
            csv: bool, mat: bool = False) -> dict:
    (out / "config.toml").write_text(tomli_w.dumps(plan.config))
    status = {"status": COMPLETED}
    crash = None  # a bug in Duet during the loop: written down as failed, then raised
    watch, wall = None, 0.0
    try:
        master.initialize()
        gc.freeze()  # what lives for the whole run, out of the collector's passes (they cost
        # about a quarter of the master's own time per tick, measured); undone at the end
        watch = _Watch(plan, master, out, progress, realtime)
        t_wall = time.perf_counter()  # the run's wall time leaves out the setup
        try:
            master.run(plan.stop_ticks, watch.observers)
        finally:
            wall = time.perf_counter() - t_wall
    except Interrupted as exc:
        status.update(status=INTERRUPTED, signal=str(exc))
    except ComponentError as exc:
        if exc.phase == "initialize":  # rejected before anything ran: leave no run behind
            (out / "config.toml").unlink(missing_ok=True)
            raise
        status.update(_failed(str(exc)))
    except Exception as exc:
        crash = exc
        status.update(status=FAILED, error=f"{type(exc).__name__}: {exc}")
    finally:
        gc.unfreeze()
        master.terminate()  # also on an error: FMUs free their instances and folders
        write_fmu_log(master, out)
    if (csv or mat) and crash is None and watch is not None:
        _tables(out, csv, mat)
    track = {**(watch.track() if watch is not None else {"saturated": [], "unsolved": []}),
             **status, "time_reached_s": master.time_of(master.tick)}
    summary = write_results(plan, master, out, wall, track)
    if crash is not None:
        raise crash
    return summary


def _failed(error: str) -> dict:
    """A component failed: the status, unless a signal reached its own process too (an
    isolated FMU), which makes the run interrupted."""
    if _SIGNALLED:
        return {"status": INTERRUPTED, "signal": signal_name(_SIGNALLED[0])}
    return {"status": FAILED, "error": error}


def _tables(out: Path, csv: bool, mat: bool) -> None:
    """signals.csv and signals.mat from signals.parquet, as asked."""
    table = pq.read_table(out / "signals.parquet")
    if csv:
        write_csv(table, out / "signals.csv")
    if mat:
        write_mat(table, out / "signals.mat")
