"""Record a small fixture of QP problems from experiment A for tests/controller/test_qp_fixture.py.

Runs experiment A (``configs/experiment_a.toml``, in this process, full length) in the modes
mpc_neso_ac, mpc_ac and empc_neso_ac with the MPC's QP solved by ProxQP, the backend that
failed on feasible problems after the box dropped (issue 12), and records at each 100 ms
step what the laws were given:

* MPC: the condensed QP itself (H, g, C, l, u, lb, ub of ``MPC.condensed``), so the fixture
  does not depend on the prediction model that produced it;
* contact QP: the demand and the grasp (points, normals, tangents in {b}) and the QP's
  parameters;
* EMPC: the condensed MPC QP and the grasp it stacks into its QP, plus its regularization.

Kept: every problem not reported solved in the run, every ``EVERY``-th step (contact QP:
``EVERY_CONTACT``-th), the first ``AFTER_DROP`` steps after the drop, and (contact QP) every
saturated step. Each kept MPC problem is solved again standalone by a fresh ProxQP and a fresh DAQP,
and their statuses go in the note. Writes ``tests/controller/data/qp_fixture.npz``
(compressed) and ``qp_fixture.json`` (where each problem came from: mode, tick, time,
drop time, the run's statuses, the commit).

    python tools/record_qp_fixture.py [--out tests/controller/data/qp_fixture.npz]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # this tree's packages, not an installed copy

import numpy as np  # noqa: E402

from controller.qp import make_solver  # noqa: E402
from orchestrator.config import load  # noqa: E402
from orchestrator.run import build_master  # noqa: E402

CONFIG = ROOT / "configs" / "experiment_a.toml"
QP_KEYS = ("H", "g", "C", "l", "u", "lb", "ub")
GRASP_KEYS = ("points", "normals", "tangents_o", "tangents_t")
EVERY = 20  # keep every 20th MPC or EMPC step (2 s apart): the fixture stays < 200 KB
EVERY_CONTACT = 10  # contact-QP problems are small: every 10th
AFTER_DROP = 3  # and the first steps after the drop
BACKEND = "proxsuite"  # the MPC's (and EMPC's) backend before issue 12


def _copy_qp(qp: dict) -> dict:
    return {k: np.array(qp[k], dtype=float) for k in QP_KEYS}


def _grasp(grasp) -> dict:
    return {k: np.array(getattr(grasp, k), dtype=float) for k in GRASP_KEYS}


def _contact_params(p) -> dict:
    return {k: getattr(p, k) for k in ("mu", "margin", "f_lower", "f_upper",
                                       "ls_regularization", "tolerance", "moment_rows")}


def record_run(mode: str, stop_time: float | None, backend: str) -> dict:
    """One run of experiment A; every MPC, contact-QP and EMPC step's problem and answer."""
    sets = [f'components.mpc.parameters.backend="{backend}"'] if mode != "empc_neso_ac" else \
        [f'components.empc.parameters.mpc.backend="{backend}"']
    if stop_time is not None:
        sets.append(f"simulation.stop_time={stop_time}")
    cfg = load(CONFIG, mode, sets)
    master = build_master(cfg)
    master.initialize()
    rec = {"mpc": [], "contact_qp": [], "empc": []}

    def now() -> int:
        return master.tick  # the tick being stepped (step_tick advances it afterwards)

    if "mpc" in master.slots:
        law = master.slots["mpc"].component.mpc
        solve = law.solve

        def mpc_solve(x0, xref, f_e=(0.0, 0.0, 0.0), R_wb=None, u_prev=None):
            qp = _copy_qp(law.condensed(x0, xref, f_e, R_wb, u_prev))
            res = solve(x0, xref, f_e, R_wb, u_prev)
            rec["mpc"].append({"tick": now(), "qp": qp, "solved": bool(res.solved),
                               "status": res.status, "u": np.array(res.u)})
            return res

        law.solve = mpc_solve
    if "contact_qp" in master.slots:
        comp = master.slots["contact_qp"].component
        solve_c = comp.qp.solve
        rec["contact_params"] = _contact_params(comp.qp.p)

        def contact_solve(demand, grasp):
            res = solve_c(demand, grasp)
            rec["contact_qp"].append({"tick": now(), "demand": np.array(demand, dtype=float),
                                      "grasp": _grasp(grasp), "solved": bool(res.solved),
                                      "saturated": bool(res.saturated), "status": res.status})
            return res

        comp.qp.solve = contact_solve
    if "empc" in master.slots:
        law = master.slots["empc"].component.empc
        solve_e = law.solve
        rec["contact_params"] = _contact_params(law.cp)
        rec["empc_regularization"] = law.reg

        def empc_solve(x0, xref, grasp, f_e=(0.0, 0.0, 0.0), R_wb=None, u_prev=None):
            qp = _copy_qp(law.mpc.condensed(x0, xref, f_e, R_wb, u_prev))
            res = solve_e(x0, xref, grasp, f_e, R_wb, u_prev)
            rec["empc"].append({"tick": now(), "qp": qp, "grasp": _grasp(grasp),
                                "solved": bool(res.solved), "status": res.status})
            return res

        law.solve = empc_solve
    drop = None
    n_ticks = cfg.ticks(cfg.sim["stop_time"])
    for _ in range(n_ticks):
        master.step_tick()
        if drop is None and master.visible("plant", "dropped")[0] != 0:
            drop = master.tick
    master.terminate()
    rec["drop_tick"] = drop
    rec["h0"] = master.h0
    return rec


