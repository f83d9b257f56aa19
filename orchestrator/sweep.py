"""Sweeps: many independent runs of one base configuration, a batch (:mod:`orchestrator.batch`)
on Ray, on a pool of local processes, or one after the other in this process.

A sweep file (TOML)::

    [sweep]
    base = "experiment_a.toml"      # relative to the sweep file
    modes = ["mpc_ac", "mpc_neso_ac"]
    seed = 7
    metrics = ["held", "dropped_at", "max_slip_mm"]   # keys of each run's summary.json
    set = ["simulation.stop_time=6.0"]               # optional overrides for every point
    timeout = 600                                    # s per run, optional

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
time (``flock`` on ``OUT/.sweep.lock``; the folder is a
:class:`orchestrator.run_folder.SweepFolder`). A run that fails (an exception, a component's
failure, a timeout) is a row with status ``failed`` and its error; the others go on, and
the command then exits with 3.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import tomllib
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path

import numpy as np

from . import batch, numbers
from .config import ConfigError, toml_value
from .run_folder import FolderError, SweepFolder
from .run_notes import SUMMARY
from .signals import Interrupted, signal_name

SWEEP_KEYS = {"base", "modes", "seed", "metrics", "set", "timeout"}
#: the summary figures a sweep may tabulate (a test runs one and checks every name is
#: there): run_notes.SUMMARY's, less those that are tables, appear only when a run failed,
#: or only with an execution-time model
METRICS = tuple(k for k in SUMMARY if k not in ("error", "signal", "joint_torques",
                                                "model_mismatch", "execution_timing"))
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


def point_job(point: Point, out_dir: str | Path, metrics: list,
              timeout: float | None = None) -> batch.Job:
    """The batch job of one point: its run into ``out_dir/runs/NNNN``, its row the point's
    index, mode, values and seed, then ``worker``, ``point_id`` and the metrics."""
    fields = {"index": point.index, "mode": point.mode, **point.values, "seed": point.seed,
              "worker": "", "point_id": point.point_id, **{m: None for m in metrics}}
    return batch.Job(point.base, point.mode, tuple(point.override_list()),
                     str(Path(out_dir) / "runs" / point.key), fields,
                     partial(read_metrics, tuple(metrics)), timeout=timeout)


def read_metrics(metrics: tuple, run: batch.Finished) -> dict:
    """A point's metrics: the figures of its run's summary (None: not in it)."""
    return {m: run.summary.get(m) for m in metrics}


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


BACKENDS = ("ray", "pool")  #: where a sweep's runs go (default: ray; --workers 1: here)


def run_sweep(sweep: Sweep, out: str | Path, workers: int | None = None,
              ray_address: str | None = None, retry_failed: bool = False,
              stop_after: int | None = None, progress: bool = True,
              restart: bool = False, backend: str | None = None) -> list[dict]:
    """Run the sweep's unfinished points into ``out``; returns its rows, sorted by index.

    ``backend`` ``"ray"`` (the default): on Ray, a local instance with ``workers`` CPUs
    (default all cores) or the cluster at ``ray_address``; ``"pool"``: a pool of ``workers``
    local processes (default one per core). ``workers=1`` without ``ray_address`` runs in
    this process, one after the other, whichever backend. ``stop_after`` ends after that
    many new runs (as an interruption would). Problems with the sweep itself (a bad point, a
    folder of another sweep, a damaged results file, a second sweep into the folder, a
    backend that cannot run) are ConfigErrors, raised before anything runs.
    """
    check_points(sweep)
    runner = _backend(backend, workers, ray_address, Path(out))
    try:
        with SweepFolder(out) as folder:
            return _in_folder(sweep, folder, runner, retry_failed, stop_after, progress,
                              restart)
    except FolderError as exc:
        raise ConfigError(str(exc)) from None
    except Interrupted as exc:
        raise SweepInterrupted(signal_name(exc.signum)) from None
    except batch.Unavailable:
        raise ConfigError("duet sweep: Ray is not installed; install the sweep extra "
                          "(pip install 'duet[sweep]', which make does) or run with "
                          "--workers 1") from None


def _backend(name: str | None, workers: int | None, ray_address: str | None, out: Path):
    """The batch backend ``run_sweep`` describes."""
    if name not in (None, *BACKENDS):
        raise ConfigError(f"duet sweep: unknown backend {name!r}; one of {', '.join(BACKENDS)}")
    if name == "pool" and ray_address is not None:
        raise ConfigError("duet sweep: a Ray address is for the ray backend, not the pool")
    if name == "pool" or (workers == 1 and ray_address is None):
        return batch.Local(workers)
    return batch.Ray(workers, ray_address, state_dir=out)


def _in_folder(sweep, folder, runner, retry_failed, stop_after, progress,
               restart) -> list[dict]:
    out = folder.path
    ids = {p.point_id for p in sweep.points}
    results = Results(out)
    foreign = set(results.rows) - ids
    if foreign and not restart:
        raise ConfigError(f"{out}: holds results of {len(foreign)} point(s) this sweep "
                          "does not have (the sweep changed); give --restart to set "
                          "them aside and start over, or choose another --out")
    if foreign:
        folder.restart()
        results = Results(out)
    (out / "sweep.toml").write_text(sweep.source.read_text())
    done = results.done(retry_failed)
    todo = [p for p in sweep.points if p.point_id not in done]
    if stop_after is not None:
        todo = todo[:stop_after]
    jobs = [point_job(p, out, sweep.metrics, sweep.timeout) for p in todo]
    batch.run_batch(jobs, runner, results.add, "duet sweep" if progress else None)
    results.write_parquet()
    return [r for r in results.sorted_rows() if r["point_id"] in ids]
