"""The ``duet`` command: run and validate configurations (exit code 2 on a bad one)."""

from __future__ import annotations

import argparse
import sys

from .config import ConfigError, load


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="duet", description="Dual-arm controller co-simulation")
    sub = p.add_subparsers(dest="command", required=True)
    for name, helptext in (("run", "run a configuration"),
                           ("validate", "check a configuration without running it")):
        q = sub.add_parser(name, help=helptext)
        q.add_argument("config")
        q.add_argument("--mode", help="control mode (a file of configs/modes/)")
        q.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                       help="override a field, the value parsed as TOML")
        if name == "run":
            q.add_argument("--out", help="output folder (default: [simulation] output)")
            q.add_argument("--no-progress", action="store_true")
    return p


def main(argv=None) -> int:
    args = _parser().parse_args(argv)
    try:
        cfg = load(args.config, args.mode, args.set)
    except ConfigError as exc:
        print(f"duet: configuration error: {exc}", file=sys.stderr)
        return 2
    if args.command == "validate":
        print(f"{args.config}: valid ({len(cfg.data['components'])} components, "
              f"{len(cfg.data.get('connections', []))} connections, mode "
              f"{cfg.sim.get('mode')})")
        return 0
    from .run import run

    out = args.out or cfg.sim.get("output") or "runs/latest"
    s = run(cfg, out, progress=not args.no_progress)
    verdict = "held" if s["held"] else f"DROPPED at {s['dropped_at']:.3f} s"
    print(f"\n{args.config} [{cfg.sim.get('mode')}]: box {verdict}; max slip "
          f"{s['max_slip_mm']:.1f} mm, rms tracking error {s['rms_tracking_error_mm']:.1f} mm, "
          f"real-time factor {s['rtf']:.2f}")
    print(f"{'component':<12}{'calls':>8}{'period ms':>11}{'median us':>11}{'p99 us':>9}"
          f"{'misses':>8}")
    for name, c in s["components"].items():
        print(f"{name:<12}{c['calls']:>8}{c['period_s'] * 1e3:>11.1f}"
              f"{c['step_us_median']:>11.1f}{c['step_us_p99']:>9.1f}{c['deadline_misses']:>8}")
    print(f"results in {out}/")
    return 0


if __name__ == "__main__":
    sys.exit(main())
