"""Sweep benchmark: runs per minute with 1 (in-process) and 2 (Ray) workers for short runs,
and the scheduling cost per run against the run's own time.

``python bench/sweep.py [--runs N] [--seconds S]``: N runs of experiment A cut to S s.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import _path  # noqa: F401  (must come first: keeps this folder from shadowing packages)

from orchestrator.sweep import load_sweep, run_sweep

ROOT = Path(__file__).resolve().parent.parent


def sweep_file(folder: Path, runs: int, seconds: float) -> Path:
    masses = ", ".join(f"{0.2 + 0.01 * i:.2f}" for i in range(runs))
    p = folder / "bench_sweep.toml"
    p.write_text(f"""
[sweep]
base = "{ROOT / 'configs' / 'experiment_a.toml'}"
modes = ["mpc_neso_ac"]
seed = 1
metrics = ["held", "max_slip_mm"]
set = ["simulation.stop_time={seconds}", "record.rate=10.0"]
[grid]
"components.plant.parameters.box_mass" = [{masses}]
""")
    return p


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=8)
    ap.add_argument("--seconds", type=float, default=1.0, help="simulated time of each run")
    args = ap.parse_args()
    print(f"{args.runs} runs of experiment A (mpc_neso_ac), {args.seconds:g} s simulated each")
    print(f"{'workers':<22}{'startup s':>10}{'wall s':>9}{'runs/min':>10}{'run s':>8}"
          f"{'overhead/run s':>16}{'overhead %':>12}")
    with tempfile.TemporaryDirectory() as d:
        d = Path(d)
        sw = load_sweep(sweep_file(d, args.runs, args.seconds))
        for workers in (1, 2):
            t0 = time.perf_counter()
            startup = 0.0
            if workers > 1:
                import ray

                ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False)
                startup = time.perf_counter() - t0
            t1 = time.perf_counter()
            rows = run_sweep(sw, d / f"w{workers}", workers=workers, progress=False)
            wall = time.perf_counter() - t1
            if workers > 1:
                ray.shutdown()
            run_s = sum(r["wall_s"] for r in rows) / len(rows)
            # Worker-seconds not spent inside runs, per run (includes each Ray worker's
            # first import of the project, numpy, casadi and DART).
            overhead = (wall * workers - sum(r["wall_s"] for r in rows)) / len(rows)
            label = "1 (in-process)" if workers == 1 else f"{workers} (Ray, local)"
            print(f"{label:<22}{startup:>10.1f}{wall:>9.1f}{60 * len(rows) / wall:>10.1f}"
                  f"{run_s:>8.2f}{overhead:>16.2f}{100 * overhead / run_s:>11.0f}%")
    print("\nstartup: ray.init of a local instance (once per sweep); overhead/run: worker "
          "time outside the runs, per run")


if __name__ == "__main__":
    main()
