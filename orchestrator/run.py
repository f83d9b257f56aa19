"""One run: build the master from a configuration, run it, record and summarize.

Results go straight into the output folder: ``config.toml`` (resolved), ``signals.parquet``
(time plus every recorded scalar, streamed to ``signals.arrows`` while the run goes:
:mod:`orchestrator.recorder`), ``events.json``, ``timing.json`` and ``summary.json`` (with
``status``: completed, failed or interrupted, and ``time_reached_s``). A dropped box is an
outcome, not an error; a failed component or a signal ends the run with everything computed
so far on disk.
"""

from __future__ import annotations

import gc
import json
import math
import signal
import time
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import tomli_w

from fmu.components import BUILTIN
from fmu.importer import FMUComponent
from fmu.importer.isolated import IsolatedFMU

from .config import ConfigError, RunConfig, component_parameters, master_events, period_binder
from .master import ComponentError, Connection, Master, Slot
from .mismatch import model_mismatch
from .progress import Progress
from .recorder import Recorder, write_csv, write_mat
from .run_folder import RunFolder
from .signals import Interrupted, noting


def build_master(cfg: RunConfig, strict: bool = False) -> Master:
    """Components (set up with their parameters) and connections in tick units
    (``strict``: see Master)."""
    sim = cfg.sim
    base = float(sim["base_step"])
    slots = []
    for name, c in cfg.data["components"].items():
        if "fmu" in c:
            cls = IsolatedFMU if c.get("isolate", False) else FMUComponent
            comp = cls(c["fmu"], name, int(c.get("max_unpacked_mb", 1024) * 2**20))
        else:
            comp = BUILTIN[c["kind"]]()
        params = component_parameters(cfg, c)
        binder = period_binder(c)
        if binder is not None:  # the configured period is the law's period parameter
            try:
                params = binder.bind_period(params, c["period"])
            except ValueError as exc:
                raise ConfigError(f"{cfg.source}: [components.{name}] {exc}") from None
        comp.setup(params)
        slots.append(Slot(name, comp, int(round(c["period"] / base)),
                          c.get("visible", "period"), int(round(c.get("latency", 0) / base))))
    conns = []
    for c in cfg.data.get("connections", []):
        (s, o), (t, i) = c["from"].split("."), c["to"].split(".")
        conns.append(Connection(s, o, t, i, int(round(c.get("delay", 0.0) / base))))
    master = Master(base, slots, conns, order=sim.get("order"), strict=strict)
    for ev in master_events(cfg):
        master.inject_fault(ev["component"], int(math.ceil(ev["start"] / base - 1e-9)),
                            f"injected fault (scenario event component_fault at "
                            f"{ev['start']:g} s)")
    return master


