"""Orchestrator benchmark: the master's own cost per 1 ms tick with trivial components, and
experiment A's real-time factor with the in-process components, in one run.

``python bench/orchestrator.py [--seconds S]``.
"""

from __future__ import annotations

import argparse
import tempfile
import time

import _path  # noqa: F401  (must come first: keeps this folder from shadowing packages)
import numpy as np

from fmu.component import Component, Variable
from orchestrator.config import load
from orchestrator.master import Connection, Master, Slot
from orchestrator.run import run


class Trivial(Component):
    """One input, one output, nothing computed."""

    variables = (Variable("u", "input", 6), Variable("y", "output", 6))

    def initialize(self):
        self.y = {"y": np.zeros(6)}

    def do_step(self, t, h):
        pass

    def get_outputs(self):
        return self.y


def master_overhead(ticks: int, timed: bool) -> float:
    """Wall time per tick (us) of 6 trivial components wired like the stack's loop."""
    names = ["plant", "reference", "observer", "mpc", "contact_qp", "admittance"]
    periods = [1, 1, 1, 100, 100, 1]
    slots = [Slot(n, Trivial(), p) for n, p in zip(names, periods, strict=True)]
    conns = [Connection(a, "y", b, "u") for a, b in zip(names, names[1:] + names[:1],
                                                         strict=True)]
    m = Master(1e-3, slots, conns, order=["mpc", "contact_qp"], time_steps=timed)
    m.initialize()
    t = time.perf_counter()
    m.run(ticks)
    return (time.perf_counter() - t) / ticks * 1e6


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=12.0, help="experiment A's stop time")
    args = ap.parse_args(argv)
    untimed = master_overhead(20_000, timed=False)
    timed = master_overhead(20_000, timed=True)
    cfg = load("configs/experiment_a.toml", overrides=[f"simulation.stop_time={args.seconds}"])
    with tempfile.TemporaryDirectory() as out:
        s = run(cfg, out, progress=False)
    comp_us = sum(c["step_us_median"] * c["calls"] for c in s["components"].values())
    ticks = args.seconds * 1000
    print("Orchestrator benchmark (1 ms base tick)\n")
    print(f"master overhead per tick, 6 trivial components:     {untimed:8.1f} us")
    print(f"  ... with per-step timing on (as in duet run):     {timed:8.1f} us")
    print(f"experiment A, mpc_neso_ac, {args.seconds:g} s simulated:")
    print(f"  real-time factor:                                 {s['rtf']:8.2f}")
    wall_us = s["wall_s"] / ticks * 1e6
    print(f"  wall per tick:                                    {wall_us:8.1f} us")
    print(f"  of which components (sum of median steps):        {comp_us / ticks:8.1f} us")
    print(f"  box held: {s['held']} (dropped at {s['dropped_at']})")


if __name__ == "__main__":
    main()
