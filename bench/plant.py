"""Plant benchmark: the plant component's full call (set_inputs + do_step + get_outputs) for
one 1 ms step of the transport scene (two arms squeezing the box, in contact) against DART's
own ``world.step`` timed inside it (``Plant.dart_step_times``), over S seconds simulated.

``python bench/plant.py [--seconds S] [--solver dantzig|fbf|both]`` prints the medians and
p99s and the ratio of the medians, for the lean plant and, alternated with it step by step in
the same process, the read-out it replaced (tests/plant_dart/reference_plant.py, when the
tests are beside this folder), so that both ratios share the machine's state. The packages
timed are those Python imports (an installed checkout; ``PYTHONPATH=.`` for this one).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import _path  # noqa: F401  (must come first: keeps this folder from shadowing packages)
import numpy as np

from fmu.components.plant import PlantComponent

SCENE = {"pad_preload": 10.0, "table": False, "ft_force_noise": 0.05,
         "ft_torque_noise": 0.002, "camera_noise": 5e-4}


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=5.0)
    ap.add_argument("--solver", choices=("dantzig", "fbf", "both"), default="both")
    args = ap.parse_args(argv)
    solvers = ("dantzig", "fbf") if args.solver == "both" else (args.solver,)
    sides = {"lean": PlantComponent}
    ref = _reference_component()
    if ref is not None:
        sides["before (reference)"] = ref
    for solver in solvers:
        report(solver, args.seconds, measure(sides, solver, args.seconds))


def _reference_component():
    """PlantComponent around the test-only reference plant, or None without the tests."""
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
    try:
        from tests.plant_dart.reference_plant import ReferencePlant
    except ImportError:
        return None
    finally:
        sys.path.pop(0)
    return type("ReferencePlantComponent", (PlantComponent,), {"plant_class": ReferencePlant})


def commands(k: int) -> dict:
    """Small joint velocity commands that keep the arms moving (as a controller's would)."""
    a = 0.02 * np.sin(2 * np.pi * k / 500.0 + np.arange(7))
    return {"qd_l": a, "qd_r": -a}


def measure(sides: dict, solver: str, seconds: float) -> dict:
    """Step every side once per tick, in turn (ABBA), timing each full call and its DART
    steps."""
    comps = {}
    for name, cls in sides.items():
        c = cls()
        c.setup({**SCENE, "lcp_solver": solver})
        c.initialize()
        c.plant.dart_step_times = []
        comps[name] = c
    h = comps["lean"].plant.p.time_step
    calls = {name: [] for name in sides}
    order = list(comps.items())
    for k in range(int(round(seconds / h))):
        cmd = commands(k)
        # each side first at every other step: neither DART step always follows the other
        # side's read-out (a heavier read-out leaves colder caches to what runs next)
        for name, c in (order if k % 2 == 0 else order[::-1]):
            t0 = time.perf_counter()
            c.set_inputs(cmd)
            c.do_step(k * h, h)
            c.get_outputs()
            calls[name].append(time.perf_counter() - t0)
    return {name: (np.asarray(calls[name]), np.asarray(c.plant.dart_step_times), c)
            for name, c in comps.items()}


def report(solver: str, seconds: float, figures: dict) -> None:
    lean = figures["lean"][2].plant
    contacts = lean.world.getLastCollisionResult().getNumContacts()
    held = lean.read()["dropped"][0] == 0
    print(f"\n[{solver}] transport scene, {seconds:g} s simulated at 1 ms, {contacts} contacts "
          f"at the end, box held: {held}; sides alternated step by step (ABBA)\n")
    print(f"{'':<22}{'full call us':>14}{'p99':>8}{'world.step us':>15}{'p99':>8}"
          f"{'ratio':>8}{'rest us':>9}")
    for name, (call, dart, _c) in figures.items():
        c, d = np.median(call) * 1e6, np.median(dart) * 1e6
        print(f"{name:<22}{c:>14.1f}{np.percentile(call, 99) * 1e6:>8.1f}{d:>15.1f}"
              f"{np.percentile(dart, 99) * 1e6:>8.1f}{c / d:>8.2f}{c - d:>9.1f}")
    print("(ratio: median full call / median world.step; rest: their difference)")


if __name__ == "__main__":
    main()