class Judge:
    """What judges a run from the plant's ground truth (never an input to a law).

    From the reference's t0 (when the transport starts) until the drop or the end:
    tracking error, slip, friction reserve (per tick) and the observer's error against the
    true external force (at the recorded samples), where the true one is the applied force
    events plus (box mass + added masses - the observer's model mass) g, world frame.
    """

    def __init__(self, cfg: RunConfig, master: Master):
        self.m = master
        ref = master.slots["reference"].component
        self.t0_tick = cfg.ticks(float(ref.param("t0")))
        plant = master.slots["plant"].component
        self.outputs = {v.name for v in plant.of("output")}
        self.has_reserve = "friction_reserve_l" in self.outputs
        self.observer = "observer" in master.slots
        if self.observer:
            g = float(_param(plant, "gravity", 9.81))
            model = float(_param(master.slots["observer"].component, "mass", 0.28))
            self.mass_offset = float(_param(plant, "box_mass", model)) - model
            self.gvec = np.array([0.0, 0.0, -g])
        self.sq_err = 0.0
        self.n = 0
        self.max_slip = 0.0
        self.max_cone = 0.0
        self.min_reserve, self.min_reserve_at = math.inf, None
        self.dist_sq, self.dist_n, self.true_sq = 0.0, 0, 0.0
        self.dropped_at = None
        # lift-off: the box's true height half the reference's lift above its first one
        self.lift = 0.5 * float(_param(ref, "lift", 0.0))
        self.z_start, self.liftoff_at, self.liftoff_slip = None, None, 0.0
        self.has_squeeze = "squeeze_l" in self.outputs
        self.squeeze_sum, self.squeeze_n = 0.0, 0
        self.has_torque = "joint_torque_l" in self.outputs
        self.torque_max = {s: np.zeros(7) for s in ("l", "r")}

    def tick(self, n: int) -> None:
        """The per-tick extremes and sums, read from the plant's and the reference's outputs
        (scalars as Python floats, in the order of the sums they enter)."""
        if self.dropped_at is not None:
            return
        m = self.m
        plant = m.outputs("plant")
        if plant["dropped"][0] != 0:
            self.dropped_at = round(n * m.h0, 9)
            return
        # Slip and the cone are judged over the whole held time; tracking and the reserve
        # from t0 on (before it the box is still being squeezed and lifted).
        self.max_slip = max(self.max_slip, plant["slip_l"].item(), plant["slip_r"].item())
        self.max_cone = max(self.max_cone, -plant["cone_margin_l"].item(),
                            -plant["cone_margin_r"].item())
        if self.liftoff_at is None:
            z = plant["box_pos"][2].item()
            if self.z_start is None:
                self.z_start = z
            self.liftoff_slip = self.max_slip
            if z - self.z_start >= self.lift > 0:
                self.liftoff_at = round(n * m.h0, 9)
        if self.has_torque:
            for s in ("l", "r"):
                np.maximum(self.torque_max[s], np.abs(plant[f"joint_torque_{s}"]),
                           out=self.torque_max[s])
        if n < self.t0_tick:
            return
        if self.has_squeeze:
            self.squeeze_sum += 0.5 * (plant["squeeze_l"].item() + plant["squeeze_r"].item())
            self.squeeze_n += 1
        p0, p1, p2 = plant["box_pos"].tolist()
        r0, r1, r2 = m.outputs("reference")["p_ref"].tolist()
        d0, d1, d2 = p0 - r0, p1 - r1, p2 - r2
        self.sq_err += d0 * d0 + d1 * d1 + d2 * d2
        self.n += 1
        if self.has_reserve:
            for key in ("friction_reserve_l", "friction_reserve_r"):
                r = plant[key].item()
                if r < self.min_reserve:
                    self.min_reserve, self.min_reserve_at = r, round(n * m.h0, 9)

    def sample(self, n: int) -> None:
        """At a recorded sample: the disturbance estimate against the truth."""
        if not self.observer or self.dropped_at is not None or n < self.t0_tick:
            return
        m = self.m
        true = m.visible("plant", "external_force") + (
            self.mass_offset + float(m.visible("plant", "added_mass")[0])) * self.gvec
        err = m.visible("observer", "f_e_world") - true
        self.dist_sq += float(err @ err)
        self.true_sq += float(true @ true)
        self.dist_n += 1

    def figures(self) -> dict:
        n, dn = self.n, self.dist_n
        return {"dropped_at": self.dropped_at, "max_slip": self.max_slip,
                "max_cone": self.max_cone,
                "rms_tracking_mm": math.sqrt(self.sq_err / n) * 1e3 if n else None,
                "min_reserve": self.min_reserve if math.isfinite(self.min_reserve) else None,
                "min_reserve_at": self.min_reserve_at,
                "rms_dist": math.sqrt(self.dist_sq / dn) if self.observer and dn else None,
                "rms_true": math.sqrt(self.true_sq / dn) if self.observer and dn else None,
                "liftoff_at": self.liftoff_at,
                "liftoff_slip": self.liftoff_slip if self.liftoff_at is not None else None,
                "mean_squeeze": (self.squeeze_sum / self.squeeze_n if self.squeeze_n
                                 else None),
                "joint_torques": joint_torque_report(self.torque_max) if self.has_torque
                else None}


#: the Kinova Gen3's continuous joint torque limits (N m): four large actuators, then three
#: small ones (the issue's figures, from Kinova's Gen3 user guide)
GEN3_TORQUE_LIMITS = (39.0, 39.0, 39.0, 39.0, 9.0, 9.0, 9.0)


