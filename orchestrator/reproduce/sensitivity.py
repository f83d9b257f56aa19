"""The outcome of MPC + AC and MPC + NESO + AC over the contact QP's design rate r (the
reserve R = r (lag + Ts)), in experiments A and B: a table and a figure, each cell marked
against the paper's outcome. Everything is computed from the runs' rows (the ``rate``
job group of :mod:`.transport` and the main runs at the default r)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from controller.contact_qp import ContactQPParams  # noqa: E402

from .tables import PAPER_OUTCOME, _lookup, phase  # noqa: E402
from .transport import DEFAULTS, RATE_MODES, RATES  # noqa: E402

# The paper's outcome (tables.PAPER_OUTCOME) as the phase tables.phase gives a run's drop
PAPER_PHASE = {"held": "held", "falls at the z push": "during the z push",
               "falls at the third weight": "after the third weight"}
MODE_NAMES = {"mpc_ac": "MPC + AC", "mpc_neso_ac": "MPC + NESO + AC"}


def reserve_n(rate: float) -> float:
    """The contact QP's reserve R = r (lag + Ts) at design rate r (controller.contact_qp)."""
    return ContactQPParams(disturbance_rate=rate).reserve


def as_paper(row: dict | None, experiment: str, mode: str) -> bool | None:
    """Whether a run's outcome is the paper's (held, or dropped in the paper's phase);
    None without a completed run."""
    if row is None or row.get("status") != "completed":
        return None
    want = PAPER_PHASE[PAPER_OUTCOME[(experiment, mode)]]
    return phase(row["dropped_at"], row["events"]).startswith(want)


def _cell(row, experiment, mode) -> str:
    if row is None:
        return "-"
    if row.get("status") != "completed":
        return "failed"
    text = (f"held ({row['max_slip_mm']:.1f} mm slip)" if row["held"] else
            f"dropped at {row['dropped_at']:.2f} s, {phase(row['dropped_at'], row['events'])}")
    return text + (" (= paper)" if as_paper(row, experiment, mode) else " (not the paper's)")


def rate_rows(rows: list[dict]) -> dict:
    """{(experiment, mode, r): row or None} over the design rates swept."""
    return {(e, m, r): _lookup(rows, e, m, "rate", r)
            for e in ("A", "B") for m in RATE_MODES for r in RATES}


def rate_table(rows: list[dict]):
    """r, R, then each experiment and mode's outcome (marked against the paper); the last
    row the paper's outcomes."""
    header = ["r [N/s]", "reserve R [N]"] + [f"{e}: {MODE_NAMES[m]}" for e in ("A", "B")
                                             for m in RATE_MODES]
    got = rate_rows(rows)
    body = []
    for r in RATES:
        mark = " (default)" if r == DEFAULTS["rate"] else ""
        body.append([f"{r:g}{mark}", f"{reserve_n(r):.2f}"]
                    + [_cell(got[(e, m, r)], e, m) for e in ("A", "B") for m in RATE_MODES])
    body.append(["the paper", "-"] + [PAPER_OUTCOME[(e, m)] for e in ("A", "B")
                                      for m in RATE_MODES])
    return header, body


def rate_range_text(rows: list[dict]) -> str:
    """For each experiment and mode, the design rates at which the outcome is the paper's."""
    got = rate_rows(rows)
    parts = []
    for e in ("A", "B"):
        for m in RATE_MODES:
            ok = [r for r in RATES if as_paper(got[(e, m, r)], e, m)]
            run = [r for r in RATES if got[(e, m, r)] is not None]
            parts.append(f"{e}, {MODE_NAMES[m]}: the paper's outcome at r = "
                         f"{', '.join(f'{r:g}' for r in ok) or 'none'} of "
                         f"{', '.join(f'{r:g}' for r in run)} N/s")
    return "; ".join(parts) + "."


def rate_figure(rows: list[dict], path: Path) -> Path:
    """Per experiment: the drop time of each mode over r (held: at the run's end, hollow),
    the disturbances as horizontal bands and lines, the paper's outcome named."""
    got = rate_rows(rows)
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8), sharex=True)
    for ax, e in zip(axes, ("A", "B"), strict=True):
        events, stop = [], None
        for k, m in enumerate(RATE_MODES):
            pts = [(r, got[(e, m, r)]) for r in RATES
                   if got[(e, m, r)] is not None and got[(e, m, r)].get("status") == "completed"]
            for _, row in pts:
                events, stop = row["events"], row["stop_time"]
            drop = [(r, row["dropped_at"]) for r, row in pts if not row["held"]]
            held = [(r, row["stop_time"]) for r, row in pts if row["held"]]
            c, mk = f"C{k}", "os"[k]
            paper = PAPER_OUTCOME[(e, m)]
            label = f"{MODE_NAMES[m]} (paper: {paper})"
            ax.plot([r for r, _ in drop], [t for _, t in drop], mk, color=c, ms=7, label=label)
            ax.plot([r for r, _ in held], [t + 0.4 * k for _, t in held], mk, color=c, ms=7,
                    mfc="none", label=f"{MODE_NAMES[m]} held" if held else None)
        for ev in events:
            if ev.get("type") == "force":
                ax.axhspan(ev["start"], ev["start"] + ev["duration"], color="0.9", zorder=0)
            elif ev.get("type") == "mass":
                ax.axhline(ev["start"], color="0.7", lw=0.8, zorder=0)
        ax.axvline(DEFAULTS["rate"], color="k", ls=":", lw=0.8)
        if stop is not None:
            ax.axhline(stop, color="k", lw=0.6)
            ax.set_ylim(0, stop + 1.2)
        ax.set_xlabel("design rate r of the reserve R = r (lag + Ts) [N/s]")
        ax.set_ylabel("drop time [s] (hollow: held to the end)")
        kind = "pushes shaded" if e == "A" else "weights as grey lines"
        ax.set_title(f"Experiment {e} ({kind}; dotted: the default r)", fontsize=9)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="lower right")
    return _save(fig, path)


def _save(fig, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def rate_note(rows: list[dict]) -> str:
    """What the table varies and why it matters (the figures come from the rows)."""
    p = ContactQPParams()
    return (f"The contact QP keeps a friction reserve R = r (lag + Ts) on every pad (the "
            f"rule above), with r a design value ({p.disturbance_rate:g} N/s by default), "
            "not a measurement. Each run is a main run with r alone changed "
            "(components.contact_qp.parameters.disturbance_rate); the other columns' "
            "figures are the main runs' at the default r. MPC + AC has no estimate of the "
            "load: its grip follows the load only through its position feedback, so it holds "
            "what R covers and where it falls moves with r. MPC + NESO + AC raises the grip "
            "with the estimate, so R has to cover only what grows while the NESO lags. "
            + rate_range_text(rows))
