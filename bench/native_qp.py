"""Native MPC and contact-QP FMUs (fmu.native.qp_laws) against their in-process components:
one call (set inputs + doStep + get outputs, one 100 ms step) from a C host without Python,
through fmpy, and of the component (set_inputs + do_step + get_outputs, DAQP backend).

Cases (tests/fmu/native/test_qp_laws.py): experiment A's recorded inputs, the MPC with 0.8
m/s more in the estimate (its constraints bind: DAQP runs) and the contact QP with 20 times
the vertical demand (phase 1 infeasible, phase 2 solved). fmpy and component: median over
the case's steps (5 passes); C host: the case's step k repeated (best of 3 runs of N calls).
``PYTHONPATH=. python bench/native_qp.py [--calls N]``.

Seen (2 cores shared with another job, so +-30 %): MPC C host 4.5 us (closed form; 16 us
the component), 22-34 us when DAQP runs (36-72 us); contact QP 25-41 us (28-39 us),
saturated 72-89 us (110-133 us); fmpy adds 20-40 us. The generated DAQP sets its workspace
up at every call, where the components keep a DAQP model (and the contact QP's phase-1
factorization).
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
from fmpy import read_model_description  # noqa: E402

from bench.native_fmu import c_host  # noqa: E402
from fixtures.c_host import run_host  # noqa: E402
from fixtures.fmi_host import Host  # noqa: E402
from fixtures.recorded import cases, component  # noqa: E402
from fmu.component import scalar_names  # noqa: E402
from fmu.native import build_native_fmu  # noqa: E402
from fmu.native.qp_laws import contact_qp_law, mpc_law  # noqa: E402


def component_us(kind: str, inputs, passes: int = 5) -> float:
    """Median wall time (us) of the component's full call over the inputs."""
    c, times = component(kind), []
    for _ in range(passes):
        for i, x in enumerate(inputs):
            t0 = time.perf_counter()
            c.set_inputs(x)
            c.do_step(0.1 * i, 0.1)
            c.get_outputs()
            times.append(time.perf_counter() - t0)
    return float(np.median(times) * 1e6)


def fmpy_us(fmu: Path, law, inputs, passes: int = 5) -> float:
    """Median wall time (us) of setReal + doStep + getReal through fmpy over the inputs."""
    host = Host(fmu)
    host.initialize()
    md = read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    ins = [v for v in law.variables if v.causality == "input"]
    in_vrs = [vr[s] for v in ins for s in scalar_names(v)]
    outs = [v.valueReference for v in md.modelVariables if v.causality == "output"]
    rows = [[float(a) for v in ins for a in x[v.name]] for x in inputs]
    set_, get = ((host.fmu.setReal, host.fmu.getReal) if host.version == 2
                 else (host.fmu.setFloat64, host.fmu.getFloat64))
    t, times = 0.0, []
    for _ in range(passes):
        for u in rows:
            t0 = time.perf_counter()
            set_(in_vrs, u)
            host.step(t, 0.1)
            get(outs)
            times.append(time.perf_counter() - t0)
            t += 0.1
    host.free()
    return float(np.median(times) * 1e6)


def host_us(exe, fmu, law, x, work: Path, calls: int) -> float:
    """Best of 3 mean times (us) of the C host's call on the input x repeated."""
    out = []
    for r in range(3):
        d = work / f"r{r}"
        d.mkdir(parents=True)
        out.append(float(run_host(exe, fmu, law, d, [x], 0.1, -1.0, bench=calls)["bench_ns"]))
    return min(out) / 1e3


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--calls", type=int, default=2000, help="C host calls per run")
    ap.add_argument("--fmi", type=int, nargs="+", default=[2, 3])
    args = ap.parse_args()
    laws = {"mpc": mpc_law(), "contact_qp": contact_qp_law()}
    print(f"{'kind':11} {'case':10} {'FMI':>3} {'C host us':>10} {'fmpy us':>9} "
          f"{'component us':>13}")
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        for kind, law in laws.items():
            for case, inputs in cases(kind).items():
                comp = component_us(kind, inputs)
                for v in args.fmi:
                    fmu = build_native_fmu(law, v, tmp / f"fmi{v}", force=False)
                    exe = c_host(tmp, v)
                    k = len(inputs) // 2
                    c_us = host_us(exe, fmu, law, inputs[k], tmp / f"w_{kind}_{case}_{v}",
                                   args.calls)
                    py = fmpy_us(fmu, law, inputs)
                    print(f"{kind:11} {case:10} {v:>3} {c_us:10.1f} {py:9.1f} {comp:13.1f}")


if __name__ == "__main__":
    main()