def joint_torque_report(torque_max: dict) -> dict:
    """The largest |tau| per joint of each arm against the Gen3's limits, and the joint
    nearest its limit (the one a real arm would meet first)."""
    lim = np.asarray(GEN3_TORQUE_LIMITS)
    ratio = {s: torque_max[s] / lim for s in torque_max}
    side, j = max(((s, int(np.argmax(r))) for s, r in ratio.items()),
                  key=lambda sj: ratio[sj[0]][sj[1]])
    return {"max_nm": {("left" if s == "l" else "right"): [round(float(x), 4) for x in v]
                       for s, v in torque_max.items()},
            "limit_nm": list(GEN3_TORQUE_LIMITS),
            "nearest": {"arm": "left" if side == "l" else "right", "joint": j + 1,
                        "torque_nm": round(float(torque_max[side][j]), 4),
                        "fraction_of_limit": round(float(ratio[side][j]), 4)}}


def _param(comp, name: str, default):
    """A component's parameter value, or ``default`` when it does not declare one."""
    try:
        return comp.param(name)
    except (KeyError, ValueError):
        return default


_SIGNALLED: list[int] = []  # signals noted during the run (checked after each tick; only
# noted, since raising inside a component's step, an FMU's Python code under pythonfmu's C++
# side or a solver, could leave it in a broken state)


def run(cfg: RunConfig, out_dir: str | Path, progress: bool = True, realtime: bool = False,
        csv: bool = False, overwrite: bool = False, mat: bool = False) -> dict:
    """Run the configuration into ``out_dir``; returns the summary, whose ``status`` is
    ``completed``, ``failed`` (a component failed: ``error`` says which, where and why) or
    ``interrupted`` (SIGINT / SIGTERM / SIGHUP: ``signal`` names the first). Whatever was
    computed is on disk in every case, and ``summary.json`` with the status in every case a
    Python process can act on (not SIGKILL, the kernel's out-of-memory kill or a crash in
    native code): the signals are only noted from here until the summary is written, and a
    bug in Duet leaves a summary ``failed`` that names the exception before it propagates
    (see :mod:`orchestrator.recorder`, :mod:`orchestrator.run_folder`).

    ``realtime`` paces the run to the wall clock (soft real time: each tick starts no earlier
    than its simulated time; lateness is reported as jitter); ``csv`` also writes
    signals.csv (headers ``name [unit]``), ``mat`` signals.mat; ``overwrite`` lets the run
    replace one in ``out_dir``. A component that fails while being set up raises
    :class:`ComponentError` (the input was rejected before anything ran); a bad folder
    raises :class:`FolderError`.
    """
    _SIGNALLED.clear()
    # the folder first: a folder that cannot take the run is refused before the components
    # are built (seconds); one that can is given up again if they cannot be
    with noting(_SIGNALLED), RunFolder(out_dir, overwrite) as folder:
        try:
            master = build_master(cfg)
        except BaseException:
            folder.abandon()
            raise
        try:
            summary = _run_in(cfg, master, folder.path, progress, realtime, csv, mat)
        except ComponentError as exc:
            if exc.phase == "initialize":  # rejected before anything ran
                folder.abandon()
            else:
                _last_words(folder.path, master, exc)
            raise
        except BaseException as exc:
            _last_words(folder.path, master, exc)
            raise
        folder.completed = summary["status"] == "completed"
    return summary


def _last_words(out: Path, master: Master, exc: BaseException) -> None:
    """A summary.json that gives the status when the run ended on something that stopped it
    from writing its own (a bug in Duet, a full disk): ``failed`` naming the exception."""
    path = out / "summary.json"
    if path.exists():
        return
    try:
        reached = master.time_of(master.tick)
    except Exception:  # the master did not get as far as counting ticks
        reached = 0.0
    status = {"status": "failed", "time_reached_s": reached,
              "error": f"{type(exc).__name__}: {exc}"}
    if _SIGNALLED:
        status = {"status": "interrupted", "time_reached_s": reached,
                  "signal": signal_name(_SIGNALLED[0])}
    try:
        path.write_text(json.dumps(status, indent=1))
    except OSError:  # nothing more can be done; the exception that ended the run goes on
        pass


def signal_name(signum: int) -> str:
    return signal.Signals(signum).name


