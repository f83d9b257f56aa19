"""Figures of the reproduction: the transport paper's Fig. 6 and Fig. 8 (estimated vs true
disturbance, position error, each F/T sensor in its frame, disturbances shaded), the slip of
every mode, and the estimation paper's CoG estimates, noise and model-error curves."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..plots import columns, read_signals, shade_events  # noqa: E402
from .estimation import to_paper  # noqa: E402
from .transport import true_disturbance  # noqa: E402

XYZ = "xyz"


def _save(fig, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def _drop_line(axes, dropped_at):
    if dropped_at is not None:
        for ax in axes:
            ax.axvline(dropped_at, color="r", lw=1.0, ls=":")


def paper_figure(run_dir: Path, row: dict, title: str, path: Path) -> Path:
    """Fig. 6 / Fig. 8 of the transport paper for one run: (a) NESO estimate against the
    true disturbance, (b) position error, (c)-(d) the left and right F/T force in each
    sensor's frame; pushes shaded, weights as lines, the drop (if any) dotted red."""
    t = read_signals(run_dir)
    time = t["time"]
    fig, axes = plt.subplots(4, 1, figsize=(8, 9), sharex=True)
    events = row.get("events", [])
    for ax in axes:
        shade_events(ax, events)
        ax.grid(alpha=0.3)
    est = columns(t, "observer.f_e_world", 3)
    true = true_disturbance(t)
    for k in range(3):
        axes[0].plot(time, true[:, k], "--", color=f"C{k}", lw=1, label=f"true f_{XYZ[k]}")
        if est is not None:
            axes[0].plot(time, est[:, k], color=f"C{k}", lw=1.2, label=f"NESO f_{XYZ[k]}")
    axes[0].set_ylabel("(a) disturbance [N]")
    axes[0].legend(fontsize=7, ncol=3, loc="best")
    err = (columns(t, "plant.box_pos", 3) - columns(t, "reference.p_ref", 3)) * 1e3
    for k in range(3):
        axes[1].plot(time, err[:, k], color=f"C{k}", lw=1, label=f"e_{XYZ[k]}")
    axes[1].set_ylabel("(b) position error [mm]")
    axes[1].set_ylim(-100, 100)
    axes[1].legend(fontsize=7, ncol=3, loc="best")
    for ax, s, side in ((axes[2], "l", "left"), (axes[3], "r", "right")):
        ft = columns(t, f"plant.ft_{s}", 6)
        for k in range(3):
            ax.plot(time, ft[:, k], color=f"C{k}", lw=1, label=f"F_{XYZ[k]}")
        ax.set_ylabel(f"({'c' if s == 'l' else 'd'}) {side} F/T [N]")
        ax.legend(fontsize=7, ncol=3, loc="best")
    _drop_line(axes, row.get("dropped_at"))
    axes[-1].set_xlabel("time [s]")
    fig.suptitle(title, fontsize=10)
    return _save(fig, path)


def slip_figure(out: Path, rows: list[dict], experiment: str, path: Path) -> Path:
    """Slip of the box on the pads (the larger of the two) in every mode of one experiment;
    the box counts as dropped at 20 mm."""
    fig, ax = plt.subplots(figsize=(8, 3.4))
    events = []
    for i, row in enumerate(r for r in rows if r["experiment"] == experiment
                            and r["group"] == "main" and r["status"] == "completed"):
        t = read_signals(out / "runs" / row["name"])
        slip = np.maximum(columns(t, "plant.slip_l", 1)[:, 0], columns(t, "plant.slip_r", 1)[:, 0])
        label = row["mode"] + (f" ({row['label']})" if row["label"] else "")
        # modes that coincide (the EMPC and the MPC + QP pair hold the box alike) stay
        # visible: each its own dash pattern and width
        style = ("-", "--", ":", "-.")[i % 4]
        ax.plot(t["time"], slip, lw=2.4 - 0.35 * (i % 4), ls=style, color=f"C{i}",
                label=label)
        events = row.get("events", events)
    shade_events(ax, events)
    ax.axhline(20.0, color="k", ls="--", lw=0.8)
    ax.set_yscale("symlog", linthresh=1.0)
    ax.set_ylim(0, 100)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("slip [mm]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="upper left")
    ax.set_title(f"Experiment {experiment}: slip of the box on the pads (dropped at 20 mm)",
                 fontsize=10)
    return _save(fig, path)


PAPER_AXIS_LABELS = ("paper x (Duet -z, down)", "paper y (Duet -x, back)",
                     "paper z (Duet y, lateral)")


def cog_figure(case, path: Path) -> Path:
    """The estimation paper's Figs. 10-17 as errors: each estimate of the CoG minus DART's
    truth, per component on the paper's axes, over time (mm)."""
    fig, axes = plt.subplots(3, 1, figsize=(8, 6), sharex=True)
    err = {key: to_paper(est - case.truth) * 1e3 for key, est in case.cog.items()}
    for k, ax in enumerate(axes):
        for i, (key, e) in enumerate(err.items()):
            ax.plot(case.times, e[:, k], lw=1, color=f"C{i}", label=f"by {key}")
        ax.set_ylabel(f"{PAPER_AXIS_LABELS[k]}\nerror [mm]", fontsize=8)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7, ncol=4)
    axes[-1].set_xlabel("time [s]")
    fig.suptitle(f"Centre of gravity estimated from the F/T sensors: {case.name}", fontsize=10)
    return _save(fig, path)


