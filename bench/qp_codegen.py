"""Can the MPC's and the contact QP's QPs be solved in generated C (for native C FMUs)?

casadi's ``conic`` with the ``qrqp`` plugin (casadi's own active-set QP, generated as C) and
with the ``daqp`` plugin (casadi's generated C calls DAQP's C library: the headers and the
static ``libdaqpstat.a`` ship inside the casadi wheel), each generated, compiled with the
machine's C compiler and loaded back, against the Python DAQP call the laws make
(controller.qp.DAQPSolver), on the QPs of experiment A's recorded component inputs: the MPC's
condensed QP (30 variables, 30 rows, a box) and the contact QP's phase 1 (24 variables, 3
equalities, 72 rows). Prints the median time of a solve and the largest difference from the
Python DAQP answer (N).

    PYTHONPATH=. python bench/qp_codegen.py
"""

from __future__ import annotations

import os
import subprocess
import tempfile
import time
from pathlib import Path

import _path  # noqa: F401  (must come first: keeps this folder from shadowing packages)
import casadi as ca
import numpy as np

from controller.casadi_call import BufferedFunction
from controller.qp import DAQPSolver
from fmu.components import BUILTIN

DATA = Path(__file__).resolve().parent.parent / "tests/controller/data/components_a.npz"
CASADI = Path(ca.__file__).parent
PLUGINS = {
    "qrqp": ({"print_iter": False, "print_header": False, "print_info": False,
              "error_on_fail": False, "constr_viol_tol": 1e-10, "dual_inf_tol": 1e-10,
              "max_iter": 1000}, []),
    "daqp": ({"error_on_fail": False, "daqp": {"primal_tol": 1e-10, "dual_tol": 1e-10}},
             [f"-L{CASADI}", "-l:libdaqpstat.a"]),
}


def _inputs(data, kind: str) -> list[dict]:
    names = [k[len(kind) + 1:] for k in data.files
             if k.startswith(f"{kind}_") and not k.startswith(f"{kind}_out_")]
    return [{n: data[f"{kind}_{n}"][i] for n in names}
            for i in range(len(data[f"{kind}_{names[0]}"]))]


def _component(kind: str):
    c = BUILTIN[kind]()
    c.setup({})
    c.initialize()
    return c


def problems() -> dict:
    """QPs in conic form (h, g, a, lba, uba, lbx, ubx; bounds finite) of both laws."""
    data = np.load(DATA)
    big = DAQPSolver.BIG
    mpc, out = _component("mpc"), {"mpc": [], "contact": []}
    for x in _inputs(data, "mpc"):
        mpc.set_inputs(x)
        q = mpc.condensed()
        out["mpc"].append([np.array(v) for v in (q["H"], q["g"], q["C"], q["l"], q["u"],
                                                 q["lb"], q["ub"])])
        mpc.do_step(0.0, 0.1)
    cqp = _component("contact_qp")
    for x in _inputs(data, "contact_qp"):
        cqp.set_inputs(x)
        G, C, lo, hi = (np.array(v) for v in cqp.grasp_rows()[:4])
        d = x["f_body"]
        out["contact"].append([2 * np.eye(24), np.zeros(24), np.vstack([G, C]),
                               np.r_[d, lo].clip(-big, big), np.r_[d, hi].clip(-big, big),
                               np.full(24, -big), np.full(24, big)])
    return out


def conic_function(name: str, plugin: str, qp) -> ca.Function:
    """A Function (h, g, a, lba, uba, lbx, ubx) -> x around casadi's conic ``plugin``."""
    n, m = qp[2].shape[1], qp[2].shape[0]
    S = ca.conic(name, plugin, {"h": ca.Sparsity.dense(n, n), "a": ca.Sparsity.dense(m, n)},
                 PLUGINS[plugin][0])
    args = [ca.MX.sym(k, *s) for k, s in (("h", (n, n)), ("g", (n, 1)), ("a", (m, n)),
                                          ("lba", (m, 1)), ("uba", (m, 1)), ("lbx", (n, 1)),
                                          ("ubx", (n, 1)))]
    r = S(h=args[0], g=args[1], a=args[2], lba=args[3], uba=args[4], lbx=args[5],
          ubx=args[6])
    return ca.Function(f"{name}_qp", args, [r["x"]])


def compile_c(f: ca.Function, extra, folder: Path) -> ca.Function:
    """f generated to C, compiled (casadi's headers on the include path) and loaded."""
    src = f.generate(f"{f.name()}.c", {"with_header": False})
    os.replace(src, folder / src)
    so = folder / f"{f.name()}.so"
    subprocess.run(["cc", "-O2", "-fPIC", "-shared", "-ffp-contract=off", "-o", str(so),
                    str(folder / src), f"-I{CASADI / 'include'}", *extra, "-lm"], check=True)
    return ca.external(f.name(), str(so))


def timed(solve, qps, repeats: int = 5):
    """Median time (us) of solve(qp) over the problems, and the answers."""
    xs, ts = [], []
    for rep in range(repeats):
        for qp in qps:
            t = time.perf_counter()
            x = solve(qp)
            ts.append(time.perf_counter() - t)
            if rep == 0:
                xs.append(np.array(x))
    return float(np.median(ts) * 1e6), xs


def main() -> None:
    probs = problems()
    with tempfile.TemporaryDirectory() as tmp:
        for label, qps in probs.items():
            n, m = qps[0][2].shape[1], qps[0][2].shape[0]
            s = DAQPSolver(n, 0, m, True)
            t_ref, ref = timed(lambda q, s=s: s.solve(q[0], q[1], None, None, q[2], q[3], q[4],
                                                      q[5], q[6]).x, qps)
            print(f"{label}: {len(qps)} QPs, {n} variables, {m} rows; Python DAQP "
                  f"(controller.qp.DAQPSolver.solve) {t_ref:.1f} us")
            for plugin, (_, extra) in PLUGINS.items():
                f = conic_function(f"{label}_{plugin}", plugin, qps[0])
                for how, g in (("casadi VM", f), ("generated C", compile_c(f, extra, Path(tmp)))):
                    b = BufferedFunction(g)
                    t, xs = timed(lambda q, b=b: b(*q)[0], qps)
                    err = max(np.abs(x - r).max() for x, r in zip(xs, ref, strict=True))
                    print(f"  {plugin:5s} {how:12s} {t:9.1f} us   max |x - Python DAQP| "
                          f"{err:.2g} N")


if __name__ == "__main__":
    main()
