"""Controller benchmark: wall time of each law per call, on instances from a closed loop.

Instances are logged from a closed-loop run of the laws on the box model under experiment
A's pushes (0.5-1 N: stronger pushes drop the floating box) plus a run with a weak grip in
which the friction constraints bind, so both free and constrained problems are timed.
``python bench/controller.py`` prints a table with the paper's numbers beside ours;
``--json`` prints one JSON object and nothing else (times in microseconds).

The 1 kHz components (reference, observer, admittance) are timed as the master calls them,
set_inputs + do_step + get_outputs (the reference's preview read every 100th call, as the
10 Hz MPC reads it), on experiment A's recorded inputs (tests/fmu/data), today's compiled
steps alternated call by call with the components of git revision ``BEFORE``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import _path  # (must come first: keeps this folder from shadowing packages)
import numpy as np

from controller.admittance import AdmittanceParams, ArmAdmittance
from controller.closed_loop import experiment_a_like, run_closed_loop
from controller.contact_qp import ContactQP, ContactQPParams, two_pad_grasp
from controller.empc import EMPC
from controller.kinematics import gen3_urdf_path, load_chain
from controller.mpc import MPC, MPCParams
from controller.observer import NESO

PAPER_MS = {"mpc_plus_qp": 76.4, "empc": 857}
ROOT = Path(__file__).resolve().parent.parent
COMPONENTS_TARGET_US = 30.0  # issue 14: reference + observer + admittance full calls
REFERENCE_A = {"start": [0.30, 0.0, 0.30], "end": [0.72, 0.0, 0.33], "speed": [0.4, 0.0, 0.1],
               "t0": 1.0, "lift": 0.02, "lift_start": 0.3}  # configs/experiment_a.toml


GRASP = two_pad_grasp(0.125)


def stats(samples_s) -> dict:
    a = np.asarray(samples_s) * 1e6
    return {"median": float(np.median(a)), "p99": float(np.percentile(a, 99))}


def timed(fn, *args):
    t = time.perf_counter()
    out = fn(*args)
    return out, time.perf_counter() - t


def log_instances() -> list[dict]:
    inst = []
    for push in (0.5, 1.0):
        cfg = experiment_a_like(True, push=push)
        cfg.log_instances = True
        inst += run_closed_loop(cfg, GRASP).instances
    return inst


def bench(mpc_backend: str, qp_backend: str, instances, empc_every: int) -> dict:
    mpc = MPC(MPCParams(backend=mpc_backend))
    cqp = ContactQP(ContactQPParams(backend=qp_backend))
    weak = ContactQP(ContactQPParams(backend=qp_backend, f_upper=2.5))
    empc = EMPC(MPCParams(backend=mpc_backend))
    t_mpc, t_qp, t_both, t_empc, active = [], [], [], [], 0
    for k, ins in enumerate(instances):
        args = (ins["x0"], ins["xref"], ins["f_e"], None, ins["u_prev"])
        res, dm = timed(mpc.solve, *args)
        active += res.active_constraints() > 0
        qp = weak if k % 4 == 3 else cqp  # a quarter with a weak grip: cones bind
        _, dq = timed(qp.solve, res.u, GRASP)
        t_mpc.append(dm)
        t_qp.append(dq)
        t_both.append(dm + dq)
        if k % empc_every == 0:
            _, de = timed(empc.solve, ins["x0"], ins["xref"], GRASP, ins["f_e"], None,
                          ins["u_prev"])
            t_empc.append(de)
    return {"mpc_us": stats(t_mpc), "contact_qp_us": stats(t_qp),
            "mpc_plus_qp_us": stats(t_both), "empc_us": stats(t_empc),
            "empc_qp_size": empc.size, "active_constraint_share": active / len(instances)}


def bench_fast_loops(n: int = 5000) -> dict:
    chain = load_chain(gen3_urdf_path(), "base_link", "end_effector_link")
    prm = AdmittanceParams(joint_velocity_limits=tuple(chain.velocity_limits))
    arms = [ArmAdmittance(chain, prm), ArmAdmittance(chain, prm)]
    q = [np.array([0.3, 0.6, -0.2, 1.7, 0.3, 1.1, -0.4]),
         np.array([-0.3, 0.6, 0.2, 1.7, -0.3, 1.1, 0.4])]
    neso = NESO()
    rng = np.random.default_rng(0)
    t_neso, t_adm = [], []
    # Inputs prepared beforehand, so only the laws are timed.
    ys = np.array([-1.3, 0.5, -0.45]) + 1e-4 * rng.normal(size=(n, 3))
    fs = np.array([0.0, 0.0, 2.75]) + 0.1 * rng.normal(size=(n, 3))
    wms = np.array([0.0, -4.0, -1.4, 0.0, 0.0, 0.0]) + 0.05 * rng.normal(size=(n, 2, 6))
    wd = np.array([0.0, -4.2, -1.37, 0.0, 0.0, 0.0])
    qs = np.array(q)[None] + 1e-3 * np.sin(np.arange(n) * 1e-3)[:, None, None]
    zero = np.zeros(6)
    for k in range(n):
        _, dn = timed(neso.update, ys[k], fs[k])
        t_neso.append(dn)
        t = time.perf_counter()
        arms[0].step(qs[k, 0], wms[k, 0], wd, zero)
        arms[1].step(qs[k, 1], wms[k, 1], wd, zero)
        t_adm.append(time.perf_counter() - t)
    return {"neso_us": stats(t_neso), "admittance_us": stats(t_adm)}


def bench_fast_components(passes: int = 4) -> dict:
    """Full-call medians of the three 1 kHz components, before and after (module docstring)."""
    from fmu.components.admittance import AdmittanceComponent
    from fmu.components.observer import ObserverComponent
    from fmu.components.reference import ReferenceComponent

    data = dict(np.load(ROOT / "tests" / "fmu" / "data" / "experiment_a_inputs.npz"))
    old = {"reference": _path.previous(BEFORE, "fmu.components.reference").ReferenceComponent,
           "observer": _path.previous(BEFORE, "fmu.components.observer").ObserverComponent,
           "admittance": _path.previous(BEFORE,
                                          "fmu.components.admittance").AdmittanceComponent}
    new = {"reference": ReferenceComponent, "observer": ObserverComponent,
           "admittance": AdmittanceComponent}
    comps = {}
    for name in new:
        pair = (old[name](), new[name]())
        for c in pair:
            c.setup(REFERENCE_A if name == "reference" else {})
            c.initialize()
        keys = [k for k in data if k.startswith(name + ".")]
        rows = [{k.split(".", 1)[1]: data[k][i] for k in keys} for i in range(len(data["t"]))]
        comps[name] = (pair, rows)
    times = {name: ([], []) for name in new}
    clock = time.perf_counter
    n = len(data["t"])
    for j in range(passes * n):
        i, t = j % n, float(data["t"][j % n]) + (j // n) * 10.0
        for name, (pair, rows) in comps.items():
            inputs = rows[i]
            for k in ((0, 1) if j % 2 else (1, 0)):  # who goes first alternates
                c = pair[k]
                t0 = clock()
                c.set_inputs(inputs)
                c.do_step(t, 1e-3)
                out = c.get_outputs()
                if name == "reference" and j % 100 == 0:
                    out["preview"]
                times[name][k].append(clock() - t0)
    return {name: {"before_us": stats(b), "after_us": stats(a)}
            for name, (b, a) in times.items()}


def print_fast_components(res: dict) -> None:
    print(f"\n1 kHz components, full call (set_inputs + do_step + get_outputs) on experiment "
          f"A's inputs, before ({BEFORE}) and after alternated call by call; "
          "median (p99) in us:")
    print(f"{'component':<24}{'before':>16}{'after':>16}{'ratio':>9}")
    tot_b = tot_a = 0.0
    for name, r in res.items():
        b, a = r["before_us"], r["after_us"]
        tot_b, tot_a = tot_b + b["median"], tot_a + a["median"]
        print(f"{name:<24}{b['median']:>9.1f} ({b['p99']:>4.0f}){a['median']:>9.1f} "
              f"({a['p99']:>4.0f}){b['median'] / a['median']:>8.1f}x")
    print(f"{'sum of medians':<24}{tot_b:>16.1f}{tot_a:>16.1f}{tot_b / tot_a:>8.1f}x"
          f"   target <= {COMPONENTS_TARGET_US:.0f}")


# -- MPC and contact-QP components before/after (issue #14) ---------------------------------

#: the commit whose components are the "before" of bench_qp_components (before issue #14)
BEFORE = "881c454"
COMPONENT_INPUTS = Path(__file__).resolve().parent.parent / "tests/controller/data/components_a.npz"


def _recorded_inputs(kind: str) -> list[dict]:
    """Experiment A's inputs of one component, step by step (tools/record_component_inputs)."""
    data = np.load(COMPONENT_INPUTS)
    names = [k[len(kind) + 1:] for k in data.files
             if k.startswith(f"{kind}_") and not k.startswith(f"{kind}_out_")]
    steps = len(data[f"{kind}_{names[0]}"])
    return [{n: data[f"{kind}_{n}"][i] for n in names} for i in range(steps)]


