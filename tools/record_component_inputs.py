"""Record what the MPC, contact-QP and EMPC components are given in experiment A, and what
they answered, for tests/controller/test_component_replay.py and bench/controller.py.

Runs experiment A (``configs/experiment_a.toml``, in this process, full length) in the modes
mpc_neso_ac and empc_neso_ac and keeps, at every step of those components, the inputs set
just before it (every input variable) and the outputs after it. Writes
``tests/controller/data/components_a.npz`` (compressed): ``<component>_<input>`` (steps x
size) and ``<component>_out_<output>``, plus ``commit`` (the tree that answered).

    python tools/record_component_inputs.py [--out tests/controller/data/components_a.npz]
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # this tree's packages, not an installed copy

import numpy as np  # noqa: E402

from orchestrator.config import load  # noqa: E402
from orchestrator.run import build_master  # noqa: E402

CONFIG = ROOT / "configs" / "experiment_a.toml"
RUNS = {"mpc_neso_ac": ("mpc", "contact_qp"), "empc_neso_ac": ("empc",)}


def _wrap(comp, rec: dict) -> None:
    """Record the inputs at each do_step and the outputs after it."""
    step = comp.do_step

    def do_step(t, h):
        rec.setdefault("in", []).append({k: np.array(v, float) for k, v in comp.inputs.items()})
        step(t, h)
        rec.setdefault("out", []).append({k: np.array(v, float)
                                          for k, v in comp.get_outputs().items()})

    comp.do_step = do_step


def record(mode: str, names) -> dict:
    """One full run of experiment A in ``mode``; the records of the named components."""
    cfg = load(CONFIG, mode, [])
    master = build_master(cfg)
    master.initialize()
    recs = {n: {} for n in names}
    for n in names:
        _wrap(master.slots[n].component, recs[n])
    for _ in range(cfg.ticks(cfg.sim["stop_time"])):
        master.step_tick()
    master.terminate()
    return recs


def arrays(recs: dict) -> dict:
    out = {}
    for n, rec in recs.items():
        for k in rec["in"][0]:
            out[f"{n}_{k}"] = np.array([s[k] for s in rec["in"]])
        for k in rec["out"][0]:
            out[f"{n}_out_{k}"] = np.array([s[k] for s in rec["out"]])
    return out


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=ROOT / "tests/controller/data/components_a.npz")
    args = ap.parse_args(argv)
    data = {}
    for mode, names in RUNS.items():
        print(f"running experiment A in mode {mode} ...", flush=True)
        data.update(arrays(record(mode, names)))
    sha = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "HEAD"], capture_output=True,
                         text=True).stdout.strip()
    np.savez_compressed(args.out, commit=np.array(sha), **data)
    print(f"wrote {args.out}: " + ", ".join(f"{k} {v.shape}" for k, v in data.items()))


if __name__ == "__main__":
    main()
