"""Sweeps: many independent runs of one base configuration, on Ray or one after the other.

A sweep file (TOML)::

    [sweep]
    base = "experiment_a.toml"      # relative to the sweep file
    modes = ["mpc_ac", "mpc_neso_ac"]
    seed = 7
    metrics = ["held", "dropped_at", "max_slip_mm"]   # keys of each run's summary.json
    set = ["simulation.stop_time=6.0"]               # optional overrides for every point
    timeout = 600                                    # s per run (Ray only), optional

    [grid]                                # every combination, or
    "components.plant.parameters.box_mass" = [0.2, 0.4]

    [random]                              # `samples` uniform draws from the ranges
    samples = 20
    "components.plant.parameters.mu" = [0.1, 0.4]

The points are the varied values times the modes, numbered in that order. Point i runs with
``simulation.seed`` drawn from the sweep seed and i, so the sweep is reproducible and any
point can be re-run alone: its resolved configuration is ``OUT/runs/NNNN/config.toml``.
Every point's configuration is loaded and checked before the first run: a bad one stops
the sweep at once, naming the point. A point is identified by its content (``point_id``:
a hash of its base configuration's text, its mode and its overrides), so results are
matched to points by what they ran, not by their number.

Results are appended to ``OUT/results.jsonl`` as runs finish (``OUT/sweep.parquet`` is
rewritten from it, one row per point); running the same sweep into the same folder skips
finished points (``retry_failed``: and runs the failed ones again). A folder that holds
another sweep's results (points the new sweep does not have) is refused unless
``restart``, which moves the old results aside to ``OUT.previous``. A torn last line of
results.jsonl (a killed sweep) is dropped and the file repaired. One sweep per folder at a
time (``flock`` on ``OUT/.sweep.lock``). A run that fails (an exception, a component's
failure, a timeout) is a row with status ``failed`` and its error; the others go on, and
the command then exits with 3.
"""

from __future__ import annotations

import fcntl
import hashlib
import itertools
import json
import math
import os
import shutil
import socket
import time
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import numbers
from .config import ConfigError, toml_value
from .run_notes import SUMMARY

SWEEP_KEYS = {"base", "modes", "seed", "metrics", "set", "timeout"}
#: what a sweep may collect from each run: the figures of its summary.json
#: (orchestrator.run._write_results; a test runs one and checks every name is there)
#: the summary figures a sweep may tabulate: run_notes.SUMMARY's, less those that are tables
#: or appear only when a run failed
METRICS = tuple(k for k in SUMMARY if k not in ("error", "signal", "joint_torques",
                                                "model_mismatch"))
MAX_POINTS = 10**6  #: the most draws of a [random] sweep
DEFAULT_METRICS = ("held", "dropped_at", "max_slip_mm", "rms_tracking_error_mm",
                   "max_friction_cone_violation", "rtf")


@dataclass
class Point:
    """One run of a sweep."""

    index: int
    mode: str | None
    values: dict  # dotted key -> value
    seed: int
    base: str
    overrides: list = field(default_factory=list)

    @property
    def key(self) -> str:
        return f"{self.index:04d}"

    @property
    def point_id(self) -> str:
        """What the point runs, hashed: its base configuration's text, mode and overrides."""
        h = hashlib.sha256(Path(self.base).read_bytes())
        h.update(json.dumps([self.mode, self.override_list()]).encode())
        return h.hexdigest()[:16]

    def override_list(self) -> list[str]:
        return (list(self.overrides) + [f"{k}={toml_value(v)}" for k, v in self.values.items()]
                + [f"simulation.seed={self.seed}"])


@dataclass
class Sweep:
    """A parsed sweep file."""

    source: Path
    base: Path
    modes: list
    seed: int
    metrics: list
    overrides: list
    timeout: float | None
    varied: list  # dotted keys
    points: list


def point_seed(sweep_seed: int, index: int) -> int:
    """A run's seed from the sweep's seed and the point's index."""
    return int(np.random.SeedSequence([int(sweep_seed), int(index)]).generate_state(1)[0])


