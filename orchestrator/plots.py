"""``duet plot RUN_DIR``: PNG figures of a run and an index.html that shows them with the
summary. Figures whose signals were not recorded are left out (and listed)."""

from __future__ import annotations

import html
import json
import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .run_files import read_json, read_signals_table, read_toml  # noqa: E402
from .run_notes import REALTIME, TIMING, name_of  # noqa: E402

#: what the run's figures draw (duet plot reads only these columns)
PLOTTED = ("reference.p_ref", "plant.box_pos", "plant.external_force", "observer.f_e_world",
           "plant.pad_force_l", "plant.pad_force_r", "plant.cone_margin_l",
           "plant.cone_margin_r", "plant.ft_l", "plant.ft_r", "plant.slip_l", "plant.slip_r")


def read_signals(run_dir: str | Path, signals=None) -> dict:
    """A run's signals (signals.parquet, or the stream of a run that did not finish) as
    {column: numpy array}; only ``time`` and ``signals`` when given."""
    table = read_signals_table(run_dir, signals)  # RunFileError naming a damaged file
    return {n: c.to_numpy() for n, c in zip(table.column_names, table.columns, strict=True)}


def columns(table: dict, prefix: str, n: int):
    """Columns ``prefix[1]..prefix[n]`` (or ``prefix`` when n = 1) stacked, or None."""
    names = [f"{prefix}[{i}]" for i in range(1, n + 1)] if n > 1 else [prefix]
    if not all(c in table for c in names):
        return None
    return np.column_stack([table[c] for c in names])


def shade_events(ax, events, span: tuple[float, float] | None = None):
    """Grey spans for the force events, grey lines at the mass events; with ``span``
    (t_first, t_last, the run's own) only those that happened within it, clipped to it: a
    short run's plot shows no event after its end."""
    t0, t1 = span or (-math.inf, math.inf)
    for ev in events:
        start = ev.get("start", 0.0)
        if not isinstance(start, int | float) or start > t1:
            continue
        if ev.get("type") == "force":
            end = min(start + ev.get("duration", 0.0), t1)
            ax.axvspan(max(start, t0), end, color="0.9", zorder=0)
        elif ev.get("type") == "mass":
            ax.axvline(start, color="0.7", lw=0.8, zorder=0)


