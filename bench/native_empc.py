"""Native EMPC FMU (fmu.native.empc_law) beside the in-process EMPC component: one call (set
inputs + doStep + get outputs, one 100 ms step) on experiment A's recorded inputs.

Both sides in one process, alternated call by call (the order swapped at every step, so a
load change on this shared machine hits both alike): the component (set_inputs + do_step +
get_outputs, its DAQP in Python) and the native FMU through Duet's FMU adapter
(fmu.importer.adapter.FMUComponent: what ``duet run --fmus`` calls), FMI 2 and 3, each from
the start through the 120 recorded steps, ``--passes`` times. Also, from a C host without
Python (fixtures/host.c), the recorded step k = 60 repeated (best mean of 3 runs).
Prints median, mean and 90th percentile of each side, their ratio, and the largest output
difference between the sides (the same answers: seen 3.6e-9 N).
``python bench/native_empc.py [--passes N] [--calls N]``.

Seen (2 cores shared with other jobs, load ~3.5): component 11.8 ms median (13.0 mean),
native FMU 22.9 ms (26.9), FMI 2 and 3 alike; the C host 35.5 ms on step 60. The solve is
nearly all of it, and the DAQP casadi 3.8.2 bundles (what the generated C links) takes
35-47 ms on step 60's QP where daqp 0.11 in Python takes 15 ms (same answer to 5e-9): the
native FMU is slower by its solver's version, not by its generated code.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import _path  # noqa: F401  (must come first: keeps this folder from shadowing packages)

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

from bench.native_fmu import c_host  # noqa: E402
from bench.native_qp import host_us  # noqa: E402
from fixtures.recorded import recorded  # noqa: E402
from fmu.components import BUILTIN  # noqa: E402
from fmu.importer.adapter import FMUComponent  # noqa: E402
from fmu.native import build_native_fmu  # noqa: E402
from fmu.native.empc_law import empc_law  # noqa: E402


def _call(c, x, t) -> tuple[float, np.ndarray]:
    """Wall time (s) of one call of component ``c`` on inputs x at t, and its outputs."""
    t0 = time.perf_counter()
    c.set_inputs(x)
    c.do_step(t, 0.1)
    out = c.get_outputs()
    dt = time.perf_counter() - t0
    return dt, np.concatenate([np.ravel(out[k]) for k in sorted(out)])


def _fresh(kind_or_fmu):
    c = BUILTIN["empc"]() if kind_or_fmu == "empc" else FMUComponent(kind_or_fmu, "empc")
    c.setup({})
    c.initialize()
    return c


def alternated(fmu: Path, inputs, passes: int) -> tuple[np.ndarray, np.ndarray, float]:
    """Per-call times (s) of the component and the FMU, alternated; largest output gap."""
    comp_t, fmu_t, gap = [], [], 0.0
    for _ in range(passes):
        comp, native = _fresh("empc"), _fresh(fmu)
        for k, x in enumerate(inputs):
            sides = (comp, native) if k % 2 == 0 else (native, comp)
            (ta, ya), (tb, yb) = (_call(c, x, 0.1 * k) for c in sides)
            t_comp, t_fmu = (ta, tb) if k % 2 == 0 else (tb, ta)
            comp_t.append(t_comp)
            fmu_t.append(t_fmu)
            gap = max(gap, float(np.max(np.abs(ya - yb))))
        comp.terminate()
        native.terminate()
    return np.array(comp_t), np.array(fmu_t), gap


def _stats(t: np.ndarray) -> str:
    ms = t * 1e3
    return f"{np.median(ms):8.2f} {ms.mean():8.2f} {np.percentile(ms, 90):8.2f}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--passes", type=int, default=3, help="runs through the recorded steps")
    ap.add_argument("--calls", type=int, default=200, help="C host calls per run")
    args = ap.parse_args()
    inputs, _ = recorded("empc")
    law = empc_law()
    print(f"EMPC, one 100 ms step on experiment A's {len(inputs)} recorded inputs, "
          f"{args.passes} passes, component and native FMU alternated call by call (ms)")
    print(f"{'FMI':>3} {'side':18} {'median':>8} {'mean':>8} {'p90':>8}")
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        for v in (2, 3):
            fmu = build_native_fmu(law, v, tmp / f"fmi{v}", force=False)
            comp, native, gap = alternated(fmu, inputs, args.passes)
            print(f"{v:>3} {'component':18} {_stats(comp)}")
            print(f"{v:>3} {'native (adapter)':18} {_stats(native)}")
            print(f"{v:>3} {'component / native':18} {np.median(comp) / np.median(native):8.2f} "
                  f"{comp.mean() / native.mean():8.2f}   (largest output difference "
                  f"{gap:.1e})")
            work = tmp / f"work{v}"
            c_us = host_us(c_host(tmp, v), fmu, law, inputs[60], work, args.calls)
            print(f"{v:>3} {'C host, step 60':18} {c_us / 1e3:8.2f}  (no Python; mean of "
                  f"{args.calls} calls, best of 3)")


if __name__ == "__main__":
    main()