def load_sweep(path: str | Path) -> Sweep:
    """Read and check a sweep file; every problem is a ConfigError naming the field."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read the sweep file ({exc.strerror})") from None
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{path}: not a UTF-8 text file (byte {exc.start}: "
                          f"{exc.reason})") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: TOML syntax error: {exc}") from None
    for k in data:
        if k not in ("sweep", "grid", "random"):
            raise ConfigError(f"{path}: unknown section [{k}]; expected sweep, grid, random")
    sw = data.get("sweep")
    if not isinstance(sw, dict) or "base" not in sw:
        raise ConfigError(f"{path}: [sweep] base (the run configuration) is missing")
    for k in sw:
        if k not in SWEEP_KEYS:
            raise ConfigError(f"{path}: [sweep] unknown key {k!r}; expected "
                              f"{', '.join(sorted(SWEEP_KEYS))}")
    if not isinstance(sw["base"], str) or not sw["base"]:
        raise ConfigError(f"{path}: [sweep] base must be the path of a run configuration, "
                          f"got {sw['base']!r}")
    base = (path.parent / sw["base"]).resolve()
    if not base.exists():
        raise ConfigError(f"{path}: [sweep] base {sw['base']!r}: no file {base}")
    modes = sw.get("modes", [None])
    if not isinstance(modes, list) or not modes:
        raise ConfigError(f"{path}: [sweep] modes must be a non-empty list")
    seed = numbers.seed(f"{path}: [sweep] seed", sw.get("seed", 0), error=ConfigError)
    metrics = sw.get("metrics", list(DEFAULT_METRICS))
    for name in ("metrics", "set"):
        v = sw.get(name, [])
        if not isinstance(v, list) or not all(isinstance(x, str) for x in v):
            raise ConfigError(f"{path}: [sweep] {name} must be a list of strings, got {v!r}")
    unknown = [m for m in metrics if m not in METRICS]
    if unknown:
        raise ConfigError(f"{path}: [sweep] metrics: unknown {', '.join(map(repr, unknown))}; "
                          f"a metric is one of {', '.join(METRICS)}")
    timeout = sw.get("timeout")
    if timeout is not None:
        timeout = numbers.positive_time(f"{path}: [sweep] timeout", timeout, error=ConfigError)
    grid, rnd = data.get("grid"), data.get("random")
    if (grid is None) == (rnd is None):
        raise ConfigError(f"{path}: give exactly one of [grid] or [random]")
    if grid is not None:
        for k, v in grid.items():
            if not isinstance(v, list) or not v:
                raise ConfigError(f"{path}: [grid] {k!r} must be a non-empty list of values")
        varied = list(grid)
        combos = [dict(zip(varied, c, strict=True)) for c in itertools.product(*grid.values())]
    else:
        rnd = dict(rnd)
        if "samples" not in rnd:
            raise ConfigError(f"{path}: [random] samples (how many draws) is missing")
        n = numbers.number(f"{path}: [random] samples", rnd.pop("samples"), 1, MAX_POINTS,
                           integer=True, error=ConfigError)
        for k, v in rnd.items():
            if not isinstance(v, list) or len(v) != 2:
                raise ConfigError(f"{path}: [random] {k!r} must be [low, high] with low < high")
            lo, hi = (numbers.number(f"{path}: [random] {k!r} {end}", x, error=ConfigError)
                      for end, x in zip(("low", "high"), v, strict=True))
            if not lo < hi:
                raise ConfigError(f"{path}: [random] {k!r} must be [low, high] with low < high")
        varied = list(rnd)
        rng = np.random.default_rng(seed)
        draws = {k: rng.uniform(lo, hi, n) for k, (lo, hi) in rnd.items()}
        combos = [{k: float(draws[k][i]) for k in varied} for i in range(n)]
    points = []
    for combo in combos:
        for mode in modes:
            i = len(points)
            points.append(Point(i, mode, combo, point_seed(seed, i), str(base),
                                list(sw.get("set", []))))
    return Sweep(path, base, modes, seed, list(metrics), list(sw.get("set", [])), timeout,
                 varied, points)


def check_points(sweep: Sweep) -> None:
    """Load and check every point's configuration; the first bad one is a ConfigError."""
    from .config import load

    for p in sweep.points:
        try:
            load(p.base, p.mode, p.override_list())
        except ConfigError as exc:
            values = ", ".join(f"{k} = {toml_value(v)}" for k, v in p.values.items())
            raise ConfigError(f"{sweep.source}: point {p.key} ({p.mode}; {values}): "
                              f"{exc}") from None


