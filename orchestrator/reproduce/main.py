"""``duet reproduce``: both papers' experiments afresh, and a report (README.md, index.html,
figures) a reader can check at a glance.

The transport runs are a batch (:mod:`orchestrator.batch`) on a pool of processes (one per
core by default); their rows are appended to ``OUT/results.jsonl`` as they finish, so what
ran is kept if the job stops. The estimation simulations run afterwards in the main
process. Nothing is read from earlier invocations: what an earlier reproduction wrote into
``OUT`` is deleted first, and nothing else (:mod:`.report_folder`). On SIGINT / SIGTERM /
SIGHUP the queued runs are cancelled and the workers stopped, and a worker dies with the
main process (:mod:`orchestrator.batch.pool`).
"""

from __future__ import annotations

import html
import json
import os
import shutil
import time
from pathlib import Path

from .. import batch
from ..replay import write_animation
from . import estimation, execution_time, figures, removal, sensitivity, tables, unknown_load
from .diagnosis import diagnosis_text, reserve_rule_text
from .report_folder import add_entries, claim
from .transport import batch_job, jobs

FIG_DIR = "figures"
RESULTS_START = "<!-- results:start (written by duet reproduce --readme) -->"
RESULTS_END = "<!-- results:end -->"


def _run_transport(out: Path, quick: bool, workers: int, progress: bool) -> list[dict]:
    """Run the transport jobs (in a pool when workers > 1); returns the rows in job order."""
    todo = jobs(quick)
    order = {j.name: i for i, j in enumerate(todo)}
    rows = []
    log = (out / "results.jsonl").open("w")

    def record(row):
        rows.append(row)
        log.write(json.dumps(row) + "\n")
        log.flush()

    try:
        batch.run_batch([batch_job(j, out) for j in todo], batch.Local(workers), record,
                        "duet reproduce" if progress else None)
    finally:
        log.close()
    return sorted(rows, key=lambda r: order[r["name"]])


def _md_table(header, body) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in body]
    return "\n".join(lines)


def _html_table(header, body) -> str:
    head = "".join(f"<th>{html.escape(h)}</th>" for h in header)
    rows = "".join("<tr>" + "".join(f"<td>{html.escape(str(c))}</td>" for c in r) + "</tr>"
                   for r in body)
    return f"<table><tr>{head}</tr>{rows}</table>"


