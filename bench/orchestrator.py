"""Orchestrator benchmark: the master's own cost per 1 ms tick, this tree's master against an
earlier commit's, the two alternated run by run in one process; and experiment A's real-time
factor through ``duet run``'s code.

* trivial components: six components with nothing to compute, wired like the stack's loop
  (four at 1 kHz, two at 10 Hz in Gauss-Seidel order): wall time per tick, with per-step
  timing on (as in a run) and off;
* the real stack: experiment A, mode ``mpc_neso_ac``, each master run by itself on a fresh
  stack (``gc.freeze`` as a run does): the ticks' wall time minus the components' full calls
  (set inputs + step + get outputs), per tick.

Each round runs the earlier master, then this tree's (the order swapped every other round),
so both see the machine as it is at that moment; medians over the rounds.

``python bench/orchestrator.py [--against COMMIT] [--rounds R] [--seconds S]``: COMMIT is
the baseline (default: the commit before the lean tick loop).
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import _path  # (must come first: keeps this folder from shadowing packages)
import numpy as np

import fmu.system.master as this_master
from fmu.component import Component, Variable
from orchestrator.config import load
from orchestrator.run import build_master, run

ROOT = Path(__file__).resolve().parent.parent
BEFORE = "9e9ab67"  # the master before its lean tick loop
MODE = "mpc_neso_ac"


class Trivial(Component):
    """One input, one output, nothing computed."""

    variables = (Variable("u", "input", 6), Variable("y", "output", 6))

    def initialize(self):
        self.y = {"y": np.zeros(6)}

    def do_step(self, t, h):
        pass

    def get_outputs(self):
        return self.y


def trivial_tick_us(master_module, ticks: int, timed: bool) -> float:
    """Wall time per tick (us) of 6 trivial components wired like the stack's loop."""
    names = ["plant", "reference", "observer", "mpc", "contact_qp", "admittance"]
    periods = [1, 1, 1, 100, 100, 1]
    mm = master_module
    slots = [mm.Slot(n, Trivial(), p) for n, p in zip(names, periods, strict=True)]
    conns = [mm.Connection(a, "y", b, "u") for a, b in zip(names, names[1:] + names[:1],
                                                           strict=True)]
    m = mm.Master(1e-3, slots, conns, order=["mpc", "contact_qp"], time_steps=timed)
    m.initialize()
    t = time.perf_counter()
    m.run(ticks)
    return (time.perf_counter() - t) / ticks * 1e6


def stack_master_us(master_module, seconds: float) -> float:
    """Experiment A's stack under ``master_module``'s Master, run by itself: the master's own
    cost per tick (us)."""
    cfg = load(ROOT / "configs" / "experiment_a.toml", MODE,
               [f"simulation.stop_time={seconds}"])
    built = build_master(cfg)  # this tree's wiring, re-mastered by the module under test
    m = master_module.Master(built.h0, [master_module.Slot(s.name, s.component, s.period,
                                                           s.visible, s.latency)
                                        for s in built.slots.values()],
                             [master_module.Connection(c.source, c.output, c.target, c.input,
                                                       c.delay) for c in built.connections],
                             order=built.order)
    m.initialize()
    return _path.sibling("closed_loop").ticks_alone(m, cfg.ticks(seconds))[1]


def alternated(before, rounds: int, seconds: float) -> dict:
    """Each figure for the earlier master and this tree's, run in turn, ``rounds`` times."""
    figures = {"trivial_timed": lambda mm: trivial_tick_us(mm, 20_000, True),
               "trivial_untimed": lambda mm: trivial_tick_us(mm, 20_000, False),
               "stack": lambda mm: stack_master_us(mm, seconds)}
    res = {k: {"before": [], "now": []} for k in figures}
    for r in range(rounds):
        order = (("before", before), ("now", this_master))
        for side, mm in order if r % 2 == 0 else order[::-1]:
            for key, f in figures.items():
                res[key][side].append(f(mm))
    return {k: {side: float(np.median(v)) for side, v in sides.items()}
            for k, sides in res.items()}


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--against", default=BEFORE, help="the baseline commit")
    ap.add_argument("--rounds", type=int, default=4)
    ap.add_argument("--seconds", type=float, default=3.0,
                    help="simulated seconds of each real-stack run")
    ap.add_argument("--rtf-seconds", type=float, default=12.0,
                    help="experiment A's stop time for the real-time factor")
    args = ap.parse_args(argv)
    try:
        before = _path.previous_master(args.against)
    except RuntimeError as exc:
        raise SystemExit(f"bench/orchestrator.py: {exc}") from None
    res = alternated(before, args.rounds, args.seconds)
    print(f"Orchestrator benchmark (1 ms base tick): this tree's master against {args.against}'s,"
          f" alternated run by run, medians of {args.rounds} rounds (us per tick)\n")
    print(f"{'figure':<60}{'before':>9}{'now':>9}{'now/before':>12}")
    rows = (("trivial_untimed", "6 trivial components, untimed"),
            ("trivial_timed", "6 trivial components, timed (as in duet run)"),
            ("stack", f"master's own cost, experiment A {MODE} (target <= 20)"))
    for key, label in rows:
        b, n = res[key]["before"], res[key]["now"]
        print(f"{label:<60}{b:>9.1f}{n:>9.1f}{n / b:>12.2f}")
    cfg = load(ROOT / "configs" / "experiment_a.toml", MODE,
               [f"simulation.stop_time={args.rtf_seconds}"])
    with tempfile.TemporaryDirectory() as out:
        s = run(cfg, out, progress=False)
    comp_us = sum(c["step_us_mean"] * c["calls"] for c in s["components"].values())
    ticks = args.rtf_seconds * 1000
    wall_us = s["wall_s"] / ticks * 1e6
    print(f"\nexperiment A, {MODE}, {args.rtf_seconds:g} s simulated through duet run's code: "
          f"real-time factor {s['rtf']:.2f}")
    print(f"  wall per tick {wall_us:.1f} us, of which the components' full calls "
          f"{comp_us / ticks:.1f} us; box held: {s['held']} (dropped at {s['dropped_at']})")


if __name__ == "__main__":
    main()
