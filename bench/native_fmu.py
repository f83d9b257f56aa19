"""Native FMU benchmark: one call (set inputs + doStep + get outputs) of a native FMU from a
C host without Python and through fmpy, FMI 2 and FMI 3, beside the law's casadi Function
called from Python (controller.casadi_call.BufferedFunction) with the same inputs.

Laws: the toy integrator, one arm's admittance step (7-DoF kinematics) and a qrqp QP
(fixtures/native_laws.py); Duet's reference, observer and admittance (fmu.native.laws),
beside their in-process component's do_step + reading every output.
``python bench/native_fmu.py [--calls N] [--laws toy,arm,...]``.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import _path  # noqa: F401  (must come first: keeps this folder from shadowing packages)

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))  # this tree's packages and its tests' laws

import numpy as np  # noqa: E402
from fmpy import read_model_description  # noqa: E402

from controller.casadi_call import BufferedFunction  # noqa: E402
from fixtures.c_host import HOST_C, compile_host, run_host  # noqa: E402
from fixtures.fmi_host import Host  # noqa: E402
from fixtures.native_laws import arm_law, qp_law, toy_law  # noqa: E402
from fixtures.native_reference import parameter_values  # noqa: E402
from fmu.components import BUILTIN  # noqa: E402
from fmu.importer.adapter import FMUComponent  # noqa: E402
from fmu.native import build_native_fmu  # noqa: E402
from fmu.native.catalog import native_law  # noqa: E402


def c_host(tmp: Path, version: int) -> Path:
    return compile_host(HOST_C, tmp)[version]


def fmpy_us(fmu: Path, law, calls: int) -> float:
    """Median wall time (us) of setReal + doStep + getReal through fmpy's FMU classes."""
    host = Host(fmu)
    host.initialize()
    md = read_model_description(str(fmu))
    ins = [v.valueReference for v in md.modelVariables if v.causality == "input"]
    outs = [v.valueReference for v in md.modelVariables if v.causality == "output"]
    u = [float(v.start) for v in md.modelVariables if v.causality == "input"]
    set_, get = ((host.fmu.setReal, host.fmu.getReal) if host.version == 2
                 else (host.fmu.setFloat64, host.fmu.getFloat64))
    h, t, times = law.period_value(), 0.0, np.empty(calls)
    for k in range(calls):
        t0 = time.perf_counter()
        set_(ins, u)
        host.step(t, h)
        get(outs)
        times[k] = time.perf_counter() - t0
        t += h
    host.free()
    return float(np.median(times) * 1e6)


def casadi_us(law, calls: int) -> float:
    """Median wall time (us) of one step through BufferedFunction from Python, from the start
    values on with the state fed back (the work the FMU does each call)."""
    f = BufferedFunction(law.step)
    known = {**parameter_values(law), **{s: np.asarray(x, float)
                                         for s, x in law.initial_state.items()},
             **{v.name: v.start_value() for v in law.variables if v.causality == "input"},
             "time": np.zeros(1)}
    names = law.step.name_in()
    args = [np.reshape(known[law.roles[n][1]], f.input(n).shape, order="F") for n in names]
    back = [(names.index(next(n for n, r in law.roles.items() if r == ("state", s))),
             law.step.name_out().index(o)) for o, (kind, s) in law.outputs.items()
            if kind == "state"]
    times = np.empty(calls)
    for k in range(calls):
        t0 = time.perf_counter()
        res = f(*args)
        for i, j in back:
            args[i] = res[j].copy()
        times[k] = time.perf_counter() - t0
    return float(np.median(times) * 1e6)


def component_us(kind: str, law, calls: int, fmu: Path | None = None) -> float:
    """Median wall time (us) of the in-process component's do_step and a read of each
    output, on the start inputs (the reference's preview included, as the FMU makes it);
    with ``fmu``, the same through the FMU adapter (fmu.importer.adapter, what a run uses)."""
    c = BUILTIN[kind]() if fmu is None else FMUComponent(fmu, kind)
    c.setup({})
    c.initialize()
    names = [v.name for v in c.variables if v.causality == "output"]
    h, t, times = law.period_value(), 0.0, np.empty(calls)
    for k in range(calls):
        t0 = time.perf_counter()
        c.do_step(t, h)
        out = c.get_outputs()
        for n in names:
            out[n]
        times[k] = time.perf_counter() - t0
        t += h
    c.terminate()
    return float(np.median(times) * 1e6)


TEST_LAWS = {"toy": toy_law, "arm": arm_law, "qrqp": lambda: qp_law("qrqp")}
DUET_LAWS = ("reference", "observer", "admittance")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--calls", type=int, default=20000, help="calls per measurement")
    ap.add_argument("--laws", default=",".join([*TEST_LAWS, *DUET_LAWS]),
                    help="comma-separated laws to measure")
    args = ap.parse_args()
    laws = {k: TEST_LAWS[k]() if k in TEST_LAWS else native_law(k)
            for k in args.laws.split(",")}
    print(f"per call (set inputs + doStep + get outputs) on the start values, {args.calls} "
          "calls; C host: best mean of 3 runs, fmpy and casadi (one step from Python, state fed "
          "back), the in-process component and the FMU adapter: median")
    print(f"{'law':10} {'FMI':>3} {'C host us':>10} {'fmpy us':>9} {'fmpy / C':>9} "
          f"{'casadi us':>10} {'component us':>13} {'adapter us':>11}")
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        for name, law in laws.items():
            base = casadi_us(law, args.calls)
            comp = f"{component_us(name, law, args.calls):13.2f}" if name in DUET_LAWS \
                else f"{'-':>13}"
            for v in (2, 3):
                fmu = build_native_fmu(law, v, tmp / f"fmi{v}")
                P = law.period_value()
                inputs = [{x.name: x.start_value() for x in law.variables
                           if x.causality == "input"}]
                work = tmp / f"x_{name}_{v}"
                work.mkdir()
                exe = c_host(tmp, v)
                c_us = min(float(run_host(exe, fmu, law, work, inputs, P, 1.5 * P,
                                          bench=args.calls)["bench_ns"]) / 1e3
                           for _ in range(3))
                py_us = fmpy_us(fmu, law, args.calls)
                adapter = f"{component_us(name, law, args.calls, fmu):11.2f}" \
                    if name in DUET_LAWS else f"{'-':>11}"
                print(f"{name:10} {v:>3} {c_us:10.3f} {py_us:9.2f} {py_us / c_us:9.1f} "
                      f"{base:10.2f} {comp} {adapter}")


if __name__ == "__main__":
    main()
