"""Check that two source trees give bit-identical physical results.

    python tools/same_results.py --before REV_OR_DIR --after REV_OR_DIR [--stop-time S]
        [--modes m1,m2] [--experiments a,b] [--jobs N] [--keep DIR]

Each side is a git revision of this repository (extracted with ``git archive`` into a
temporary folder) or the folder of a source tree (a clone). Both run experiments A and B in
every mode of ``configs/modes/`` (or those given) with this Python, each run in a fresh
process whose working directory and import path are that tree; the compiled laws are shared
through ``DUET_CODEGEN_DIR`` and ``DUET_BUILD_CACHE`` (a law whose generated C is the same is
not compiled twice).

Compared, run by run: every column of ``signals.parquet`` bit for bit (the float64 values
as 64-bit patterns: NaN = NaN, -0.0 != 0.0), ``summary.json`` without the wall-clock fields
(``rtf``, ``wall_s``, ``components``, ``realtime`` and any ``step_us_*``), and
``events.json`` without the ``deadline_misses`` events (they count wall time). Prints one
line per run and exits 1 when any run differs or fails.

This is the check of a change that must not change behaviour (the architecture issue's
acceptance): ``--before`` the commit before the change, ``--after`` the tree with it.
"""

from __future__ import annotations

import argparse
import io
import json
import os
import subprocess
import sys
import tarfile
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq

ROOT = Path(__file__).resolve().parent.parent
WALL_CLOCK = {"rtf", "wall_s", "components", "realtime"}
EXPERIMENTS = {"a": "configs/experiment_a.toml", "b": "configs/experiment_b.toml"}


def tree(spec: str, scratch: Path) -> Path:
    """The source tree of ``spec``: a folder as given, or a revision extracted."""
    p = Path(spec)
    if p.is_dir():
        return p.resolve()
    rev = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--verify", spec + "^{commit}"],
                         capture_output=True, text=True)
    if rev.returncode:
        sys.exit(f"same_results: {spec!r} is neither a folder nor a revision of {ROOT}")
    sha = rev.stdout.strip()
    dest = scratch / f"tree-{sha[:12]}"
    if not dest.exists():
        tar = subprocess.run(["git", "-C", str(ROOT), "archive", sha], capture_output=True,
                             check=True).stdout
        with tarfile.open(fileobj=io.BytesIO(tar)) as t:
            t.extractall(dest, filter="data")
    return dest


def run_one(src: Path, config: str, mode: str, out: Path, stop: float | None) -> str | None:
    """One run in a fresh process in ``src``; None, or why it failed."""
    cmd = [sys.executable, "-m", "orchestrator.cli", "run", config, "--mode", mode,
           "--out", str(out), "--no-progress", "--no-plots", "--overwrite"]
    if stop is not None:
        cmd += ["--set", f"simulation.stop_time={stop!r}"]
    env = {**os.environ, "PYTHONPATH": str(src),
           "DUET_CODEGEN_DIR": os.environ.get("DUET_CODEGEN_DIR",
                                              str(ROOT / "build" / "casadi")),
           "DUET_BUILD_CACHE": os.environ.get("DUET_BUILD_CACHE", str(ROOT / "build" / "cache"))}
    p = subprocess.run(cmd, cwd=src, env=env, capture_output=True, text=True)
    if p.returncode or not (out / "summary.json").exists():
        return f"exit {p.returncode}: {(p.stderr or p.stdout).strip().splitlines()[-1:]}"
    return None


def physical(summary: dict) -> dict:
    """A summary without its wall-clock fields."""
    return {k: v for k, v in summary.items()
            if k not in WALL_CLOCK and not k.startswith("step_us_")}


