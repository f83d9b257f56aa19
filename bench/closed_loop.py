"""Closed-loop benchmark: experiment A's tick in-process against DART's own step and against
the same stack as FMI 2 FMUs, the two masters alternated tick by tick in one process.

Both masters run mode ``mpc_neso_ac`` of experiment A from the same configuration and seed;
at each base tick the in-process master steps one tick, then the all-FMU master steps the
same tick, each timed. So the two sides see the same machine load at the same moments, and
their ratio holds on a shared, noisy machine (a figure taken at another moment is not a
comparison). In the in-process plant every DART ``world.step`` is timed too (the plant's
``dart_step_times``), the floor the tick is measured against.

Figures (us):

* ``tick_us``: wall time of ``Master.step_tick`` (every due component's full call plus the
  master's own work), median and p99; ``world_step_us``: DART's step; their ratio;
* ``components_us``: each component's full call (set inputs + step + get outputs), as the
  master times it;
* ``master_us_per_tick``: the ticks' total wall time minus the components' full calls, per
  tick;
* ``fmu_tick_us``, ``fmu_per_inprocess``: the all-FMU tick and its ratio to the in-process
  one; ``fmu_call_overhead_in_loop_us``: per component, its FMU full call minus its
  in-process full call in those two runs (medians);
* ``fmu_call_overhead_us``, ``trivial_pythonfmu_call_us``, ``fmu_overhead_per_trivial``
  (the largest ratio over the 1 kHz components), from ``bench/fmu.py``'s functions: each
  component on experiment A's recorded inputs, in-process, as its FMU and as a trivial
  pythonfmu FMU with the same variables and an empty step, alternated call by call;
* ``rtf_in_process``, ``rtf_all_fmu``: simulated time over the ticks' wall time;
* ``tick_us_alone``, ``master_us_per_tick_alone``: the in-process master run by itself
  afterwards (as ``duet run`` runs it): alternated with the FMU master, each of its ticks
  starts with caches the other one filled.

``python bench/closed_loop.py [--seconds S] [--fmus DIR] [--json]``: FMI 2 FMUs from DIR
(default build/fmus/fmi2, built there when missing or out of date). ``--json`` prints one
JSON object on stdout and nothing else.

``--against COMMIT`` instead compares the in-process tick under this tree's master with the
same tick under COMMIT's master (``bench/_previous.py``), each stepping a stack of its own,
alternated tick by tick (who goes first swapped every tick): ``tick_us`` and
``master_us_per_tick`` of both, and their ratios.
"""

from __future__ import annotations

import argparse
import contextlib
import gc
import io
import json
import sys
import tempfile
import time
from pathlib import Path

import _path  # (must come first: keeps this folder from shadowing packages)
import numpy as np

from fmu.export.build import build_fmus
from fmu.importer import exit_now
from orchestrator.config import load
from orchestrator.run import build_master

ROOT = Path(__file__).resolve().parent.parent
MODE = "mpc_neso_ac"
FAST = ("plant", "reference", "observer", "admittance")  # the 1 kHz components


def _master(seconds: float, fmu_dir: Path | None):
    cfg = load(ROOT / "configs" / "experiment_a.toml", MODE,
               [f"simulation.stop_time={seconds}"], fmu_dir=fmu_dir)
    m = build_master(cfg)
    m.initialize()
    return m, cfg.ticks(seconds)


def _quantiles(a) -> dict:
    a = np.asarray(a) * 1e6
    return {"median": float(np.median(a)), "p99": float(np.percentile(a, 99))}


def alternated(seconds: float, fmu_dir: Path) -> dict:
    """Step the in-process and the all-FMU master tick by tick, each timed (module doc)."""
    inproc, n = _master(seconds, None)
    fmu, _ = _master(seconds, fmu_dir)
    gc.freeze()  # as orchestrator.run does for a run
    plant = inproc.slots["plant"].component.plant
    plant.dart_step_times = world = []
    ticks = {"in": np.empty(n), "fmu": np.empty(n)}
    clock = time.perf_counter
    for k in range(n):
        t0 = clock()
        inproc.step_tick()
        t1 = clock()
        fmu.step_tick()
        t2 = clock()
        ticks["in"][k], ticks["fmu"][k] = t1 - t0, t2 - t1
    comp_total = sum(s.step_times.total for s in inproc.slots.values())
    res = {
        "mode": MODE, "seconds": seconds, "ticks": n,
        "held": bool(inproc.visible("plant", "dropped")[0] == 0),
        "held_all_fmu": bool(fmu.visible("plant", "dropped")[0] == 0),
        "tick_us": _quantiles(ticks["in"]),
        "world_step_us": {"median": float(np.median(world) * 1e6)},
        "components_us": {name: {"median": s.step_times.quantile(0.5) * 1e6,
                                 "p99": s.step_times.quantile(0.99) * 1e6}
                          for name, s in inproc.slots.items()},
        "master_us_per_tick": (ticks["in"].sum() - comp_total) / n * 1e6,
        "fmu_tick_us": _quantiles(ticks["fmu"]),
        "fmu_components_us": {name: {"median": s.step_times.quantile(0.5) * 1e6}
                              for name, s in fmu.slots.items()},
        "rtf_in_process": seconds / ticks["in"].sum(),
        "rtf_all_fmu": seconds / ticks["fmu"].sum(),
    }
    res["tick_per_world_step"] = res["tick_us"]["median"] / res["world_step_us"]["median"]
    res["fmu_per_inprocess"] = res["fmu_tick_us"]["median"] / res["tick_us"]["median"]
    res["fmu_call_overhead_us"] = {
        name: res["fmu_components_us"][name]["median"] - c["median"]
        for name, c in res["components_us"].items()}
    inproc.terminate()
    fmu.terminate()
    return res