def _run_in(cfg: RunConfig, master: Master, out: Path, progress: bool, realtime: bool,
            csv: bool, mat: bool = False) -> dict:
    (out / "config.toml").write_text(tomli_w.dumps(cfg.data))
    sim = cfg.sim
    n_ticks = cfg.ticks(sim["stop_time"])
    rec_cfg = cfg.data.get("record", {})
    rec_period = (1.0 / rec_cfg["rate"] if "rate" in rec_cfg
                  else rec_cfg.get("period", sim["base_step"]))
    rec_every = cfg.ticks(rec_period)
    if "signals" in rec_cfg:
        names = [s.split(".") for s in rec_cfg["signals"]]
    else:
        names = [(n, v.name) for n, s in master.slots.items() for v in s.component.of("output")]
    signals = [(c, master.slots[c].component.variable(s)) for c, s in names]
    after_drop = sim.get("stop_after_drop")
    has_plant = "plant" in master.slots and "reference" in master.slots
    judge = Judge(cfg, master) if has_plant else None
    track = {"saturated": [], "unsolved": [], "status": "completed"}
    # the components that report a QP's outcome (checked after their steps, not every tick's
    # every component)
    qp_slots = [(n, s) for n, s in master.slots.items()
                if {v.name for v in s.component.of("output")} & {"saturated", "unsolved"}]
    bar = Progress(n_ticks, "duet run", "tick") if progress else None
    crash = None  # a bug in Duet during the loop: written down as failed, then raised
    t_wall = time.perf_counter()
    lateness = []
    recorder = None
    try:
        master.initialize()
        # Everything built so far (DART, casadi, the components) lives for the whole run:
        # kept out of the cyclic collector's passes, which otherwise walk it again and again
        # (about a quarter of the master's own time per tick, measured); undone at the end.
        gc.freeze()
        recorder = Recorder(out, signals)
        t_wall = time.perf_counter()  # the run's wall time leaves out the setup
        recorder.add(0.0, master)
        if _SIGNALLED:  # arrived while the components were being built
            raise Interrupted(_SIGNALLED[0])
        for k in range(n_ticks):
            if realtime:
                ahead = k * master.h0 - (time.perf_counter() - t_wall)
                if ahead > 0:
                    time.sleep(ahead)
                else:
                    lateness.append(-ahead)
            master.step_tick()
            if _SIGNALLED:
                raise Interrupted(_SIGNALLED[0])
            n = master.tick
            if judge is not None:
                judge.tick(n)
            for name, slot in qp_slots:
                if slot.last_step_tick == n - 1:
                    outs = slot.last_outputs
                    t_step = round((n - 1) * master.h0, 9)
                    if "saturated" in outs and outs["saturated"][0] > 0:
                        track["saturated"].append(t_step)
                    if "unsolved" in outs and outs["unsolved"][0] > 0:
                        track["unsolved"].append((name, t_step))
            if n % rec_every == 0:
                recorder.add(master.time_of(n), master)
                if judge is not None:
                    judge.sample(n)
            if bar is not None and n % 200 == 0:
                wall = time.perf_counter() - t_wall
                bar.postfix(t=f"{n * master.h0:.2f}s", rtf=f"{n * master.h0 / wall:.2f}")
                bar.update(200)
            if (after_drop is not None and judge is not None and judge.dropped_at is not None
                    and n * master.h0 >= judge.dropped_at + after_drop - 1e-12):
                track["stopped_after_drop"] = True  # the rest is the box falling
                break
    except Interrupted as exc:
        track.update(status="interrupted", signal=str(exc))
    except ComponentError as exc:
        if exc.phase == "initialize":  # rejected before anything ran: leave no run behind
            (out / "config.toml").unlink(missing_ok=True)
            raise
        if _SIGNALLED:  # the signal reached a component's own process too (an isolated FMU)
            track.update(status="interrupted", signal=signal_name(_SIGNALLED[0]))
        else:
            track.update(status="failed", error=str(exc))
    except Exception as exc:
        crash = exc
        track.update(status="failed", error=f"{type(exc).__name__}: {exc}")
    finally:
        wall = time.perf_counter() - t_wall
        gc.unfreeze()
        if bar is not None:
            bar.close()
        if recorder is not None:
            recorder.close()
        master.terminate()  # also on an error: FMUs free their instances and folders
        _write_fmu_log(master, out)
    if (csv or mat) and crash is None:
        table = pq.read_table(out / "signals.parquet")
        if csv:
            write_csv(table, out / "signals.csv")
        if mat:
            write_mat(table, out / "signals.mat")
    if realtime:
        lat = np.asarray(lateness) * 1e6
        track["realtime"] = {"late_ticks": int(lat.size), "ticks": n_ticks,
                             "jitter_us_median": float(np.median(lat)) if lat.size else 0.0,
                             "jitter_us_p99": float(np.percentile(lat, 99)) if lat.size
                             else 0.0, "jitter_us_max": float(lat.max()) if lat.size else 0.0}
    if judge is not None:
        track.update(judge.figures())
    track["time_reached_s"] = master.time_of(master.tick)
    summary = _write_results(cfg, master, out, wall, track)
    if crash is not None:
        raise crash
    return summary