def differences(a: Path, b: Path) -> list[str]:
    """What differs between the run folders ``a`` and ``b`` (empty: bit-identical)."""
    out = []
    ta, tb = pq.read_table(a / "signals.parquet"), pq.read_table(b / "signals.parquet")
    if ta.column_names != tb.column_names:
        only = sorted(set(ta.column_names) ^ set(tb.column_names))
        out.append(f"signal columns differ ({len(only)}: {only[:4]})")
    elif ta.num_rows != tb.num_rows:
        out.append(f"signals: {ta.num_rows} rows against {tb.num_rows}")
    else:
        for name in ta.column_names:
            x = np.ascontiguousarray(ta.column(name).to_numpy(zero_copy_only=False))
            y = np.ascontiguousarray(tb.column(name).to_numpy(zero_copy_only=False))
            if x.dtype != y.dtype:
                out.append(f"signal {name}: {x.dtype} against {y.dtype}")
            elif x.tobytes() != y.tobytes():  # bit patterns: NaN = NaN, -0.0 != 0.0
                bits = f"u{x.dtype.itemsize}"
                first = int(np.flatnonzero(x.view(bits) != y.view(bits))[0])
                out.append(f"signal {name} differs from row {first} ({x[first]!r} against "
                           f"{y[first]!r})")
            if len(out) > 5:
                break
    sa = physical(json.loads((a / "summary.json").read_text()))
    sb = physical(json.loads((b / "summary.json").read_text()))
    for k in sorted(set(sa) | set(sb)):
        if sa.get(k, "<absent>") != sb.get(k, "<absent>"):
            out.append(f"summary {k}: {sa.get(k, '<absent>')!r} against "
                       f"{sb.get(k, '<absent>')!r}")
    ea, eb = ([e for e in json.loads((d / "events.json").read_text())
               if e.get("type") != "deadline_misses"] for d in (a, b))
    if ea != eb:
        out.append(f"events differ ({len(ea)} against {len(eb)})")
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--before", required=True, help="a revision or a source folder")
    ap.add_argument("--after", required=True, help="a revision or a source folder")
    ap.add_argument("--stop-time", type=float, default=None,
                    help="shorten every run to this many seconds (default: the experiments')")
    ap.add_argument("--modes", default=None, help="comma-separated (default: every mode)")
    ap.add_argument("--experiments", default="a,b", help="comma-separated of a, b")
    ap.add_argument("--jobs", type=int, default=2, help="runs at once (default 2)")
    ap.add_argument("--keep", default=None, help="keep the run folders here")
    args = ap.parse_args(argv)
    scratch = Path(args.keep or tempfile.mkdtemp(prefix="same_results_"))
    scratch.mkdir(parents=True, exist_ok=True)
    sides = {"before": tree(args.before, scratch), "after": tree(args.after, scratch)}
    modes = (args.modes.split(",") if args.modes else
             sorted(p.stem for p in (sides["before"] / "configs" / "modes").glob("*.toml")))
    cases = [(e, m) for e in args.experiments.split(",") for m in modes]
    jobs = [(side, e, m) for e, m in cases for side in sides]  # alternated: before, after

    def go(job):
        side, e, m = job
        return job, run_one(sides[side], EXPERIMENTS[e], m, scratch / side / f"{e}-{m}",
                            args.stop_time)

    with ThreadPoolExecutor(args.jobs) as pool:
        failed = {job: why for job, why in pool.map(go, jobs) if why}
    bad = 0
    for e, m in cases:
        why = failed.get(("before", e, m)) or failed.get(("after", e, m))
        if why:
            print(f"FAILED     experiment {e} {m}: {why}")
            bad += 1
            continue
        diff = differences(scratch / "before" / f"{e}-{m}", scratch / "after" / f"{e}-{m}")
        print(f"{'identical' if not diff else 'DIFFERENT':<10} experiment {e} {m}"
              + "".join(f"\n    {d}" for d in diff))
        bad += bool(diff)
    print(f"same_results: {len(cases) - bad} of {len(cases)} runs bit-identical "
          f"({sides['before']} against {sides['after']}; folders in {scratch})")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