def window_figure(table: dict, path: Path) -> Path:
    """CoG error on the paper's z (max, RMS) against the averaging window at the headline
    noise, with the square-root law from one sample and the paper's figures."""
    fig, ax = plt.subplots(figsize=(6.5, 3.6))
    cases = list(dict.fromkeys(c for c, _ in table))
    for i, c in enumerate(cases):
        rows = sorted((e["n"], e) for cc, w in table for e in [table[(cc, w)]] if cc == c)
        n = np.array([r[0] for r in rows], float)
        ax.plot(n / 100, [r[1]["z_max"] for r in rows], "o-", color=f"C{i}",
                label=f"{c}, max")
        ax.plot(n / 100, [r[1]["z_rms"] for r in rows], "s:", color=f"C{i}", lw=1,
                label=f"{c}, RMS")
        ax.plot(n / 100, rows[0][1]["z_rms"] / np.sqrt(n), "-", color=f"C{i}", lw=0.6,
                alpha=0.5)
    ax.axhline(0.2, color="k", ls="--", lw=1, label="paper: 0.2 mm (single contact)")
    ax.axhline(0.3, color="grey", ls="--", lw=1, label="paper: 0.3 mm (two-point)")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("averaging window [s] (0.01 s: one sample of 100 Hz); thin: RMS / sqrt(n)")
    ax.set_ylabel("CoG error on paper z, worst estimate [mm]")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=6, ncol=2)
    return _save(fig, path)


def noise_figure(table: dict, path: Path, window: float = 1.0) -> Path:
    """CoG error on the paper's z and on the worst axis against the force-sensor noise, each
    estimate the mean over ``window`` s."""
    fig, ax = plt.subplots(figsize=(6.5, 3.6))
    cases = list(dict.fromkeys(c for c, _ in table))
    for i, c in enumerate(cases):
        levels = sorted(s for cc, s in table if cc == c)
        ax.plot(levels, [table[(c, s)]["z_max"] for s in levels], "o-", color=f"C{i}",
                label=f"{c}, paper z, max")
        ax.plot(levels, [table[(c, s)]["max"] for s in levels], "s--", color=f"C{i}",
                label=f"{c}, worst axis, max")
    ax.axhline(0.2, color="k", ls=":", lw=1, label="paper: 0.2 mm on z (single contact)")
    ax.set_xscale("symlog", linthresh=0.01)
    ax.set_xlim(left=0.0)
    ax.set_yscale("log")
    ax.set_xlabel(f"force noise std [N] (torque noise: 0.05 m x this), {window:g} s window")
    ax.set_ylabel("CoG error, worst estimate [mm]")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7)
    return _save(fig, path)


def model_error_figure(table: dict, path: Path) -> Path:
    """CoG error against u for controller models that differ from the plant."""
    fig, ax = plt.subplots(figsize=(6.5, 3.6))
    variants = list(dict.fromkeys(v for v, _ in table))
    for i, v in enumerate(variants):
        us = sorted(u for vv, u in table if vv == v)
        ax.plot(us, [table[(v, u)] for u in us], "o-", color=f"C{i}", label=v)
    ax.set_yscale("log")
    ax.set_xlabel("u, contact distance from the flexion axis [m]")
    ax.set_ylabel("CoG error, norm, worst estimate [mm]")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7)
    ax.set_title("Single contact, no noise: controller model vs plant", fontsize=10)
    return _save(fig, path)
