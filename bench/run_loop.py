"""The whole ``duet run`` loop (master, observers, recording, judge) of this tree against an
earlier commit's, alternated run by run in one process.

    python bench/run_loop.py --against COMMIT [--seconds S] [--rounds N]

Each round runs experiment A (mode ``mpc_neso_ac``) for S simulated seconds with this tree's
``orchestrator.run.run`` and with COMMIT's (``bench/_previous.py``), who goes first swapped
every round, and prints each side's wall time per tick (``summary.json``'s ``wall_s``, which
leaves out the set-up) as median and spread over the rounds, and their ratio. This is the
figure the architecture change is held to: the run loop's observers (what ``_run_in`` did
inline before) must cost nothing beyond noise. Both sides load the same compiled laws
(``DUET_CODEGEN_DIR``), so only the Python around them differs.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
from pathlib import Path

import _path  # noqa: F401  (must come first: keeps this folder from shadowing packages)

ROOT = Path(__file__).resolve().parent.parent
os.environ.setdefault("DUET_CODEGEN_DIR", str(ROOT / "build" / "casadi"))
os.environ.setdefault("DUET_BUILD_CACHE", str(ROOT / "build" / "cache"))

from orchestrator.run import run as run_now  # noqa: E402

MODE = "mpc_neso_ac"


def _one(side: str, run_fn, config_cls, seconds: float, scratch: Path, k: int) -> float:
    """One run of a side; its wall time per tick (s)."""
    from orchestrator.config import load

    loaded = load(ROOT / "configs" / "experiment_a.toml", MODE,
                  [f"simulation.stop_time={seconds}"])  # (the earlier commit's loader
    cfg = config_cls(loaded.data, loaded.source)  # would look for modes in its own folder)
    s = run_fn(cfg, scratch / f"{side}-{k}", progress=False)
    return s["wall_s"] / (s["time_reached_s"] / float(cfg.sim["base_step"]))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--against", required=True, help="the earlier commit")
    ap.add_argument("--seconds", type=float, default=2.0)
    ap.add_argument("--rounds", type=int, default=5)
    args = ap.parse_args(argv)
    from orchestrator.config import RunConfig

    try:
        old_run = _path.previous(args.against, "orchestrator.run")
        old_config = _path.previous(args.against, "orchestrator.config")
    except RuntimeError as exc:
        raise SystemExit(f"bench/run_loop.py: {exc}") from None
    sides = {"now": (run_now, RunConfig), "before": (old_run.run, old_config.RunConfig)}
    per_tick = {k: [] for k in sides}
    scratch = Path(tempfile.mkdtemp(prefix="duet_run_loop_"))
    for k in range(args.rounds):
        order = list(sides) if k % 2 == 0 else list(reversed(sides))
        for side in order:
            per_tick[side].append(_one(side, *sides[side], args.seconds, scratch, k) * 1e6)
    med = {k: statistics.median(v) for k, v in per_tick.items()}
    print(f"duet run loop, experiment A {MODE}, {args.seconds:g} s x {args.rounds} rounds, "
          f"alternated (us of wall time per tick):")
    for side in ("before", "now"):
        v = per_tick[side]
        print(f"  {side:<7} median {med[side]:8.2f}   min {min(v):8.2f}   max {max(v):8.2f}"
              + (f"   ({args.against})" if side == "before" else ""))
    print(f"  now / before: {med['now'] / med['before']:.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
