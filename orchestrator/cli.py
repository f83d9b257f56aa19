"""The ``duet`` command.

Exit codes of ``duet run``: 0 the run completed (held or dropped: a drop is a result);
2 the input was rejected before anything ran (configuration, arguments, output folder, an
FMU or component that cannot be set up); 3 the run started and stopped on a component's
failure, with everything up to then kept; 130 / 143 / 129 interrupted by SIGINT / SIGTERM /
SIGHUP (a closed terminal counts as SIGTERM; ``summary.json`` says ``interrupted``); 1 only
for a bug in Duet (its traceback is shown with ``duet --debug ...``).
"""

from __future__ import annotations

import argparse
import sys

from fmu.importer import FMUError, exit_now, fmus_loaded

from .config import ConfigError, load


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("duet")
    except PackageNotFoundError:  # run from a source tree that is not installed
        return "(not installed)"


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="duet", description="Dual-arm controller co-simulation")
    p.add_argument("--debug", action="store_true",
                   help="show the traceback of an unexpected error (a bug in Duet)")
    p.add_argument("--version", action="version", version=f"duet {_version()}")
    sub = p.add_subparsers(dest="command", required=True)
    for name, helptext in (("run", "run a configuration"),
                           ("validate", "check a configuration without running it")):
        q = sub.add_parser(name, help=helptext)
        q.add_argument("config", help="the run configuration (TOML), e.g. "
                       "configs/experiment_a.toml")
        q.add_argument("--mode", help="control mode (a file of configs/modes/)")
        q.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                       help="override a field, the value parsed as TOML")
        q.add_argument("--fmus", metavar="DIR",
                       help="run each component that has DIR/KIND.fmu as that FMU")
        if name == "run":
            q.add_argument("--out", help="output folder (default: [simulation] output)")
            q.add_argument("--no-progress", action="store_true",
                           help="no progress on stderr")
            q.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
            q.add_argument("--realtime", action="store_true",
                           help="pace each tick to its deadline on the wall clock and report "
                           "every tick's lateness and the real-time factors")
            q.add_argument("--realtime-factor", metavar="X",
                           help="with --realtime: X simulated seconds per wall-clock second "
                           "(default 1; 2 runs twice as fast as real time, 0.5 half as fast)")
            q.add_argument("--spin-us", metavar="US",
                           help="with --realtime: read the clock in a loop for the last US "
                           "microseconds before each deadline instead of sleeping (closer "
                           "to the deadline; keeps a core busy; default 0)")
            q.add_argument("--csv", action="store_true",
                           help="also write signals.csv (headers 'name [unit]')")
            q.add_argument("--mat", action="store_true",
                           help="also write signals.mat (MATLAB: plant.ft_l[1] becomes "
                           "plant_ft_l_1; duet_names, mat_names and units map them)")
            q.add_argument("--replay", action="store_true",
                           help="also write replay.rrd, the run in 3D (rerun replay.rrd)")
            q.add_argument("--overwrite", action="store_true",
                           help="replace a run already in the output folder (it is kept "
                           "aside until the new one completes, and put back if it does not)")
    q = sub.add_parser("replay", help="a run folder's replay.rrd: the run in 3D (Rerun)")
    q.add_argument("run_dir", help="a run's output folder")
    q = sub.add_parser("plot", help="PNG plots and index.html of a run folder")
    q.add_argument("run_dir", help="a run's output folder (holding signals.parquet, or the "
                   "signals.arrows of a run that did not finish)")
    q = sub.add_parser("build-fmus", help="build one FMI co-simulation FMU per component")
    q.add_argument("--fmi", type=int, choices=(2, 3), action="append",
                   help="FMI version (default: both)")
    q.add_argument("--out", help="folder for NAME.fmu (default build/fmus/fmi2 or fmi3; "
                   "with one --fmi only)")
    q.add_argument("--force", action="store_true", help="rebuild FMUs that are up to date")
    q.add_argument("--kind", action="append", help="only this component kind")
    q.add_argument("--native", action="store_true",
                   help="native FMUs of the controller's laws (generated C, no Python inside; "
                   "default folders build/fmus/native-fmi2 and native-fmi3), and "
                   "controller.fmu and controller_empc.fmu, the whole controller of mode "
                   "mpc_neso_ac and of empc_neso_ac (--kind controller: that one alone)")
    q.add_argument("--component", metavar="FILE.py",
                   help="the FMU of a component of one's own (a file duet describe --template "
                   "wrote and you filled), packaged as Duet's; named after the file")
    q = sub.add_parser("sweep", help="many runs of one configuration (on Ray or local processes)")
    q.add_argument("sweep_file", help="the sweep file (TOML: [sweep] and [grid] or [random])")
    q.add_argument("--workers", type=int, help="Ray workers (default: the cores); 1: in "
                   "this process, one run after the other")
    q.add_argument("--ray-address", help="an existing Ray cluster (e.g. ray://host:10001)")
    q.add_argument("--backend", choices=("ray", "pool"),
                   help="where the runs go: ray (default: a local Ray, or --ray-address) or "
                   "pool (local processes); --workers 1 runs in this process either way")
    q.add_argument("--out", help="results folder (default runs/sweeps/NAME)")
    q.add_argument("--retry-failed", action="store_true", help="run failed points again")
    q.add_argument("--restart", action="store_true",
                   help="the folder holds another sweep's results: set them aside "
                   "(OUT.previous) and start over")
    q.add_argument("--no-plots", action="store_true", help="skip the sweep's figures")
    q = sub.add_parser("reproduce", help="both papers' experiments afresh, with a report")
    q.add_argument("--quick", action="store_true",
                   help="the two experiments in every mode and a shorter estimation part "
                   "(for CI)")
    q.add_argument("--out", default="report", help="report folder (default: report)")
    q.add_argument("--workers", type=int, help="processes for the runs (default: the cores)")
    q.add_argument("--readme", metavar="README.md",
                   help="also rewrite this README's Results section (between its markers)")
    q.add_argument("--no-progress", action="store_true", help="no progress on stderr")
    q.add_argument("--overwrite", action="store_true",
                   help="the report folder holds other content: keep it as OUT.previous "
                   "and start afresh (an earlier report's own folder needs no --overwrite)")
    q = sub.add_parser("describe", help="what can be configured: component kinds (variables, "
                       "parameters, periods), modes, or a configuration's components")
    q.add_argument("target", nargs="?", metavar="KIND | MODE | CONFIG",
                   help="a component kind, a mode or a run configuration (default: list all)")
    q.add_argument("--json", action="store_true", help="print JSON instead of tables")
    q.add_argument("--template", metavar="KIND",
                   help="write a Python component with KIND's variables to fill (--out)")
    q.add_argument("--out", help="folder for the --template file")
    q = sub.add_parser("export", help="write the system for another co-simulation tool")
    q.add_argument("config", help="the run configuration (TOML) to export")
    q.add_argument("--format", choices=("osp", "ssp"), required=True,
                   help="osp: OspSystemStructure.xml beside the FMUs; ssp: one SSP archive")
    q.add_argument("--out", required=True, help="folder for the system and its FMUs")
    q.add_argument("--mode", help="control mode (a file of configs/modes/)")
    q.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a field, the value parsed as TOML")
    q.add_argument("--allow-lossy", action="store_true",
                   help="export even what the system cannot say (a connection delay, ...), "
                   "dropping it with a warning, instead of failing")
    q.add_argument("--native", action="store_true",
                   help="native FMUs (C, no Python) of the controller components and chains "
                   "that have a native law; the plant stays a Python FMU")
    q.add_argument("--whole-controller", action="store_true",
                   help="with --native: two simulators, the plant and the whole controller as "
                   "one native FMU (controller.fmu, controller_empc.fmu)")
    return p