def _sections(out, rows, est, figs, quick):
    """(title, text, table or None, figures) of the report, in order."""
    failed = [r for r in rows if r.get("status") != "completed"]
    s = [("Transport paper: outcomes",
          "Experiments A (pushes of 2 N along the box's z, then x) and B (weights of 50, 100, "
          "200, 100, 200, 100 g, one by one) on the DART plant, each in every mode; the box "
          "counts as dropped when it slips 20 mm on a pad. Mode `ac` runs with the paper's "
          "literal desired normal force mu m g / 2 and with m g / (2 mu); "
          "`mpc_neso_ac_literal` is the proposed controller with the observer wired as the "
          "paper writes it (on the MPC's commanded force instead of the wrist F/T); "
          "`mpc_neso_ac_grip` adds the grip reflex, beyond the paper (controller/grip.py). "
          "Slip "
          "covers the time the box was held; the tracking error, the smallest friction "
          "reserve (margin to slip of either pad's total force under the plant's friction "
          "model) and the disturbance estimate error the held time from the reference's "
          "t0 = 1 s; the latter compares the NESO's estimate with the applied force plus the "
          "added weight (world frame, RMS of the norm), and gives it as a share of the true "
          "disturbance's RMS.",
          tables.outcome_table(rows), [figs[k] for k in ("slip_A", "slip_B") if k in figs])]
    why = diagnosis_text(out, rows, with_tables=not quick)
    if why:
        s.append(("Why each controller holds or drops the box", why, None, []))
    s.append(("The proposed controller in motion",
              "Experiments A and B with MPC + NESO + AC, drawn from the recordings: the arms' "
              "links, the pads (orange), the box, the reference path (dashed), the external "
              "force (red) and the NESO's estimate (green), one frame per 0.2 s of simulated "
              "time; `duet replay` writes the same runs as Rerun recordings.", None,
              [figs[k] for k in ("anim_A", "anim_B") if k in figs]))
    s.append(("Figures like the paper's Fig. 6 and Fig. 8 (MPC + NESO + AC)",
              "(a) the NESO's estimate against the true disturbance, (b) position error, "
              "(c)-(d) the F/T forces of each sensor in its frame; pushes shaded, weights as "
              "grey lines, the drop dotted red.", None,
              [figs[k] for k in ("fig6_A", "fig8_B") if k in figs]))
    if not quick:
        s.append(("Experiment A with pushes from 1 to 4 N", "", tables.push_table(rows), []))
        s.append(("What decides whether the box is held (mode mpc_neso_ac)",
                  "One parameter varied at a time from the main run's values. "
                  + reserve_rule_text(),
                  tables.parameter_table(rows, "mpc_neso_ac"), []))
        s.append(("The friction reserve's design rate r (modes mpc_ac, mpc_neso_ac)",
                  sensitivity.rate_note(rows), sensitivity.rate_table(rows),
                  [figs[k] for k in ("rate",) if k in figs]))
        s.append(("An unknown load (modes mpc_neso_ac, mpc_neso_ac_grip)",
                  unknown_load.load_note(rows), unknown_load.load_table(rows), []))
        s.append(("Experiment B with weights removed (mode mpc_neso_ac)",
                  removal.removal_note(), removal.removal_table(out, rows),
                  [figs[k] for k in ("removal_B",) if k in figs]))
        s.append(("What happens if a sensor or a component fails (mode mpc_neso_ac)",
                  "Experiment A with its pushes, and one fault each (scenario events "
                  "ft_dropout, camera_loss and component_fault): a wrist sensor that keeps "
                  "its last reading or reads zero, the camera delivering no new frame, the "
                  "observer failing (the run then ends as failed at that time, with "
                  "everything up to then on disk).",
                  tables.fault_table(rows), []))
        s.append(("Where experiment A's tracking error comes from",
                  "Mode mpc_neso_ac in experiment A with the Kinova Gen3's joint-speed limits "
                  "(1.39 rad/s on joints 1-4, 1.22 rad/s on 5-7) or three times them (in the "
                  "plant and in the admittance's scaling), and with the MPC predicting the "
                  "admittance-held box or the paper's free mass. The pseudo-inverse's "
                  "damping never acts in these runs (the manipulability stays above its "
                  "threshold: damping_max = 0 gives the same run bit for bit).",
                  tables.tracking_table(rows), []))
    if not quick:
        s.append(("The arms placed otherwise",
                  "Mode mpc_neso_ac in experiment A with the arms' bases moved through the "
                  "run's [scene] table, which places the plant's arms and the controller's "
                  "arm model alike (contact QP, admittance, estimator, EMPC).",
                  tables.placement_table(rows), []))
    s.append(("Computation time per control loop",
              "Wall time of the MPC step plus the contact QP step (mode mpc_neso_ac) and of "
              "the EMPC step (mode empc_neso_ac), measured in the main runs above over the "
              "loops that started while the box was held, beside the paper's figures "
              "(MATLAB on another computer). Both run every 100 ms; the runs share the "
              "machine's cores, one run per core, one thread per run.",
              tables.timing_table(rows), []))
    if any(r["group"] == "execution" for r in rows):
        s.append(("What the computation time does to the box (policy skip)",
                  execution_time.execution_note(rows), execution_time.execution_table(rows),
                  [figs[k] for k in ("execution",) if k in figs]))
    s.append(("Estimation paper: centre of gravity from the F/T sensors",
              tables.estimation_note(), tables.estimation_table(est["cases"], est["noise_free"]),
              [figs[k] for k in sorted(figs) if k.startswith("cog_")]))
    s.append(("Estimation paper: contact points against DART's",
              "Each estimated contact point against the contact DART reports on that link "
              "(single contact: the forearm; two-point: A on the upper arm, B on the "
              "forearm), and the mass from the two sensors' vertical forces; with the "
              f"{estimation.SENSOR}'s noise.",
              tables.contact_table(est["cases"]), []))
    s.append(("Estimation error against the averaging window",
              tables.window_note(est["windows"]),
              tables.window_table(est["windows"], est["cases"], est["noise_free"]),
              [figs["windows"]]))
    s.append(("Estimation error against the sensor noise, averaged over a window",
              tables.noise_note(est["noise"]),
              tables.noise_table(est["noise"]), [figs["noise"]]))
    s.append(("Model error",
              "Single contact without noise, the controller's arm model differing from the "
              "plant's; the CoG error (norm, worst estimate) against u.",
              tables.model_error_table(est["model"]), [figs["model"]]))
    if failed:
        s.insert(0, ("Failed runs", "", (["run", "error"],
                                         [[r["name"], r["error"]] for r in failed]), []))
    return s