def _full_call(c, inputs: dict, t: float) -> float:
    """Wall time of set_inputs + do_step + get_outputs (one 100 ms step), s."""
    t0 = time.perf_counter()
    c.set_inputs(inputs)
    c.do_step(t, 0.1)
    c.get_outputs()
    return time.perf_counter() - t0


def bench_qp_components(before: str = BEFORE, repeats: int = 5) -> dict:
    """Full-call medians (us) of the MPC and contact-QP components of commit ``before`` and
    of this tree on experiment A's recorded inputs, alternated call by call in this process."""
    from fmu.components import BUILTIN

    out = {}
    for kind, module, cls in (("mpc", "mpc", "MPCComponent"),
                              ("contact_qp", "contact_qp", "ContactQPComponent")):
        make = {"before": getattr(_path.previous(before, f"fmu.components.{module}"), cls),
                "after": BUILTIN[kind]}
        times = {k: [] for k in make}
        for _ in range(repeats):
            comps = {k: make[k]() for k in make}
            for c in comps.values():
                c.setup({})
                c.initialize()
            for i, inputs in enumerate(_recorded_inputs(kind)):
                for k, c in comps.items():
                    times[k].append(_full_call(c, inputs, 0.1 * i))
        out[kind] = {k: stats(v) for k, v in times.items()}
    return out


