"""The inputs the reference, observer and admittance components get in experiment A.

Runs configs/experiment_a.toml (mode mpc_neso_ac, the DART plant) for ``seconds`` and
records, at every step of those three components, the inputs the master sets and the time
of the step; written to an .npz (names ``<component>.<input>``, plus ``t``). The controller
benchmark and the components' tests replay them.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
COMPONENTS = ("reference", "observer", "admittance")


def record(seconds: float) -> dict[str, np.ndarray]:
    """Run experiment A for ``seconds``; the three components' inputs at each 1 ms step."""
    sys.path.insert(0, str(ROOT))
    from orchestrator import config
    from orchestrator.run import build_master

    cfg = config.load(ROOT / "configs" / "experiment_a.toml")
    master = build_master(cfg)
    rows: dict[str, list] = {}
    for name in COMPONENTS:
        comp = master.slots[name].component
        setter = comp.set_inputs

        def spy(values, _setter=setter, _name=name):
            for k, v in values.items():
                rows.setdefault(f"{_name}.{k}", []).append(np.array(v, float))
            _setter(values)
        comp.set_inputs = spy
    master.initialize()
    ticks = int(round(seconds / master.h0))
    master.run(ticks)
    master.terminate()
    out = {k: np.array(v) for k, v in rows.items()}
    out["t"] = np.arange(ticks) * master.h0
    return out


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out", help=".npz file to write")
    ap.add_argument("--seconds", type=float, default=5.0)
    ap.add_argument("--every", type=int, default=1, help="keep every k-th step only")
    args = ap.parse_args(argv)
    rec = record(args.seconds)
    np.savez_compressed(args.out, **{k: v[::args.every] for k, v in rec.items()})
    print(f"{args.out}: {len(rec['t'][::args.every])} steps")


if __name__ == "__main__":
    main()
