"""A configuration's execution-time tables, checked and turned into the master's models.

``[components.NAME.timing]`` (a component's) and ``[simulation.order_timing]`` (the
Gauss-Seidel group's, one model for the members of ``[simulation] order``) have:

* ``execution``: a time in seconds; ``"measured"`` (the component's own wall time of each
  call times ``scale``, default 1: not bit-identical on rerun); a distribution
  ``{distribution = "normal", mean, std}`` (truncated at 0), ``{distribution = "uniform",
  low, high}`` or ``{distribution = "lognormal", median, sigma}``; or a recorded trace
  ``{trace = "file.csv"}`` (a header line, then one duration in seconds a line, cycled; the
  path relative to the working directory, as ``fmu`` and ``output``);
* ``overrun``: ``"skip"`` (default), ``"queue"`` or ``"abort"``: what a job still running at
  a later release does (the rules are in :mod:`fmu.system.master`).
* ``worker``: true or false, only under ``duet run --realtime`` (ignored without it): the
  component computes in a process of its own, its outputs visible when its reply comes
  (:mod:`fmu.system.worker`, the master's rule (W)); the default is true for a period of
  10 ms or more (not the plant). A table with ``worker`` alone has no model (without
  ``--realtime``: an execution time of 0, which changes nothing). In a worker the model
  can only be ``"measured"`` (scale 1) and the policy skip or queue.

Draws are seeded from ``[simulation] seed`` (:class:`fmu.system.execution.Timing`). Every
failure is ``error`` (the configuration's ConfigError) naming the file, table and field.
"""

from __future__ import annotations

import math
from pathlib import Path

from fmu.system import execution as ex
from fmu.system.execution import OVERRUNS, Timing

TIMING_KEYS = {"execution", "overrun", "scale", "worker"}
#: the shortest period (s) computed in a worker under --realtime when ``worker`` is not given
WORKER_PERIOD_S = 0.010
#: each distribution's fields, in the order its model takes them
DISTRIBUTIONS = {"normal": (ex.Normal, ("mean", "std")), "uniform": (ex.Uniform, ("low", "high")),
                 "lognormal": (ex.LogNormal, ("median", "sigma"))}
_FORMS = ('a time in s, "measured", {distribution = "normal", mean, std} (or "uniform" low, '
          'high; "lognormal" median, sigma) or {trace = "file.csv"}')


def timing_of(where: str, table, seed: int, error: type[Exception] = ValueError) -> Timing:
    """The model and policy of a timing table (``where`` names it, e.g. ``run.toml:
    [components.mpc.timing]``)."""
    if not isinstance(table, dict):
        raise error(f"{where}: must be a table, e.g. {{execution = 0.08, overrun = "
                    f"\"skip\"}}, got {table!r}")
    unknown = sorted(set(table) - TIMING_KEYS)
    if unknown:
        raise error(f"{where}: unknown key {unknown[0]!r}; expected "
                    f"{', '.join(sorted(TIMING_KEYS))}")
    if "worker" in table and not isinstance(table["worker"], bool):
        raise error(f"{where} worker: expected true or false, got {table['worker']!r}")
    if "execution" not in table and "worker" not in table:
        raise error(f"{where}: {' and '.join(sorted(table)) or 'an empty table'} without an "
                    "execution-time model (execution is missing)")
    if "scale" in table and table.get("execution") != "measured":
        raise error(f"{where} scale: only with execution = \"measured\"")
    overrun = table.get("overrun", "skip")
    if overrun not in OVERRUNS:
        raise error(f"{where} overrun: {overrun!r} is not one of {', '.join(OVERRUNS)}")
    if "execution" not in table:  # worker alone: no model (an execution time of 0)
        return Timing(ex.Constant(0.0), overrun, seed)
    return Timing(_model(where, table["execution"], table.get("scale", 1.0), error), overrun,
                  seed)


def in_worker(where: str, table: dict, period_s: float, is_plant: bool,
              error: type[Exception] = ValueError) -> bool:
    """Whether a component computes in a worker under --realtime: its table's ``worker``,
    else a period of at least WORKER_PERIOD_S without a simulated model (the plant never:
    it is the physics); a worker asked for with a simulated model or abort is ``error``."""
    simulated = "scale" in table or table.get("execution", "measured") != "measured"
    if not table.get("worker", True) or is_plant:
        return False
    if "worker" in table and simulated:
        raise error(f"{where} worker: in a worker the execution time is the real one; "
                    "execution can only be \"measured\" (scale 1) or left out")
    if "worker" in table and table.get("overrun") == "abort":
        raise error(f"{where} worker: overrun = \"abort\" cannot give up a worker's running "
                    "computation; use skip or queue")
    return "worker" in table or (not simulated and period_s >= WORKER_PERIOD_S - 1e-12)


