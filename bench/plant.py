"""Plant benchmark: the plant's step (``Plant.step``, its outputs included) for one 1 ms step
of the transport scene (two arms squeezing the box, in contact, with sensor noise) against
DART's own ``world.step`` timed inside it (``Plant.dart_step_times``), over S seconds
simulated.

``python bench/plant.py [--seconds S] [--solver dantzig|fbf|both] [--before DIR]`` prints the
medians and p99s and the ratio of the medians. With ``--before DIR`` (the folder of another
source tree of Duet, e.g. ``git worktree add DIR COMMIT``), that tree's plant is stepped too,
alternated with this one's step by step in the same process, so that both figures share the
machine's state; its ``plant_dart`` (and ``sensors``, when it has them) are imported first
and then renamed, so that this tree's are imported afresh. The packages timed otherwise are
those Python imports (an installed checkout; ``PYTHONPATH=.`` for this one).
"""

from __future__ import annotations

import argparse
import importlib
import sys
import time
from pathlib import Path

import _path  # noqa: F401  (must come first: keeps this folder from shadowing packages)
import numpy as np

SCENE = {"pad_preload": 10.0, "table": False, "ft_force_noise": 0.05,
         "ft_torque_noise": 0.002, "camera_noise": 5e-4}
PLANT_PACKAGES = ("plant_dart", "sensors")


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=5.0)
    ap.add_argument("--solver", choices=("dantzig", "fbf", "both"), default="both")
    ap.add_argument("--before", type=Path, help="another source tree whose plant to alternate")
    args = ap.parse_args(argv)
    solvers = ("dantzig", "fbf") if args.solver == "both" else (args.solver,)
    sides = {}
    if args.before is not None:
        sides[f"before ({args.before.name})"] = plant_of(args.before)
    from plant_dart.plant import Plant

    sides = {"this tree": Plant, **sides}
    for solver in solvers:
        report(solver, args.seconds, measure(sides, solver, args.seconds))


def plant_of(tree: Path):
    """The Plant class of another source tree: its plant packages imported from there, then
    renamed ``before_...`` in sys.modules (the modules keep their references to each other).
    Call it before this tree's plant is imported."""
    if any(n.split(".")[0] in PLANT_PACKAGES for n in sys.modules):
        raise RuntimeError("plant_of: a plant package is imported already")
    sys.path.insert(0, str(tree.resolve()))
    try:
        plant = importlib.import_module("plant_dart.plant")
    finally:
        sys.path.pop(0)
    for name in [n for n in sys.modules if n.split(".")[0] in PLANT_PACKAGES]:
        sys.modules[f"before_{name}"] = sys.modules.pop(name)
    return plant.Plant


def commands(k: int) -> dict:
    """Small joint velocity commands that keep the arms moving (as a controller's would)."""
    a = 0.02 * np.sin(2 * np.pi * k / 500.0 + np.arange(7))
    return {"qd_l": a, "qd_r": -a}


def measure(sides: dict, solver: str, seconds: float) -> dict:
    """Step every side once per tick, in turn (ABBA), timing each step and its DART steps."""
    plants = {}
    for name, cls in sides.items():
        p = cls({**SCENE, "lcp_solver": solver})
        p.reset(0)
        p.dart_step_times = []
        plants[name] = p
    h = next(iter(plants.values())).p.time_step
    calls = {name: [] for name in sides}
    order = list(plants.items())
    for k in range(int(round(seconds / h))):
        cmd = commands(k)
        # each side first at every other step: neither DART step always follows the other
        # side's read-out (a heavier read-out leaves colder caches to what runs next)
        for name, p in (order if k % 2 == 0 else order[::-1]):
            t0 = time.perf_counter()
            p.step(cmd, h)
            calls[name].append(time.perf_counter() - t0)
    return {name: (np.asarray(calls[name]), np.asarray(p.dart_step_times), p)
            for name, p in plants.items()}


def report(solver: str, seconds: float, figures: dict) -> None:
    plant = next(iter(figures.values()))[2]
    contacts = plant.world.getLastCollisionResult().getNumContacts()
    held = plant.read()["dropped"][0] == 0
    print(f"\n[{solver}] transport scene, {seconds:g} s simulated at 1 ms, {contacts} contacts "
          f"at the end, box held: {held}; sides alternated step by step (ABBA)\n")
    print(f"{'':<22}{'step us':>10}{'p99':>8}{'world.step us':>15}{'p99':>8}"
          f"{'ratio':>8}{'rest us':>9}")
    for name, (call, dart, _p) in figures.items():
        c, d = np.median(call) * 1e6, np.median(dart) * 1e6
        print(f"{name:<22}{c:>10.1f}{np.percentile(call, 99) * 1e6:>8.1f}{d:>15.1f}"
              f"{np.percentile(dart, 99) * 1e6:>8.1f}{c / d:>8.2f}{c - d:>9.1f}")
    print("(ratio: median step / median world.step; rest: their difference, the plant's own)")


if __name__ == "__main__":
    main()