def print_qp_components(res: dict, before: str = BEFORE) -> None:
    """The table of :func:`bench_qp_components` and the sum against the 100 us target."""
    import fmu

    print(f"MPC and contact-QP components, full call (set_inputs + do_step + get_outputs) on "
          f"experiment A's recorded inputs; before = {before}, after = the tree at "
          f"{Path(fmu.__file__).parent.parent} (PYTHONPATH picks it), alternated call by "
          "call. Median (p99) in us.")
    print(f"{'component':<16}{'before':>16}{'after':>16}{'ratio':>8}")
    for kind, r in res.items():
        b, a = r["before"], r["after"]
        print(f"{kind:<16}{b['median']:>9.1f} ({b['p99']:.0f}){a['median']:>9.1f} "
              f"({a['p99']:.0f}){b['median'] / a['median']:>7.1f}x")
    tb = sum(r["before"]["median"] for r in res.values())
    ta = sum(r["after"]["median"] for r in res.values())
    print(f"{'sum of medians':<16}{tb:>16.1f}{ta:>16.1f}{tb / ta:>7.1f}x   target <= 100 us: "
          f"{'met' if ta <= 100 else 'not met'}")


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true", help="print one JSON object only")
    ap.add_argument("--empc-every", type=int, default=4, help="time EMPC on every k-th instance")
    ap.add_argument("--components", action="store_true",
                    help="only the components, before and after issue #14 (the 1 kHz "
                    "ones, then the MPC and the contact QP)")
    args = ap.parse_args(argv)
    if args.components:
        print_fast_components(bench_fast_components())
        print_qp_components(bench_qp_components())
        return
    instances = log_instances()
    d_mpc, d_qp = MPCParams().backend, ContactQPParams().backend
    main_res = bench(d_mpc, d_qp, instances, args.empc_every)
    fast = bench_fast_loops()
    components = {"1khz": bench_fast_components(), "qp": bench_qp_components()}
    out = {**{k: main_res[k] for k in ("mpc_us", "contact_qp_us", "mpc_plus_qp_us",
                                        "empc_us")},
           **fast, "empc_qp_size": main_res["empc_qp_size"],
           "active_constraint_share": main_res["active_constraint_share"],
           "paper_ms": PAPER_MS, "components": components}
    if args.json:
        json.dump(out, sys.stdout)
        print()
        return
    prox = bench("proxsuite", "proxsuite", instances, args.empc_every)
    daqp = bench("daqp", "daqp", instances, args.empc_every)
    print(f"Controller benchmark: {len(instances)} MPC instances from closed loops under "
          f"pushes; {out['active_constraint_share']:.0%} with active MPC constraints. Medians "
          "(p99) in us.\n")
    print_hdr = f"{'law':<24}{'default':>16}{'all ProxQP':>16}{'all DAQP':>16}{'target':>13}"
    print(f"defaults: MPC {d_mpc}, contact QP {d_qp} (EMPC: the MPC's backend)")
    print(print_hdr)
    for key, target in (("mpc_us", ""), ("contact_qp_us", ""),
                        ("mpc_plus_qp_us", "300 (1500)"), ("empc_us", "")):
        cells = [f"{r[key]['median']:.0f} ({r[key]['p99']:.0f})" for r in (out, prox, daqp)]
        print(f"{key:<24}" + "".join(f"{c:>16}" for c in cells) + f"{target:>13}")
    fl = out["neso_us"]["median"] + out["admittance_us"]["median"]
    print(f"{'neso_us':<24}{out['neso_us']['median']:>10.1f} ({out['neso_us']['p99']:.0f})")
    print(f"{'admittance_us (2 arms)':<24}{out['admittance_us']['median']:>10.1f} "
          f"({out['admittance_us']['p99']:.0f})")
    print(f"{'neso + admittance':<24}{fl:>10.1f}{'':>38}{'100':>13}")
    print_fast_components(components["1khz"])
    print_qp_components(components["qp"])
    paper = PAPER_MS["empc"] / PAPER_MS["mpc_plus_qp"]
    print(f"\nEMPC QP: {out['empc_qp_size']['variables']} variables, "
          f"{out['empc_qp_size']['constraints']} constraints.")
    print("EMPC / (MPC + QP), medians: "
          + ", ".join(f"{n} {r['empc_us']['median'] / r['mpc_plus_qp_us']['median']:.0f}x"
                      for n, r in (("default", out), ("ProxQP", prox), ("DAQP", daqp)))
          + f"; paper {paper:.1f}x ({PAPER_MS['empc']} ms vs {PAPER_MS['mpc_plus_qp']} ms, "
          "MATLAB).")


if __name__ == "__main__":
    main()