def ticks_alone(m, n: int) -> tuple[np.ndarray, float]:
    """Step the initialized master ``m`` by itself for ``n`` ticks, each timed (the GC
    frozen, as orchestrator.run does for a run): the tick times and the master's own cost
    per tick in us (the ticks' wall time minus the components' full calls)."""
    gc.freeze()
    ticks = np.empty(n)
    clock = time.perf_counter
    for k in range(n):
        t0 = clock()
        m.step_tick()
        ticks[k] = clock() - t0
    comp_total = sum(s.step_times.total for s in m.slots.values())
    m.terminate()
    gc.unfreeze()
    return ticks, (ticks.sum() - comp_total) / n * 1e6


def alone(seconds: float) -> dict:
    """The in-process master by itself (no FMU master stepped between its ticks, as in a
    run): its tick and its own cost per tick."""
    m, n = _master(seconds, None)
    ticks, own = ticks_alone(m, n)
    return {"tick_us_alone": _quantiles(ticks), "master_us_per_tick_alone": own}


def with_trivial(res: dict, fmu_dir: Path, record_s: float) -> dict:
    """The per-call FMU overhead and the trivial-FMU floor from bench/fmu.py: each component
    on experiment A's recorded inputs, in-process, as its FMU and as a trivial pythonfmu FMU
    with the same variables and an empty step, alternated call by call."""
    mod = _path.sibling("fmu")
    rec = mod.record(record_s)
    rows = {}
    with tempfile.TemporaryDirectory(prefix="duet_bench_") as tmp:
        for kind in mod.KINDS:
            folder = Path(tmp) / kind
            folder.mkdir()
            rows[kind] = mod.side_by_side(kind, rec[kind], fmu_dir / f"{kind}.fmu",
                                          mod.trivial_fmu(kind, folder),
                                          mod.trivial_fmu(kind, folder, floor=True))
    res["fmu_call_overhead_in_loop_us"] = res.pop("fmu_call_overhead_us")
    res["fmu_call_overhead_us"] = {k: r["overhead"] for k, r in rows.items()}
    res["trivial_pythonfmu_call_us"] = {k: r["trivial"] for k, r in rows.items()}
    res["fmu_overhead_per_trivial"] = max(rows[k]["overhead"] / rows[k]["trivial"]
                                          for k in FAST)
    res["fmu_outputs_identical"] = all(r["identical"] for r in rows.values())
    return res


def _remastered(master_module, built):
    """The stack of ``built`` (this tree's wiring) under ``master_module``'s Master."""
    mm = master_module
    return mm.Master(built.h0, [mm.Slot(s.name, s.component, s.period, s.visible, s.latency)
                                for s in built.slots.values()],
                     [mm.Connection(c.source, c.output, c.target, c.input, c.delay)
                      for c in built.connections], order=built.order)


def against(seconds: float, commit: str) -> dict:
    """This tree's master and ``commit``'s, each on its own stack of experiment A, stepped
    in turn tick by tick, each tick timed (module docstring)."""
    import fmu.system.master as this_master

    cfg = load(ROOT / "configs" / "experiment_a.toml", MODE, [f"simulation.stop_time={seconds}"])
    n = cfg.ticks(seconds)
    sides = {"before": _remastered(_path.previous_master(commit),
                                   build_master(cfg)),
             "now": _remastered(this_master, build_master(cfg))}
    for m in sides.values():
        m.initialize()
    gc.freeze()
    ticks = {k: np.empty(n) for k in sides}
    clock = time.perf_counter
    order = list(sides.items())
    for k in range(n):
        for side, m in order if k % 2 else order[::-1]:
            t0 = clock()
            m.step_tick()
            ticks[side][k] = clock() - t0
    gc.unfreeze()
    res = {"mode": MODE, "seconds": seconds, "ticks": n, "against": commit}
    for side, m in sides.items():
        comp_total = sum(s.step_times.total for s in m.slots.values())
        res[side] = {"tick_us": _quantiles(ticks[side]),
                     "master_us_per_tick": (ticks[side].sum() - comp_total) / n * 1e6,
                     "held": bool(m.visible("plant", "dropped")[0] == 0)}
        m.terminate()
    res["tick_now_per_before"] = (res["now"]["tick_us"]["median"]
                                  / res["before"]["tick_us"]["median"])
    res["master_now_per_before"] = (res["now"]["master_us_per_tick"]
                                    / res["before"]["master_us_per_tick"])
    return res