def _sweep(args) -> int:
    from pathlib import Path

    from .sweep import SweepInterrupted, load_sweep, run_sweep

    try:
        sw = load_sweep(args.sweep_file)
    except ConfigError as exc:
        print(f"duet: sweep: {exc}", file=sys.stderr)
        return 2
    out = Path(args.out or f"runs/sweeps/{Path(args.sweep_file).stem}")
    if args.workers is not None and args.workers < 1:
        print("duet: sweep: --workers must be >= 1", file=sys.stderr)
        return 2
    try:
        rows = run_sweep(sw, out, args.workers, args.ray_address, args.retry_failed,
                         restart=args.restart, backend=args.backend)
    except ConfigError as exc:
        print(f"duet: sweep: {exc}", file=sys.stderr)
        return 2
    except SweepInterrupted as exc:
        print(f"duet: sweep interrupted by {exc.signal_name}; the points finished before are "
              f"in {out}/results.jsonl (run the same command to go on)", file=sys.stderr)
        return 128 + _signal_number(exc.signal_name)
    ok = [r for r in rows if r["status"] == "completed"]
    from .sweep_table import table_lines, write_csv

    write_csv(rows, sw.varied, sw.metrics, out / "results.csv")
    print("\n".join(table_lines(rows, sw.varied, sw.metrics)))
    print(f"{len(rows)} of {len(sw.points)} points done ({len(rows) - len(ok)} failed); "
          f"results in {out}/sweep.parquet and results.csv (a point re-runs alone with duet "
          f"run {out}/runs/NNNN/config.toml)")
    for mode in dict.fromkeys(r["mode"] for r in rows):
        mine = [r for r in ok if r["mode"] == mode]
        held = sum(bool(r.get("held")) for r in mine)
        print(f"  {mode}: held in {held} of {len(mine)} runs")
    if not args.no_plots:
        from .sweep_plots import plot_sweep

        for f in plot_sweep(rows, sw.varied, out):
            print(f"  figure: {f}")
    # 0 when every point completed, 3 when any failed (after all the others ran)
    return 3 if len(ok) < len(rows) else 0