def _made(where: str, make, error):
    """``make()``, its ValueError (which starts with the field's name) as ``error`` after
    ``where``."""
    try:
        return make()
    except ValueError as exc:
        raise error(f"{where}{exc}") from None


def _model(where: str, v, scale, error):
    """The model of an ``execution`` value."""
    if isinstance(v, str):
        if v != "measured":
            raise error(f"{where} execution: {v!r} is not a model; expected {_FORMS}")
        return _made(f"{where} ", lambda: ex.Measured(scale), error)
    if not isinstance(v, dict):
        return _made(f"{where} ", lambda: ex.Constant(v), error)
    if "trace" in v:
        if set(v) != {"trace"} or not isinstance(v["trace"], str):
            raise error(f"{where} execution: a trace is {{trace = \"file.csv\"}} alone, got "
                        f"{v!r}")
        return ex.Trace(read_trace(f"{where} execution.trace", v["trace"], error), v["trace"])
    name = v.get("distribution")
    if name not in DISTRIBUTIONS:
        raise error(f"{where} execution.distribution: {name!r} is not one of "
                    f"{', '.join(DISTRIBUTIONS)} (or give {{trace = \"file.csv\"}})")
    model, fields = DISTRIBUTIONS[name]
    given = set(v) - {"distribution"}
    if given != set(fields):
        raise error(f"{where} execution: a {name} distribution has exactly "
                    f"{' and '.join(fields)}, got {', '.join(sorted(given)) or 'neither'}")
    return _made(f"{where} execution.", lambda: model(*(v[f] for f in fields)), error)


def read_trace(where: str, path: str, error: type[Exception] = ValueError) -> tuple:
    """The durations of a trace file: a header line, then one duration (s, >= 0) a line."""
    try:
        lines = Path(path).read_text(encoding="utf-8").splitlines()
    except OSError as exc:
        raise error(f"{where}: cannot read {path} ({exc.strerror})") from None
    except UnicodeDecodeError:
        raise error(f"{where}: {path} is not a UTF-8 text file") from None
    if lines and _number(lines[0]) is not None:
        raise error(f"{where}: {path} line 1: a header line is expected (e.g. execution_s), "
                    f"got the number {lines[0].strip()!r}")
    out = []
    for i, line in enumerate(lines[1:], start=2):
        if not line.strip():
            continue
        d = _number(line)
        if d is None or not d >= 0:
            raise error(f"{where}: {path} line {i}: {line.strip()!r} is not a duration >= 0 s "
                        "(one column of seconds)")
        out.append(d)
    if not out:
        raise error(f"{where}: {path} has no durations (a header line, then one duration in "
                    "seconds a line)")
    return tuple(out)


def _number(text: str) -> float | None:
    """A finite number, or None."""
    try:
        x = float(text.strip())
    except ValueError:
        return None
    return x if math.isfinite(x) else None


def check_order_timing(where: str, sim: dict, comps: dict, error=ValueError) -> Timing | None:
    """The group's Timing of ``[simulation.order_timing]`` (None without one): it needs an
    order, whose members share one period and carry no model of their own (checked after
    the order itself; ``where`` is e.g. ``run.toml: [simulation``)."""
    if "order_timing" not in sim:
        return None
    timing = timing_of(f"{where}.order_timing]", sim["order_timing"], int(sim.get("seed", 0)),
                       error)
    order = sim.get("order") or []
    if not order:
        raise error(f"{where}.order_timing]: a model for the Gauss-Seidel group needs "
                    "[simulation] order")
    periods = {comps[n]["period"] for n in order}
    if len(periods) > 1:
        raise error(f"{where}.order_timing]: the members of the order "
                    f"({', '.join(order)}) must share one period, got "
                    f"{', '.join(repr(comps[n]['period']) + ' s' for n in order)}")
    own = [n for n in order if "timing" in comps[n]]
    if own:
        raise error(f"{where}.order_timing]: {', '.join(own)} also has a timing of its own "
                    f"([components.{own[0]}.timing]); the group carries one model")
    return timing