# -- one run ---------------------------------------------------------------------------------


class PointTimeout(RuntimeError):
    """A point ran past the sweep's timeout. Not Python's TimeoutError: that is an OSError,
    which code reading files or compiling a law may catch and go on from (a point was seen
    to complete that way, its timeout swallowed)."""


def run_point(point: Point, out_dir: str, metrics: list, timeout: float | None = None) -> dict:
    """Run one point (in whatever process calls it) and return its result row.

    ``timeout`` (s) is enforced with SIGALRM in the calling thread when it is the main one
    (Ray runs tasks there; so does --workers 1).
    """
    import signal
    import threading

    from .config import load
    from .run import run

    row = _row(point, f"{socket.gethostname()}:{os.getpid()}")
    row["point_id"] = point.point_id
    t0 = time.perf_counter()
    run_dir = Path(out_dir) / "runs" / point.key
    alarm = timeout is not None and threading.current_thread() is threading.main_thread()
    if alarm:
        def _expired(signum, frame):
            raise PointTimeout(f"timed out after {timeout} s")
        old = signal.signal(signal.SIGALRM, _expired)
        signal.setitimer(signal.ITIMER_REAL, timeout)
    try:
        cfg = load(point.base, point.mode, point.override_list())
        summary = run(cfg, run_dir, progress=False, overwrite=True)
        row.update({m: summary.get(m) for m in metrics})
        row.update(status=summary["status"],
                   error=summary.get("error") or summary.get("signal", ""))
    except Exception as exc:  # a failed point is a result, not the end of the sweep
        row.update({m: None for m in metrics})
        row.update(status="failed", error=f"{type(exc).__name__}: {exc}")
    finally:
        if alarm:
            signal.setitimer(signal.ITIMER_REAL, 0)
            signal.signal(signal.SIGALRM, old)
    row["wall_s"] = time.perf_counter() - t0
    return row


# -- the sweep ---------------------------------------------------------------------------------


class SweepInterrupted(Exception):
    """SIGINT, SIGTERM or SIGHUP ended the sweep (the points finished before it are kept)."""

    def __init__(self, signal_name: str):
        super().__init__(signal_name)
        self.signal_name = signal_name


class Results:
    """results.jsonl (appended per run) and sweep.parquet (rewritten from it), one row per
    point: a later row of the same point replaces an earlier one."""

    def __init__(self, out: Path):
        self.out = out
        self.jsonl = out / "results.jsonl"
        self.rows: dict[str, dict] = {}
        if not self.jsonl.exists():
            return
        lines = self.jsonl.read_text().splitlines()
        for i, line in enumerate(lines):
            if not line.strip():
                continue
            try:
                row = json.loads(line)
                if not isinstance(row, dict) or not isinstance(row.get("status"), str):
                    raise ConfigError(f"{self.jsonl}: line {i + 1} is not a result row (a "
                                      "JSON object with a status); the results file is "
                                      "damaged (move it away to start over)")
            except json.JSONDecodeError:
                if i == len(lines) - 1:  # cut short by a kill: drop it and repair the file
                    self.jsonl.write_text("".join(line + "\n" for line in lines[:i]))
                    break
                raise ConfigError(f"{self.jsonl}: line {i + 1} is not JSON; the results "
                                  "file is damaged (move it away to start over)") from None
            self.rows[row.get("point_id", str(row.get("index")))] = row

    def done(self, retry_failed: bool) -> set[str]:
        return {k for k, r in self.rows.items()
                if r["status"] == "completed" or (r["status"] != "completed"
                                                  and not retry_failed)}

    def add(self, row: dict) -> None:
        self.rows[row["point_id"]] = row
        with self.jsonl.open("a") as f:
            f.write(json.dumps(row) + "\n")
        self.write_parquet()

    def sorted_rows(self) -> list[dict]:
        return sorted(self.rows.values(), key=lambda r: r["index"])

    def write_parquet(self) -> None:
        import pyarrow as pa
        import pyarrow.parquet as pq

        rows = self.sorted_rows()
        keys = list(dict.fromkeys(k for r in rows for k in r))
        cols = {k: [r.get(k) for r in rows] for k in keys}
        pq.write_table(pa.table(cols), self.out / "sweep.parquet")


