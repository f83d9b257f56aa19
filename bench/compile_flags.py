"""Which optimisation level for the generated C: compile time and run time, measured.

Duet compiles casadi's generated C with ``-O2`` (controller.codegen.CFLAGS). The largest
files are the native FMUs' whole steps of the MPC and the contact QP (2.2 and 1.0 MB of
straight-line C) and the components' QP data (mpc_measured_qp, contact_grasp). For each,
this compiles the file at each level (compile only, one compiler at a time, the levels in
turn, ``--rounds`` times) and prints the median compile time per level; then it loads the
components' functions built at each level (casadi externals) and calls them on the same
random inputs, the levels alternated call by call, and prints the median call per level
with its ratio to -O2. The native steps' DAQP is a precompiled library, untouched by these
flags; what the flags change is the generated straight-line code, which the components'
functions are made of too.

``python bench/compile_flags.py [--rounds N] [--calls N] [--levels=-O1,-O2,...]``
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import _path  # noqa: F401  (must come first: keeps this folder from shadowing packages)

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import casadi as ca  # noqa: E402
import numpy as np  # noqa: E402

from controller import codegen  # noqa: E402
from controller.casadi_call import BufferedFunction  # noqa: E402
from fmu.components.build_laws import functions  # noqa: E402
from fmu.native.build import CASADI_DIR, HEADERS, _sources  # noqa: E402
from fmu.native.catalog import native_law  # noqa: E402

COMPONENT_FUNCTIONS = ("mpc_measured_qp", "contact_grasp")
NATIVE = ("mpc", "contact_qp")
BASE = [f for f in codegen.CFLAGS if not f.startswith("-O")]


def _compile(cc: str, level: str, src: Path, out: Path, shared: bool) -> float:
    cmd = [cc, level, *BASE, f"-I{src.parent}", f"-I{HEADERS}", f"-I{CASADI_DIR / 'include'}",
           *(["-shared", "-o", str(out), str(src), "-lm"] if shared
             else ["-c", "-o", str(out), str(src)])]
    t = time.perf_counter()
    subprocess.run(cmd, check=True, capture_output=True)
    return time.perf_counter() - t


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=1)
    ap.add_argument("--calls", type=int, default=3000)
    ap.add_argument("--levels", default="-O0,-O1,-Os,-O2",
                    help="comma-separated levels, -O2 among them (default: %(default)s)")
    args = ap.parse_args(argv)
    args.levels = args.levels.split(",")
    cc = codegen.compiler()
    if cc is None:
        print("no C compiler")
        return 1
    fs = functions()
    with tempfile.TemporaryDirectory(prefix="duet_flags_") as tmp:
        tmp = Path(tmp)
        files = {}
        for name in COMPONENT_FUNCTIONS:
            files[name] = codegen.generate_c(fs[name], tmp)
        for kind in NATIVE:
            work = tmp / f"native_{kind}"
            work.mkdir()
            _sources(native_law(kind), 2, work)
            files[f"native {kind}"] = work / "law.c"
        times = {(n, lv): [] for n in files for lv in args.levels}
        libs = {}
        for _ in range(args.rounds):
            for name, src in files.items():
                for lv in args.levels:
                    shared = name in COMPONENT_FUNCTIONS
                    out = tmp / f"{name.replace(' ', '_')}{lv}.{'so' if shared else 'o'}"
                    times[name, lv].append(_compile(cc, lv, src, out, shared))
                    if shared:
                        libs[name, lv] = out
        print(f"compile time [s], median of {args.rounds} ({cc}, {os.cpu_count()} cores)")
        print(f"{'file':<22}{'size MB':>8}" + "".join(f"{lv:>8}" for lv in args.levels)
              + "   -O2 / fastest other")
        for name, src in files.items():
            med = {lv: statistics.median(times[name, lv]) for lv in args.levels}
            others = [med[lv] for lv in args.levels if lv != "-O2"]
            ratio = f"{med['-O2'] / min(others):.2f}x" if "-O2" in med and others else ""
            print(f"{name:<22}{src.stat().st_size / 1e6:>8.2f}"
                  + "".join(f"{med[lv]:>8.1f}" for lv in args.levels) + f"   {ratio}")
        print(f"\ncall time [us], median of {args.calls} calls, levels alternated call by call")
        print(f"{'function':<22}" + "".join(f"{lv:>8}" for lv in args.levels)
              + "".join(f"{lv + '/-O2':>10}" for lv in args.levels if lv != "-O2"))
        rng = np.random.default_rng(1)
        for name in COMPONENT_FUNCTIONS:
            f = fs[name]
            ext = {lv: BufferedFunction(ca.external(f.name(), str(libs[name, lv])))
                   for lv in args.levels}
            ins = [rng.normal(size=f.sparsity_in(i).shape).squeeze(axis=1)
                   if f.size2_in(i) == 1 else rng.normal(size=f.sparsity_in(i).shape)
                   for i in range(f.n_in())]
            calls = {lv: [] for lv in args.levels}
            for _ in range(args.calls):
                for lv in args.levels:
                    t = time.perf_counter()
                    ext[lv](*ins)
                    calls[lv].append(time.perf_counter() - t)
            med = {lv: statistics.median(calls[lv]) * 1e6 for lv in args.levels}
            print(f"{name:<22}" + "".join(f"{med[lv]:>8.1f}" for lv in args.levels)
                  + "".join(f"{med[lv] / med['-O2']:>10.2f}" for lv in args.levels
                            if lv != "-O2"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