def _print_against(res: dict) -> None:
    print(f"experiment A, mode {MODE}, {res['seconds']:g} s: this tree's master against "
          f"{res['against']}'s, each on its own stack, alternated tick by tick")
    for side in ("before", "now"):
        r = res[side]
        print(f"  {side:<7} tick {r['tick_us']['median']:.1f} us median (p99 "
              f"{r['tick_us']['p99']:.1f}), master's own cost {r['master_us_per_tick']:.2f} us "
              f"per tick, held {r['held']}")
    print(f"  now / before: tick {res['tick_now_per_before']:.3f}, master's own cost "
          f"{res['master_now_per_before']:.3f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=3.0, help="simulated time")
    ap.add_argument("--fmus", type=Path, default=ROOT / "build" / "fmus" / "fmi2")
    ap.add_argument("--record", type=float, default=1.0,
                    help="simulated seconds of recorded inputs for the per-call comparison")
    ap.add_argument("--json", action="store_true", help="one JSON object on stdout")
    ap.add_argument("--against", metavar="COMMIT",
                    help="compare this tree's master with COMMIT's instead (module docstring)")
    args = ap.parse_args()
    quiet = io.StringIO()
    if args.against:
        res = against(args.seconds, args.against)
        print(json.dumps(res)) if args.json else _print_against(res)
        return
    try:
        with contextlib.redirect_stdout(quiet if args.json else sys.stdout):
            build_fmus(2, args.fmus)  # kept when up to date
            res = with_trivial(alternated(args.seconds, args.fmus), args.fmus, args.record)
            res.update(alone(args.seconds))
    except Exception as exc:  # the reason, then a non-zero exit
        print(f"bench/closed_loop.py: {exc}", file=sys.stderr)
        exit_now(1)
    if args.json:
        print(json.dumps(res))
        return
    print(f"experiment A, mode {MODE}, {args.seconds:g} s, both masters alternated tick "
          f"by tick (held: in-process {res['held']}, all-FMU {res['held_all_fmu']})")
    w = res["world_step_us"]["median"]
    print(f"tick in-process {res['tick_us']['median']:.0f} us median "
          f"(p99 {res['tick_us']['p99']:.0f}), DART world.step {w:.0f} us: "
          f"{res['tick_per_world_step']:.2f}x (target <= 3.0x, goal 2.5x)")
    print(f"master's own cost {res['master_us_per_tick']:.1f} us per tick alternated with the "
          f"FMU master, {res['master_us_per_tick_alone']:.1f} us run by itself (target <= 20)")
    print(f"all-FMU tick {res['fmu_tick_us']['median']:.0f} us: "
          f"{res['fmu_per_inprocess']:.2f}x in-process (target <= 1.5x); RTF in-process "
          f"{res['rtf_in_process']:.2f}, all-FMU {res['rtf_all_fmu']:.2f}")
    print(f"\n{'component':<12}{'median':>9}{'p99':>9}{'FMU':>9}{'overhead':>10}{'trivial':>9}")
    triv = res.get("trivial_pythonfmu_call_us") or {}
    for name, c in res["components_us"].items():
        t = triv.get(name)
        print(f"{name:<12}{c['median']:>9.1f}{c['p99']:>9.1f}"
              f"{res['fmu_components_us'][name]['median']:>9.1f}"
              f"{res['fmu_call_overhead_us'].get(name, float('nan')):>10.1f}"
              f"{'' if t is None else f'{t:.1f}':>9}")
    fast = sum(res["components_us"][k]["median"] for k in ("reference", "observer",
                                                           "admittance"))
    slow = sum(res["components_us"][k]["median"] for k in ("mpc", "contact_qp"))
    print(f"\nreference + observer + admittance {fast:.1f} us (target <= 30); "
          f"MPC + contact QP {slow:.1f} us (target <= 100)")
    if res.get("fmu_overhead_per_trivial") is not None:
        print(f"FMU overhead over the trivial FMU's, largest of the 1 kHz components: "
              f"{res['fmu_overhead_per_trivial']:.2f}x (target <= 1.5x)")


if __name__ == "__main__":
    main()
    sys.stdout.flush()
    exit_now(0)  # past pythonfmu's exit-time finalizer (fmu.importer)