def plot_run(run_dir: str | Path) -> list[Path]:
    """Write the figures and index.html into ``run_dir``; returns the files written."""
    run = Path(run_dir)
    # FileNotFoundError naming the folder when it holds no recording
    t = read_signals(run, PLOTTED)
    time = t["time"]
    summary = read_json(run / "summary.json")
    events = read_toml(run / "config.toml").get("scenario", {}).get("events", [])
    written, missing = [], []
    drop = summary.get("dropped_at")
    alt = {}  # figure -> alt text

    def figure(name, title, panels, held_view=False):
        """Panels over time; ``held_view``: after a drop, the axes show the held phase and a
        little of the fall (the drop marked), and an inset the whole run."""
        fig, axes = plt.subplots(len(panels), 1, figsize=(8, 2.2 * len(panels)), sharex=True,
                                 squeeze=False)
        span = (float(time[0]), float(time[-1])) if len(time) else (0.0, 0.0)
        for ax, draw in zip(axes[:, 0], panels, strict=True):
            shade_events(ax, events, span)
            draw(ax)
            ax.grid(alpha=0.3)
            if span[1] > span[0]:
                ax.set_xlim(*span)  # the run's own time, not the scenario's
            if drop is not None:
                ax.axvline(drop, color="r", ls=":", lw=1.2)
                if held_view:
                    _held_view(ax, drop)
        axes[-1, 0].set_xlabel("time [s]")
        if drop is not None:
            title += f"\nbox dropped at {drop:.3f} s (red dotted)" + \
                ("; the axes show the held phase, the inset the whole run" if held_view else "")
        alt[name] = title
        fig.suptitle(title, fontsize=10)
        fig.tight_layout()
        path = run / f"{name}.png"
        fig.savefig(path, dpi=90)
        plt.close(fig)
        written.append(path)

    def versus(name, title, ref_sig, ref_label, sig, label, ylabel):
        """Three axes of a signal against its reference (dashed)."""
        a, b = columns(t, ref_sig, 3), columns(t, sig, 3)
        if a is None or b is None:
            missing.append(name)
            return

        def axis(k):
            def draw(ax):
                ax.plot(time, a[:, k], "k--", lw=1, label=ref_label)
                ax.plot(time, b[:, k], lw=1.2, label=label)
                ax.set_ylabel(ylabel.format("xyz"[k]))
                ax.legend(loc="best", fontsize=7)
            return draw
        figure(name, title, [axis(k) for k in range(3)], held_view=True)

    versus("position", "Box position and reference (world)", "reference.p_ref", "reference",
           "plant.box_pos", "box", "{} [m]")
    versus("external_force", "External force: estimated vs applied (world)",
           "plant.external_force", "applied push", "observer.f_e_world", "NESO estimate",
           "f_{} [N]")
    pads = {s: columns(t, f"plant.pad_force_{s}", 3) for s in ("l", "r")}
    margin = {s: columns(t, f"plant.cone_margin_{s}", 1) for s in ("l", "r")}
    if all(v is not None for v in pads.values()) and all(v is not None for v in margin.values()):
        def pad(s):
            def draw(ax):
                f = pads[s]
                ax.plot(time, np.linalg.norm(f, axis=1), lw=1, label="|F| on the box")
                ax.plot(time, margin[s][:, 0], lw=1, label="cone margin mu N - |F_t|")
                ax.axhline(0, color="r", lw=0.8)
                ax.set_ylabel(f"{'left' if s == 'l' else 'right'} pad [N]")
                ax.legend(loc="best", fontsize=7)
            return draw
        figure("contact_forces", "Pad contact forces and friction-cone margin",
               [pad("l"), pad("r")])
    else:
        missing.append("contact_forces")
    fts = {s: columns(t, f"plant.ft_{s}", 6) for s in ("l", "r")}
    if all(v is not None for v in fts.values()):
        def ft(s):
            def draw(ax):
                for k in range(3):
                    ax.plot(time, fts[s][:, k], lw=1, label=f"F_{'xyz'[k]}")
                ax.set_ylabel(f"{'left' if s == 'l' else 'right'} F/T [N]")
                ax.legend(loc="best", fontsize=7, ncol=3)
            return draw
        figure("ft_sensors", "F/T sensors, each in its frame (z into the box, y up)",
               [ft("l"), ft("r")])
    else:
        missing.append("ft_sensors")
    slips = [columns(t, f"plant.slip_{s}", 1) for s in ("l", "r")]
    if all(v is not None for v in slips):
        def slip(ax):
            ax.plot(time, slips[0][:, 0], label="left")
            ax.plot(time, slips[1][:, 0], label="right")
            ax.set_ylabel("slip [mm]")
            ax.legend(fontsize=7)
        figure("slip", "Slip of the box relative to each pad", [slip], held_view=True)
    else:
        missing.append("slip")
    timing_path = run / "timing.json"
    timing = read_json(timing_path).get("components") if timing_path.exists() else None
    if timing:
        fig, axes = plt.subplots(len(timing), 1, figsize=(8, 1.8 * len(timing)), squeeze=False)
        for ax, (name, tm) in zip(axes[:, 0], timing.items(), strict=True):
            us = np.asarray(tm["step_us"])
            us = us[us > 0]
            if us.size:  # bins of equal width on the log axis
                ax.hist(us, bins=np.geomspace(us.min(), max(us.max(), us.min() * 1.01), 61),
                        color="C0")
            ax.axvline(tm["budget_us"], color="r", lw=1)
            ax.set_xscale("log")
            ax.set_ylabel(f"{name}\n[steps]", fontsize=8)
        axes[-1, 0].set_xlabel("step wall time [us] (red: the period's budget)")
        fig.tight_layout()
        path = run / "timing.png"
        fig.savefig(path, dpi=90)
        plt.close(fig)
        written.append(path)
        alt["timing"] = "Histograms of each component's step wall time against its budget"
    index = run / "index.html"
    index.write_text(_index_html(run, summary, written, missing, alt))
    return written + [index]


def _held_view(ax, drop: float) -> None:
    """Limit the axes to the held phase (the values until the drop, 0.3 s of time after it)
    and show the whole run in an inset, so a fall of metres does not flatten the
    millimetres before it."""
    lines = ax.get_lines()
    data = [(ln.get_xdata(), ln.get_ydata()) for ln in lines if len(ln.get_xdata()) > 1]
    if not data:
        return
    t_end = drop + 0.3
    ys = np.concatenate([np.asarray(y)[np.asarray(x) <= drop] for x, y in data])
    ys = ys[np.isfinite(ys)]
    if ys.size:
        lo, hi = float(ys.min()), float(ys.max())
        pad = 0.1 * (hi - lo) or 1e-3
        ax.set_ylim(lo - pad, hi + pad)
    ax.set_xlim(0.0, t_end)
    inset = ax.inset_axes([0.70, 0.55, 0.28, 0.4])
    for (x, y), ln in zip(data, lines, strict=False):
        inset.plot(x, y, lw=0.8, color=ln.get_color())
    inset.axvline(drop, color="r", ls=":", lw=0.8)
    inset.tick_params(labelsize=6)
    inset.set_title("whole run", fontsize=6)