def _lock(out: Path) -> int:
    fd = os.open(out / ".sweep.lock", os.O_RDWR | os.O_CREAT, 0o644)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        os.close(fd)
        raise ConfigError(f"{out}: another sweep is running into this folder") from None
    return fd


def run_sweep(sweep: Sweep, out: str | Path, workers: int | None = None,
              ray_address: str | None = None, retry_failed: bool = False,
              stop_after: int | None = None, progress: bool = True,
              restart: bool = False) -> list[dict]:
    """Run the sweep's unfinished points into ``out``; returns its rows, sorted by index.

    ``workers=1`` runs in this process, one after the other; otherwise on Ray (a local
    instance with ``workers`` CPUs, default all cores, or the cluster at ``ray_address``).
    ``stop_after`` ends after that many new runs (as an interruption would). Problems with
    the sweep itself (a bad point, a folder of another sweep, a damaged results file, a
    second sweep into the folder) are ConfigErrors, raised before anything runs.
    """
    check_points(sweep)
    out = Path(out)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ConfigError(f"--out {out}: cannot be the sweep's folder ({exc.strerror}"
                          + (": a file is in the way" if out.exists() else "") + ")") from None
    fd = _lock(out)
    try:
        ids = {p.point_id for p in sweep.points}
        results = Results(out)
        foreign = set(results.rows) - ids
        if foreign and not restart:
            raise ConfigError(f"{out}: holds results of {len(foreign)} point(s) this sweep "
                              "does not have (the sweep changed); give --restart to set "
                              "them aside and start over, or choose another --out")
        if foreign:
            os.close(fd)
            fd = None
            aside = out.with_name(out.name + ".previous")
            if aside.exists():
                shutil.rmtree(aside)
            out.rename(aside)
            out.mkdir(parents=True)
            fd = _lock(out)
            results = Results(out)
        (out / "sweep.toml").write_text(sweep.source.read_text())
        return _run_points(sweep, out, results, workers, ray_address, retry_failed,
                           stop_after, progress)
    finally:
        if fd is not None:
            os.close(fd)


def _run_points(sweep, out, results, workers, ray_address, retry_failed, stop_after,
                progress) -> list[dict]:
    done = results.done(retry_failed)
    todo = [p for p in sweep.points if p.point_id not in done]
    if stop_after is not None:
        todo = todo[:stop_after]
    from .progress import Progress

    bar = Progress(len(todo), "duet sweep", "run") if progress else None

    def finished(row):
        results.add(row)
        if bar is not None:
            n_failed = sum(r["status"] == "failed" for r in results.rows.values())
            bar.postfix(failed=n_failed)
            bar.update(1)

    try:
        if workers == 1 and ray_address is None:
            for p in todo:
                row = run_point(p, str(out), sweep.metrics, sweep.timeout)
                if row["status"] == "interrupted":  # SIGINT / SIGTERM: the sweep ends too
                    raise SweepInterrupted(row["error"])
                finished(row)
        elif todo:
            _run_on_ray(sweep, todo, out, workers, ray_address, finished)
    finally:
        if bar is not None:
            bar.close()
    results.write_parquet()
    ids = {p.point_id for p in sweep.points}
    return [r for r in results.sorted_rows() if r["point_id"] in ids]