def _write_fmu_log(master: Master, out: Path) -> None:
    """What the FMU components logged, into fmu.log in the run folder (not the terminal)."""
    parts = []
    for name, slot in master.slots.items():
        log = getattr(slot.component, "log", None)
        if log:
            parts.append(f"== {name} ({slot.component.path})\n" + "\n".join(log) + "\n")
    if parts:
        (out / "fmu.log").write_text("".join(parts))


def _write_results(cfg, master, out: Path, wall: float, track: dict) -> dict:
    sim = cfg.sim
    stop = float(sim["stop_time"])
    reached = track["time_reached_s"]
    comps, timing = {}, {}
    for name, s in master.slots.items():
        period = s.period * master.h0
        st = s.step_times.stats_us()
        misses = s.step_times.misses
        comps[name] = {"calls": s.calls, "period_s": period, **st, "deadline_misses": misses}
        timing[name] = {"period_s": period, "budget_us": period * 1e6, **st,
                        "deadline_misses": misses, "step_us_every": s.step_times.every,
                        "step_us": [round(x * 1e6, 3) for x in s.step_times.series]}
    events = []
    dropped_at = track.get("dropped_at")
    extra = {}
    if "plant" in master.slots:
        if dropped_at is not None:
            events.append({"type": "dropped", "time": dropped_at})
        for ev in cfg.data.get("scenario", {}).get("events", []):
            if ev.get("start", 0.0) >= stop:
                events.append({"type": "never_happened", "event": ev,
                               "reason": "starts at or after the stop time"})
        plant = master.slots["plant"].component
        if hasattr(plant, "extra"):  # in-process only; an FMU has just its outputs
            extra = plant.extra()
    events += [{"type": "saturated", "time": t} for t in track["saturated"]]
    for name, c in comps.items():
        if c["deadline_misses"]:
            events.append({"type": "deadline_misses", "component": name,
                           "count": c["deadline_misses"]})
    events += [{"type": "unsolved_qp", "component": c, "time": t}
               for c, t in track["unsolved"]]
    # max_slip_mm covers the time the box was held; rms_tracking_error_mm,
    # min_friction_reserve_n and rms_disturbance_error_n the held time from the reference's t0.
    status = {"status": track["status"], "time_reached_s": track["time_reached_s"]}
    for k in ("error", "signal"):
        if k in track:
            status[k] = track[k]
    summary = {**status, "held": dropped_at is None, "dropped_at": dropped_at,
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
               "joint_torques": track.get("joint_torques"),
               "rtf": reached / wall if wall > 0 else None, "wall_s": wall,
               "mode": sim.get("mode"),
               "model_mismatch": model_mismatch(cfg, {n: sl.component
                                                      for n, sl in master.slots.items()}),
               "saturated_qps": len(track["saturated"]),
               "unsolved_qps": len(track["unsolved"]), **extra, "components": comps}
    if "realtime" in track:
        summary["realtime"] = track["realtime"]
    if track.get("stopped_after_drop"):
        summary["stopped_after_drop"] = True
    (out / "events.json").write_text(json.dumps(events, indent=1))
    (out / "timing.json").write_text(json.dumps({"rtf": reached / wall if wall > 0 else None,
                                                 "components": timing}))
    (out / "summary.json").write_text(json.dumps(summary, indent=1))
    return summary