def write_report(out: Path, rows, est, figs, quick, wall) -> None:
    sections = _sections(out, rows, est, figs, quick)
    title = "Duet: the papers' experiments reproduced" + (" (quick)" if quick else "")
    stamp = (f"Generated by `duet reproduce{' --quick' if quick else ''}` in {wall / 60:.1f} "
             f"min ({len(rows)} transport runs).")
    md = [f"# {title}", "", stamp, ""]
    htm = [f"<!doctype html><html lang='en'><head><meta charset='utf-8'><title>{title}</title>"
           "<style>body{font-family:sans-serif;max-width:1100px;margin:auto}"
           "table{border-collapse:collapse;font-size:13px}td,th{border:1px solid #bbb;"
           "padding:3px 6px}</style></head><body>", f"<h1>{html.escape(title)}</h1>",
           f"<p>{html.escape(stamp)}</p>"]
    for head, text, table, imgs in sections:
        md += [f"## {head}", ""] + ([text, ""] if text else [])
        htm += [f"<h2>{html.escape(head)}</h2>"] + ([f"<p>{html.escape(text)}</p>"]
                                                      if text else [])
        if table is not None:
            md += [_md_table(*table), ""]
            htm.append(_html_table(*table))
        for p in imgs:
            rel = p.relative_to(out).as_posix()
            alt = html.escape(f"{head}: {p.stem.replace('_', ' ')}", quote=True)
            md += [f"![{p.stem}]({rel})", ""]
            htm.append(f"<p><img src='{rel}' alt=\"{alt}\" style='max-width:100%'></p>")
    (out / "README.md").write_text("\n".join(md))
    (out / "index.html").write_text("\n".join(htm) + "</body></html>")


def update_readme(readme: Path, out: Path, rows, figs) -> None:
    """Replace the project README's Results section with the headline table and figures."""
    text = readme.read_text()
    if RESULTS_START not in text or RESULTS_END not in text:
        raise ValueError(f"{readme}: no results markers ({RESULTS_START!r} ... "
                         f"{RESULTS_END!r}) to write between")
    docs = readme.parent / "docs" / "results"
    docs.mkdir(parents=True, exist_ok=True)
    links = []
    for key in ("fig6_A", "slip_B"):
        if key in figs:
            shutil.copy(figs[key], docs / figs[key].name)
            links.append(f"![{key}](docs/results/{figs[key].name})")
    block = "\n".join([RESULTS_START, "", _md_table(*tables.outcome_table(rows)), "",
                       _md_table(*tables.timing_table(rows)), "", *links, "", RESULTS_END])
    a, b = text.index(RESULTS_START), text.index(RESULTS_END) + len(RESULTS_END)
    readme.write_text(text[:a] + block + text[b:])


REPORT_FILES = ("results.jsonl", "estimation.json", "qualitative.json", "README.md",
                "index.html")