def _fmt(v) -> str:
    """A summary value as a reader wants it: rounded to what it means, strings bare."""
    if isinstance(v, bool) or v is None:
        return html.escape(str(v).lower() if isinstance(v, bool) else "-")
    if isinstance(v, float):
        return f"{v:.4g}"
    if isinstance(v, str):
        return html.escape(v)
    return html.escape(json.dumps(v))


def _realtime_html(realtime: dict | None) -> str:
    """The paced run's figures (``--realtime``) as a table, each named and explained."""
    if not realtime:
        return ""
    rows = []
    for k, v in realtime.items():
        name, what = REALTIME.get(k, (k, ""))
        if isinstance(v, dict):  # lateness_us: p50, p99, max
            v = ", ".join(f"{q} {_fmt(x)}" for q, x in v.items())
        rows.append(f"<tr><td>{html.escape(name)}</td><td>{_fmt(v)}</td>"
                    f"<td>{html.escape(what)} <code>{html.escape(k)}</code></td></tr>")
    return ("<h2>Real time (--realtime)</h2><table border=1 cellpadding=3><tr><th>figure</th>"
            "<th>value</th><th>what it is (summary.json realtime key)</th></tr>"
            + "".join(rows) + "</table>")


def _index_html(run: Path, summary: dict, written, missing, alt) -> str:
    status = summary.get("status", "completed")
    verdict = ("box held" if summary.get("held") else
               f"box dropped at {summary['dropped_at']:.3f} s") if summary else "no summary"
    head = f"<p><b>Status: {html.escape(status)}</b>"
    if summary.get("error"):
        head += f": {html.escape(summary['error'])}"
    if summary:
        head += f" &mdash; {html.escape(verdict)}"
        if summary.get("time_reached_s") is not None:
            head += f", simulated to {summary['time_reached_s']:.3f} s"
    head += "</p>"
    files = [f for f in ("config.toml", "summary.json", "signals.parquet", "signals.arrows",
                         "signals.csv", "signals.mat", "events.json", "timing.json", "fmu.log")
             if (run / f).exists()]
    links = " &middot; ".join(f'<a href="{f}">{f}</a>' for f in files)
    rows = "".join(f"<tr><td>{html.escape(name_of(k)[0])}</td><td>{_fmt(v)}</td>"
                   f"<td>{html.escape(name_of(k)[1])} <code>{html.escape(k)}</code></td></tr>"
                   for k, v in summary.items() if k not in ("components", "realtime"))
    legend = "".join(f"<li><b>{html.escape(h)}</b>: {html.escape(w)}</li>" for h, w in TIMING)
    paced = _realtime_html(summary.get("realtime"))
    comp_rows = "".join(
        f"<tr><td>{html.escape(n)}</td><td>{c['calls']}</td><td>{c['period_s'] * 1e3:g}</td>"
        f"<td>{_fmt(c['step_us_median'])}</td><td>{_fmt(c['step_us_p99'])}</td>"
        f"<td>{c['deadline_misses']}</td></tr>"
        for n, c in summary.get("components", {}).items())
    imgs = "".join(f'<h3>{p.stem}</h3><img src="{p.name}" '
                   f'alt="{html.escape(alt.get(p.stem, p.stem))}" style="max-width:100%">'
                   for p in written)
    miss = (f"<p>Not plotted (signals not recorded): {', '.join(missing)}</p>"
            if missing else "")
    if (run / "replay.gif").exists():  # written by duet replay / duet run --replay
        imgs = ('<h3>the run in motion</h3><img src="replay.gif" alt="Animation of the run: '
                'the arms, the pads, the box, the reference path and the force arrows" '
                'style="max-width:100%"><p>In 3D: <a href="replay.rrd">replay.rrd</a> '
                '(rerun replay.rrd)</p>' + imgs)
    return (f"<!doctype html><html lang='en'><head><meta charset='utf-8'><title>Duet run "
            f"{html.escape(run.name)}</title></head><body><h1>Duet run: "
            f"{html.escape(str(run))}</h1>{head}<p>Files: {links}</p>"
            f"<h2>Summary</h2><table border=1 cellpadding=3><tr><th>figure</th><th>value"
            f"</th><th>what it is (summary.json key)</th></tr>{rows}</table>"
            "<h2>Components</h2><table border=1 cellpadding=3><tr><th>component</th>"
            "<th>calls</th><th>period [ms]</th><th>median step [us]</th><th>p99 step [us]</th>"
            f"<th>deadline misses</th></tr>{comp_rows}</table><ul>{legend}</ul>{paced}{miss}{imgs}"
            "</body></html>")
