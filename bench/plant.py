"""Plant benchmark: wall time of one 1 ms step of the transport scene (two arms squeezing the
box, in contact), split into the DART step and the plant's own read-out, over 10 s simulated.

``python bench/plant.py [--seconds S]`` prints the figures beside the probe's DART step
(about 150 us on this machine, measured when the issue was filed), for the default Dantzig
contact solver and then for the FBF option (isotropic friction cone), with their ratio.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from plant_dart.plant import Plant

PROBE_DART_STEP_US = 150.0


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=10.0)
    args = ap.parse_args(argv)
    medians = {solver: measure(solver, args.seconds) for solver in ("dantzig", "fbf")}
    print(f"\nFBF / Dantzig, whole plant step: {medians['fbf'] / medians['dantzig']:.2f}x")


def measure(solver: str, seconds: float) -> float:
    pl = Plant({"pad_preload": 10.0, "table": False, "ft_force_noise": 0.05,
                "ft_torque_noise": 0.002, "camera_noise": 5e-4, "lcp_solver": solver})
    hold = {"qd_l": np.zeros(7), "qd_r": np.zeros(7)}
    n = int(round(seconds / pl.p.time_step))
    step, readout = [], []
    pl.dart_step_times = dart_step = []
    for _ in range(n):
        t = time.perf_counter()
        pl.step(hold)
        step.append(time.perf_counter() - t)
        t = time.perf_counter()
        pl.ft_reading("l")
        pl.ft_reading("r")
        readout.append(time.perf_counter() - t)
    contacts = pl.world.getLastCollisionResult().getNumContacts()

    def row(name, xs, ref=""):
        a = np.asarray(xs) * 1e6
        print(f"{name:<34}{np.median(a):>10.1f}{np.percentile(a, 99):>10.1f}{ref:>14}")

    print(f"\n[{solver}] Transport scene, {seconds:g} s simulated at 1 ms, {contacts} contacts "
          f"at the end, box held: {pl.read()['dropped'][0] == 0}\n")
    print(f"{'':<34}{'median us':>10}{'p99 us':>10}{'probe':>14}")
    row("plant step (everything)", step)
    row("  DART world.step", dart_step, f"~{PROBE_DART_STEP_US:.0f}")
    row("  the rest (commands, sensors, truth)", np.asarray(step) - np.asarray(dart_step))
    row("F/T read-out, both sensors", readout)
    print(f"\nreal-time factor of the plant alone: {1e-3 / np.median(step):.2f}")
    return float(np.median(step))


if __name__ == "__main__":
    main()