def reproduce(out: str | Path = "report", quick: bool = False, workers: int | None = None,
              readme: str | Path | None = None, progress: bool = True,
              overwrite: bool = False) -> dict:
    """Run everything and write the report; returns {"rows", "qualitative", "out"}.
    ``overwrite``: a folder holding other content is kept as OUT.previous (see
    :mod:`.report_folder`); raises ReportFolderError when ``out`` cannot be used."""
    t0 = time.perf_counter()
    out = Path(out)
    names = [j.name for j in jobs(quick)]
    claim(out, overwrite, [*REPORT_FILES, *(f"runs/{n}" for n in names),
                           *(f"runs/.{n}.lock" for n in names)])
    (out / FIG_DIR).mkdir(parents=True, exist_ok=True)
    workers = workers or os.cpu_count() or 1
    rows = _run_transport(out, quick, workers, progress)
    # The estimation paper's simulations are cheap and serial: after the pool, so that they
    # do not take a core from the runs whose loop times the report shows.
    t_est = time.perf_counter()
    est = {"cases": estimation.main_cases(quick),
           "noise_free": estimation.main_cases(quick, force_noise=0.0, torque_noise=0.0),
           "windows": estimation.window_sweep(quick),
           "noise": estimation.noise_sweep(quick), "model": estimation.model_error_sweep(quick)}
    est["wall_s"] = time.perf_counter() - t_est
    (out / "estimation.json").write_text(json.dumps(estimation.summary(est), indent=1))
    fig_dir = out / FIG_DIR
    add_entries(out, [f"{FIG_DIR}/{n}" for n in (
        "slip_A.png", "slip_B.png", "fig6_A.png", "fig8_B.png", "anim_A.gif", "anim_B.gif",
        "reserve_rate.png", "removal_B.png", "estimation_window.png", "estimation_noise.png",
        "model_error.png", *(f"cog_{i}.png" for i in range(len(est["cases"]))))])
    figs = {}
    by_name = {r["name"]: r for r in rows if r.get("status") == "completed"}
    for exp in ("A", "B"):
        figs[f"slip_{exp}"] = figures.slip_figure(out, rows, exp, fig_dir / f"slip_{exp}.png")
        name = f"{exp}-mpc_neso_ac"
        if name in by_name:
            key = "fig6_A" if exp == "A" else "fig8_B"
            figs[key] = figures.paper_figure(
                out / "runs" / name, by_name[name],
                f"Experiment {exp}, MPC + NESO + AC ({tables.outcome(by_name[name])})",
                fig_dir / f"{key}.png")
            figs[f"anim_{exp}"] = write_animation(out / "runs" / name,
                                                  fig_dir / f"anim_{exp}.gif")
    if any(r["group"] == "execution" for r in rows):
        figs["execution"] = execution_time.execution_figure(rows, fig_dir / "execution_time.png")
    if any(r["group"] == "rate" for r in rows):
        figs["rate"] = sensitivity.rate_figure(rows, fig_dir / "reserve_rate.png")
    rm = next((r for r in rows if r["group"] == "removal" and r.get("status") == "completed"),
              None)
    if rm is not None:
        figs["removal_B"] = figures.paper_figure(
            out / "runs" / rm["name"], rm, f"Experiment B, weights removed ({tables.outcome(rm)})",
            fig_dir / "removal_B.png")
    for i, case in enumerate(est["cases"].values()):
        figs[f"cog_{i}"] = figures.cog_figure(case, fig_dir / f"cog_{i}.png")
    figs["windows"] = figures.window_figure(est["windows"], fig_dir / "estimation_window.png")
    figs["noise"] = figures.noise_figure(est["noise"], fig_dir / "estimation_noise.png",
                                         estimation.NOISE_WINDOW)
    figs["model"] = figures.model_error_figure(est["model"], fig_dir / "model_error.png")
    add_entries(out, [p.relative_to(out).as_posix() for p in figs.values()])
    qual = tables.qualitative(rows)
    (out / "qualitative.json").write_text(json.dumps(qual, indent=1))
    wall = time.perf_counter() - t0
    write_report(out, rows, est, figs, quick, wall)
    if readme is not None:
        update_readme(Path(readme), out, rows, figs)
    return {"rows": rows, "qualitative": qual, "out": out, "wall_s": wall,
            "estimation_wall_s": est["wall_s"]}