def select(steps: list, drop, every: int = EVERY, extra=lambda s: False) -> list:
    """Indices kept: unsolved, every ``every``-th, the first AFTER_DROP after the drop, extra."""
    after = [i for i, s in enumerate(steps) if drop is not None and s["tick"] >= drop]
    first_after = set(after[:AFTER_DROP])
    return [i for i, s in enumerate(steps)
            if not s["solved"] or i % every == 0 or i in first_after or extra(s)]


def standalone(qp: dict) -> dict:
    """Statuses of a fresh ProxQP and a fresh DAQP on one recorded MPC problem."""
    n = len(qp["g"])
    out = {}
    for name in ("proxsuite", "daqp"):
        r = make_solver(name, n, 0, n, True).solve(qp["H"], qp["g"], None, None, qp["C"],
                                                   qp["l"], qp["u"], qp["lb"], qp["ub"])
        out[name] = r.status
    return out


def _commit() -> str:
    try:
        sha = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "HEAD"], capture_output=True,
                             text=True, check=True).stdout.strip()
        dirty = subprocess.run(["git", "-C", str(ROOT), "status", "--porcelain", "--",
                                "controller", "fmu", "orchestrator", "configs", "plant_dart",
                                "sensors"],
                               capture_output=True, text=True, check=True).stdout.strip()
        return sha + (" (with uncommitted changes)" if dirty else "")
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def build_fixture(stop_time: float | None, backend: str) -> tuple[dict, dict]:
    arrays: dict[str, list] = {}
    note = {"source": "tools/record_qp_fixture.py", "config": "configs/experiment_a.toml",
            "commit": _commit(), "backend_in_run": backend, "stop_time": stop_time,
            "runs": {}, "mpc": [], "contact_qp": [], "empc": []}

    def add(key, value):
        arrays.setdefault(key, []).append(value)

    for mode in ("mpc_neso_ac", "mpc_ac", "empc_neso_ac"):
        print(f"running experiment A in mode {mode} ...", flush=True)
        rec = record_run(mode, stop_time, backend)
        h0, drop = rec["h0"], rec["drop_tick"]
        note["runs"][mode] = {"dropped_at_s": None if drop is None else round(drop * h0, 9),
                              "mpc_steps": len(rec["mpc"]), "contact_qp_steps":
                              len(rec["contact_qp"]), "empc_steps": len(rec["empc"]),
                              "unsolved_in_run": {k: sum(not s["solved"] for s in rec[k])
                                                  for k in ("mpc", "contact_qp", "empc")}}
        for i in select(rec["mpc"], drop):
            s = rec["mpc"][i]
            for k in QP_KEYS:
                add(f"mpc_{k}", s["qp"][k])
            add("mpc_solved_in_run", s["solved"])
            add("mpc_post_drop", drop is not None and s["tick"] >= drop)
            st = standalone(s["qp"])
            add("mpc_proxqp_fails", not st["proxsuite"].endswith("SOLVED"))
            note["mpc"].append({"mode": mode, "tick": s["tick"], "time_s": round(s["tick"] * h0, 9),
                                "post_drop": drop is not None and s["tick"] >= drop,
                                "status_in_run": s["status"],
                                "u_applied_in_run": [round(float(x), 6) for x in s["u"]],
                                "standalone": st})
        for i in select(rec["contact_qp"], drop, EVERY_CONTACT, lambda s: s["saturated"]):
            s = rec["contact_qp"][i]
            add("cqp_demand", s["demand"])
            for k in GRASP_KEYS:
                add(f"cqp_{k}", s["grasp"][k])
            add("cqp_saturated_in_run", s["saturated"])
            add("cqp_solved_in_run", s["solved"])
            note["contact_qp"].append({"mode": mode, "tick": s["tick"],
                                       "time_s": round(s["tick"] * h0, 9),
                                       "post_drop": drop is not None and s["tick"] >= drop,
                                       "saturated_in_run": s["saturated"],
                                       "status_in_run": s["status"]})
        for i in select(rec["empc"], drop):
            s = rec["empc"][i]
            for k in QP_KEYS:
                add(f"empc_{k}", s["qp"][k])
            for k in GRASP_KEYS:
                add(f"empc_{k}", s["grasp"][k])
            add("empc_solved_in_run", s["solved"])
            note["empc"].append({"mode": mode, "tick": s["tick"],
                                 "time_s": round(s["tick"] * h0, 9),
                                 "post_drop": drop is not None and s["tick"] >= drop,
                                 "status_in_run": s["status"]})
        if mode == "mpc_neso_ac":
            note["contact_params"] = rec["contact_params"]
        if "empc_regularization" in rec:
            note["empc_regularization"] = rec["empc_regularization"]
            note["empc_contact_params"] = rec["contact_params"]
    out = {k: np.asarray(v) for k, v in arrays.items()}
    cp = note["contact_params"]
    for k in ("mu", "margin", "f_lower", "f_upper", "ls_regularization", "tolerance"):
        out[f"cqp_{k}"] = np.float64(cp[k])
    out["empc_regularization"] = np.float64(note["empc_regularization"])
    for k in ("mu", "margin", "f_lower", "f_upper"):
        out[f"empc_{k}"] = np.float64(note["empc_contact_params"][k])
    return out, note


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(ROOT / "tests/controller/data/qp_fixture.npz"))
    ap.add_argument("--stop-time", type=float, default=None,
                    help="shorter runs (default: the configuration's 12 s)")
    ap.add_argument("--backend", default=BACKEND, help="the MPC's backend in the runs")
    args = ap.parse_args(argv)
    arrays, note = build_fixture(args.stop_time, args.backend)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(out, **arrays)
    out.with_suffix(".json").write_text(json.dumps(note, indent=1) + "\n")
    n_fail = int(np.sum(arrays["mpc_proxqp_fails"]))
    print(f"{out}: {out.stat().st_size / 1024:.0f} KB; {len(note['mpc'])} MPC problems "
          f"({n_fail} where a fresh ProxQP fails), {len(note['contact_qp'])} contact-QP, "
          f"{len(note['empc'])} EMPC problems")
    return 0


if __name__ == "__main__":
    sys.exit(main())
