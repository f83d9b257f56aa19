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
            q.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
            q.add_argument("--realtime", action="store_true",
                           help="pace the run to the wall clock and report the jitter")
            q.add_argument("--csv", action="store_true", help="also write signals.csv")
    q = sub.add_parser("plot", help="PNG plots and index.html of a run folder")
    q.add_argument("run_dir")
    return p


def main(argv=None) -> int:
    args = _parser().parse_args(argv)
    if args.command == "plot":
        from .plots import plot_run

        try:
            files = plot_run(args.run_dir)
        except FileNotFoundError as exc:
            print(f"duet: {exc}", file=sys.stderr)
            return 2
        print(f"wrote {len(files)} files into {args.run_dir}/ (open index.html)")
        return 0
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
    s = run(cfg, out, progress=not args.no_progress, realtime=args.realtime, csv=args.csv)
    verdict = "held" if s["held"] else f"DROPPED at {s['dropped_at']:.3f} s"
    print(f"\n{args.config} [{cfg.sim.get('mode')}]: box {verdict}; max slip "
          f"{s['max_slip_mm']:.1f} mm, rms tracking error {s['rms_tracking_error_mm']:.1f} mm, "
          f"real-time factor {s['rtf']:.2f}")
    print(f"{'component':<12}{'calls':>8}{'period ms':>11}{'median us':>11}{'p99 us':>9}"
          f"{'misses':>8}")
    for name, c in s["components"].items():
        print(f"{name:<12}{c['calls']:>8}{c['period_s'] * 1e3:>11.1f}"
              f"{c['step_us_median']:>11.1f}{c['step_us_p99']:>9.1f}{c['deadline_misses']:>8}")
    if "realtime" in s:
        r = s["realtime"]
        print(f"real time: {r['late_ticks']} of {r['ticks']} ticks late, jitter median "
              f"{r['jitter_us_median']:.0f} us, p99 {r['jitter_us_p99']:.0f} us")
    if not args.no_plots:
        from .plots import plot_run

        plot_run(out)
    print(f"results in {out}/" + ("" if args.no_plots else " (plots: index.html)"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