RAY_PIDS = ".ray-pids.json"


def _descendants(pids: list[int]) -> list[int]:
    """The processes below ``pids`` (children, their children, ...), from Linux's /proc."""
    parent = {}
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                parent[int(d.name)] = int((d / "stat").read_text().rsplit(")", 1)[1].split()[1])
            except (OSError, IndexError, ValueError):
                continue
    out, frontier = [], set(pids)
    while frontier:
        kids = [p for p, pp in parent.items() if pp in frontier and p not in out]
        out += kids
        frontier = set(kids)
    return out


def _start_time(pid: int) -> str | None:
    """A running process's start time (clock ticks since boot); None if it is gone (or a
    zombie, which is gone but for its parent's wait)."""
    try:
        fields = (Path("/proc") / str(pid) / "stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return None
    return None if fields[0] == "Z" else fields[19]


def end_leftover_ray(out: Path) -> int:
    """End the Ray processes a killed sweep into ``out`` left running (recorded with their
    start times, so a reused process number is never touched); returns how many."""
    import signal as _signal

    f = out / RAY_PIDS
    if not f.exists():
        return 0
    alive = [pid for pid, started in json.loads(f.read_text()) if _start_time(pid) == started]
    ended = 0
    for pid in alive + _descendants(alive):
        try:
            os.kill(pid, _signal.SIGKILL)
            ended += 1
        except ProcessLookupError:
            pass
    f.unlink()
    return ended


def _run_on_ray(sweep, todo, out, workers, ray_address, finished) -> None:
    try:
        import ray
    except ImportError:
        raise ConfigError("duet sweep: Ray is not installed; install the sweep extra "
                          "(pip install 'duet[sweep]', which make does) or run with "
                          "--workers 1") from None
    import signal as _signal
    import threading

    started_here = not ray.is_initialized()
    if started_here:
        end_leftover_ray(out)
        kw = {"address": ray_address} if ray_address else {
            "num_cpus": workers or os.cpu_count() or 1}
        ray.init(include_dashboard=False, log_to_driver=False, **kw)
        if not ray_address:  # the local Ray's processes, for a sweep after a SIGKILL
            pids = _descendants([os.getpid()])
            (out / RAY_PIDS).write_text(json.dumps([[p, _start_time(p)] for p in pids]))
    old, noted = None, []
    if threading.current_thread() is threading.main_thread():
        # noted only: raising inside ray.wait's native code corrupts the call
        old = {s: _signal.signal(s, lambda signum, _f: noted.append(signum))
               for s in (_signal.SIGTERM, _signal.SIGINT, _signal.SIGHUP)
               if _signal.getsignal(s) is not _signal.SIG_IGN}
    remote = ray.remote(num_cpus=1, max_retries=0)(run_point)
    try:
        pending = {remote.remote(p, str(out), sweep.metrics, sweep.timeout): p for p in todo}
        while pending:
            ready, _ = ray.wait(list(pending), num_returns=1, timeout=0.2)
            if noted:
                raise SweepInterrupted(_signal.Signals(noted[0]).name)
            for ref in ready:
                p = pending.pop(ref)
                try:
                    finished(ray.get(ref))
                except Exception as exc:  # the worker process died (the run's own errors
                    finished(_failed_row(p, sweep, f"worker failed: {exc}"))  # are rows)
    finally:
        if old:
            for s_, h in old.items():
                _signal.signal(s_, h)
        if started_here:
            ray.shutdown()
            (out / RAY_PIDS).unlink(missing_ok=True)


def _row(p: Point, worker: str) -> dict:
    return {"index": p.index, "mode": p.mode, **p.values, "seed": p.seed, "worker": worker}


def _failed_row(p: Point, sweep: Sweep, error: str) -> dict:
    return {**_row(p, ""), "point_id": p.point_id, **{m: None for m in sweep.metrics},
            "status": "failed", "error": error, "wall_s": math.nan}