def _build_fmus(args) -> int:
    from fmu.export.build import CHAINS, KINDS, build_fmus

    versions = args.fmi or [2, 3]
    if args.out and len(versions) > 1:
        print("duet: build-fmus --out needs exactly one --fmi", file=sys.stderr)
        return 2
    try:
        if args.native:
            return _build_native(args, versions)
        if args.component and (args.native or args.kind):
            print("duet: build-fmus --component builds that file's FMU alone (no --kind, no "
                  "--native)", file=sys.stderr)
            return 2
        for v in versions:
            paths = build_fmus(v, args.out, kinds=tuple(args.kind or KINDS + CHAINS),
                               force=args.force, user=args.component)
            if paths:
                print(f"FMI {v}.0: {len(paths)} FMUs up to date in {paths[0].parent}/")
    except (ValueError, RuntimeError) as exc:  # RuntimeError: no C compiler, or it failed
        print(f"duet: build-fmus: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"duet: build-fmus: --out {args.out}: cannot write there ({exc.strerror}: "
              f"{exc.filename})", file=sys.stderr)
        return 2
    return 0


def _describe(args) -> int:
    from .describe import main as describe

    if args.template:
        from .template import write_template

        if args.target or not args.out:
            print("duet: describe --template KIND needs --out DIR and no other target",
                  file=sys.stderr)
            return 2
        try:
            path, build, use = write_template(args.template, args.out)
        except (ValueError, OSError) as exc:
            print(f"duet: describe --template: {exc}", file=sys.stderr)
            return 2
        print(f"wrote {path}: fill in its do_step, then build it into an FMU with\n  {build}\n"
              f"and run it in place of {args.template}, e.g.\n  {use}")
        return 0
    try:
        code, text = describe(args.target, args.json, load)
    except ConfigError as exc:
        print(f"duet: configuration error: {exc}", file=sys.stderr)
        return 2
    print(text, file=sys.stdout if code == 0 else sys.stderr)
    return code


def _reproduce(args) -> int:
    from .reproduce.main import reproduce
    from .reproduce.tables import outcome

    if args.workers is not None and args.workers < 1:
        print("duet: reproduce: --workers must be >= 1", file=sys.stderr)
        return 2
    from .reproduce.report_folder import ReportFolderError
    from .signals import Interrupted, exit_code

    try:
        res = reproduce(args.out, args.quick, args.workers, args.readme,
                        progress=not args.no_progress, overwrite=args.overwrite)
    except ReportFolderError as exc:  # refused before anything was written
        print(f"duet: reproduce: {exc}", file=sys.stderr)
        return 2
    except (ValueError, OSError) as exc:
        print(f"duet: reproduce: {exc} (results so far are in {args.out}/)", file=sys.stderr)
        return 2
    except Interrupted as exc:
        print(f"duet: reproduce interrupted by {exc}; the runs finished before are in "
              f"{args.out}/results.jsonl", file=sys.stderr)
        return exit_code(exc.signum)
    for r in res["rows"]:
        if r["group"] == "main":
            print(f"{r['name']:<28} {outcome(r)}")
    failed = [r["name"] for r in res["rows"] if r.get("status") != "completed"]
    print(f"report in {res['out']}/ (README.md, index.html); {len(res['rows'])} runs in "
          f"{res['wall_s'] / 60:.1f} min" + (f"; FAILED: {', '.join(failed)}" if failed else ""))
    return 3 if failed else 0  # every run was tried; any failure: 3


def main(argv=None) -> int:
    args = _parser().parse_args(argv)
    if args.command == "plot":
        from .plots import plot_run
        from .run_files import RunFileError

        try:
            files = plot_run(args.run_dir)
        except (FileNotFoundError, RunFileError) as exc:  # no recording, a damaged file
            print(f"duet: {exc}", file=sys.stderr)
            return 2
        print(f"wrote {len(files)} files into {args.run_dir}/ (open index.html)")
        return 0
    if args.command == "replay":
        from .plots import plot_run
        from .replay import write_replay

        try:  # ValueError: what the recording lacks, a damaged file of the folder
            path = write_replay(args.run_dir)
            plot_run(args.run_dir)  # index.html shows the animation
        except (FileNotFoundError, ValueError) as exc:
            print(f"duet: replay: {exc}", file=sys.stderr)
            return 2
        print(f"wrote {path} and replay.gif (open the recording with: rerun {path})")
        return 0
    if args.command == "build-fmus":
        return _build_fmus(args)
    if args.command == "sweep":
        return _sweep(args)
    if args.command == "reproduce":
        return _reproduce(args)
    if args.command == "describe":
        return _describe(args)
    try:
        realtime = _realtime(args) if args.command == "run" else False
    except ValueError as exc:
        print(f"duet: {exc}", file=sys.stderr)
        return 2
    try:
        cfg = load(args.config, args.mode, args.set, getattr(args, "fmus", None))
    except ConfigError as exc:
        print(f"duet: configuration error: {exc}", file=sys.stderr)
        return 2
    if args.command == "export":
        from .export import export

        try:
            written = export(cfg, args.format, args.out, allow_lossy=args.allow_lossy,
                             warn=lambda text: print(text, file=sys.stderr),
                             native=args.native, whole_controller=args.whole_controller,
                             progress=lambda text: print(text, file=sys.stderr, flush=True))
        except (ConfigError, FMUError, RuntimeError) as exc:  # RuntimeError: no C compiler
            print(f"duet: export: {exc}", file=sys.stderr)
            return 2
        except OSError as exc:
            print(f"duet: export: --out {args.out}: cannot write there ({exc.strerror}: "
                  f"{exc.filename})", file=sys.stderr)
            return 2
        print(f"wrote {written}" + (" (with the FMUs next to it)" if args.format == "osp"
                                     else ""))
        return 0
    if args.command == "validate":
        print(f"{args.config}: valid ({len(cfg.data['components'])} components, "
              f"{len(cfg.data.get('connections', []))} connections, mode "
              f"{cfg.sim.get('mode')})")
        return 0
    from fmu.system.master import ComponentError

    from .run import run
    from .run_folder import FolderError

    out = args.out or cfg.sim.get("output") or "runs/latest"
    try:
        s = run(cfg, out, progress=not args.no_progress, realtime=realtime, csv=args.csv,
                overwrite=args.overwrite, mat=args.mat)
    except (FMUError, FolderError, ComponentError) as exc:
        print(f"duet: {exc}", file=sys.stderr)
        return 2
    if s["status"] != "completed":
        why = s.get("error") or f"interrupted by {s.get('signal')}"
        print(f"duet: run {s['status']} at t = {s['time_reached_s']:.3f} s: {why} (results "
              f"so far are in {out}/)", file=sys.stderr)
        return {"failed": 3, "interrupted": 128 + _signal_number(s.get("signal"))}[s["status"]]
    verdict = "held" if s["held"] else f"DROPPED at {s['dropped_at']:.3f} s"
    track = s["rms_tracking_error_mm"]
    track = "- (the run ended before the reference's t0)" if track is None else f"{track:.1f} mm"
    print()
    print(f"{'component':<12}{'calls':>8}{'period ms':>11}{'median us':>11}{'p99 us':>9}"
          f"{'misses':>8}")
    for name, c in s["components"].items():
        print(f"{name:<12}{c['calls']:>8}{c['period_s'] * 1e3:>11.1f}"
              f"{c['step_us_median']:>11.1f}{c['step_us_p99']:>9.1f}{c['deadline_misses']:>8}")
    from .run_notes import never_happened_line, timing_legend

    print("\n".join(timing_legend()))
    if "realtime" in s:
        print(_realtime_line(s["realtime"]))
    if args.replay:  # before the plots, so that index.html shows the animation
        from .replay import write_replay

        try:
            print(f"replay: {write_replay(out)} and replay.gif")
        except ValueError as exc:  # the run's results stand; only the replay is missing
            print(f"duet: replay: {exc}", file=sys.stderr)
    if not args.no_plots:
        from .plots import plot_run

        plot_run(out)
    print(f"results in {out}/" + ("" if args.no_plots else " (plots: index.html)"))
    if never_happened_line(out):
        print(never_happened_line(out))
    if s.get("model_mismatch"):
        from .mismatch import mismatch_line

        print(mismatch_line(s["model_mismatch"]))
    # the verdict last, where a user's eye lands
    print(f"{args.config} [{cfg.sim.get('mode')}]: box {verdict}; max slip "
          f"{s['max_slip_mm']:.1f} mm, rms tracking error from t0 {track}, "
          f"real-time factor {s['rtf']:.2f} (simulated s per wall s)")
    return 0


def _realtime(args):
    """The run's pacing from --realtime, --realtime-factor and --spin-us (False: none);
    ValueError in one line for a bad value or one given without --realtime."""
    from .numbers import number
    from .observers import RealTime

    given = {f: v for f, v in (("--realtime-factor", args.realtime_factor),
                               ("--spin-us", args.spin_us)) if v is not None}
    if given and not args.realtime:
        raise ValueError(f"{' and '.join(given)} needs --realtime")
    if not args.realtime:
        return False
    values = {}
    for flag, text in given.items():
        try:
            values[flag] = float(text)
        except ValueError:
            values[flag] = text  # refused below, as not a number
    factor = number("--realtime-factor", values.get("--realtime-factor", 1.0), 1e-6)
    # (at least 1e-6: a million times slower than real time; a smaller one sleeps longer
    # than the clock counts)
    spin = number("--spin-us", values.get("--spin-us", 0.0), 0.0, 1e9,
                  what="a number of microseconds")
    return RealTime(factor, spin)


def _realtime_line(r: dict) -> str:
    """The terminal's line of a paced run: lateness quantiles and real-time factors."""
    if not r["ticks"]:
        return "real time: no tick ran"
    lat, f = r["lateness_us"], (lambda v: "-" if v is None else f"{v:.2f}")
    return (f"real time (factor {r['factor']:g}, spin {r['spin_us']:g} us): tick start "
            f"lateness p50 {lat['p50']:.1f} us, p99 {lat['p99']:.1f} us, max "
            f"{lat['max']:.1f} us; {r['late_ticks']} of {r['ticks']} ticks more than a base "
            f"step late; real-time factor {f(r['rtf_total'])} total, {f(r['rtf_rolling'])} "
            f"over the last {r['rtf_window_s']:g} s")


def _build_native(args, versions) -> int:
    """``build-fmus --native``: the native FMUs of the laws asked (both versions in one
    parallel build: each law's C compiled once) and controller.fmu."""
    from fmu.native.catalog import build_native_fmus
    from fmu.native.controller import MODES as CONTROLLERS
    from fmu.native.controller import build_controller_fmus

    kinds = [k for k in args.kind or () if k not in CONTROLLERS]
    whole = [k for k in CONTROLLERS if not args.kind or k in args.kind]
    mine = {v: [] for v in versions}
    if kinds or not args.kind:
        paths = build_native_fmus(versions, args.out, kinds=kinds or None, force=args.force)
        n = len(paths) // len(versions)  # grouped by version, in the order asked
        for i, v in enumerate(versions):
            mine[v] += paths[i * n:(i + 1) * n]
    if whole:  # the whole controller of a mode, one FMU each
        built = build_controller_fmus(versions, args.out, force=args.force, names=whole)
        for i, v in enumerate(versions):
            mine[v] += built[i * len(whole):(i + 1) * len(whole)]
    for v, paths in mine.items():
        print(f"FMI {v}.0: {len(paths)} native FMUs up to date in {paths[0].parent}/")
    return 0


def _signal_number(name: str | None) -> int:
    """The signal's number; SIGINT's for a name that is none."""
    import signal

    from .signals import signal_number

    try:
        return signal_number(name)
    except (KeyError, TypeError):
        return int(signal.SIGINT)


def entry() -> None:
    """The console script: main(), then exit (past native finalizers if FMUs ran).

    An unexpected exception is a bug in Duet: one line and exit 1, the traceback with
    ``--debug``.
    """
    from .signals import Interrupted, exit_code, raising

    debug = "--debug" in sys.argv[1:]
    try:
        with raising():  # a run only notes them (orchestrator.run); elsewhere they stop duet
            code = main()
    except KeyboardInterrupt:
        code = 130
    except Interrupted as exc:
        print(f"duet: interrupted by {exc}", file=sys.stderr)
        code = exit_code(exc.signum)
    except Exception as exc:  # a bug: say so in one line unless asked for the traceback
        if debug:
            raise
        print(f"duet: internal error: {type(exc).__name__}: {exc} (run with --debug for the "
              "traceback)", file=sys.stderr)
        code = 1
    if fmus_loaded():
        exit_now(code)
    sys.exit(code)


if __name__ == "__main__":
    entry()
