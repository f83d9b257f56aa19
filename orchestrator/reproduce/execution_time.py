"""The transport paper's timing question as an outcome: what the MPC's computation time does
to the box.

The paper reports the average computation time of one control loop, 0.0764 s (experiment
A) and 0.0771 s (B) for the split MPC + contact QP against 0.857 s and 0.901 s for the EMPC
(one QP of the contact forces), and calls that the advantage of its approach. Here the
simulated controller is given that time: the output of a step released at t appears at
t + e (rounded up to the base tick), and releases that fall while a step still computes are
skipped (policy ``skip``, as a ROS node that drops messages while busy). For MPC + NESO + AC
the model is the Gauss-Seidel group's (``[simulation.order_timing]``: the MPC and the QP
computed together, as the paper's 76.4 ms is), for EMPC + NESO + AC the EMPC's own
(``[components.empc.timing]``). Everything in the table and the note is read from the runs'
rows.
"""

from __future__ import annotations

from ..config import toml_value
from .tables import short_outcome as _outcome
from .transport import Job

EXEC_MODES = ("mpc_neso_ac", "empc_neso_ac")
MODE_NAMES = {"mpc_neso_ac": "MPC + NESO + AC", "empc_neso_ac": "EMPC + NESO + AC"}
#: the paper's average computation time per control loop (s): experiment -> mode -> time
PAPER = {"A": {"mpc_neso_ac": 0.0764, "empc_neso_ac": 0.857},
         "B": {"mpc_neso_ac": 0.0771, "empc_neso_ac": 0.901}}
GRID = (0.05, 0.1, 0.11, 0.13, 0.15, 0.2, 0.3, 0.5, 1.0)  # s, beside the paper's and 0
#: the explanation's test (experiment A, MPC + NESO + AC): the same delays as a pure latency
#: of the MPC and the QP (results keep coming every 100 ms, several in flight), against
#: the execution time under skip (a delay beyond the period also halves the updates)
LATENCIES = (0.11, 0.13, 0.15, 0.2, 0.25, 0.3)
MEASURED = "measured"  # Duet's own wall time of each call (this machine)
#: where each mode's model goes, and the unit summary.json's execution_timing names it by
PREFIX = {"mpc_neso_ac": "simulation.order_timing", "empc_neso_ac": "components.empc.timing"}
UNIT = {"mpc_neso_ac": "mpc+contact_qp", "empc_neso_ac": "empc"}


def times(experiment: str) -> list:
    """The execution times of one experiment's runs: 0 (the main run), the grid, both
    papers' figures for that experiment, and Duet's measured time."""
    grid = sorted({0.0, *GRID, *PAPER[experiment].values()})
    return [*grid, MEASURED]


def overrides(mode: str, execution) -> tuple[str, ...]:
    """The run configuration's fields for one execution time under policy skip."""
    p = PREFIX[mode]
    return (f"{p}.execution={toml_value(execution)}", f'{p}.overrun="skip"')


def execution_jobs() -> list[Job]:
    """Experiments A and B in both modes over :func:`times` (group ``execution``, value =
    the time, -1 for measured; the 0 s rows are the main runs). The full reproduction's."""
    out = []
    for exp in PAPER:
        for mode in EXEC_MODES:
            for e in times(exp):
                if e == 0.0:
                    continue  # the main run of that experiment and mode
                value = -1.0 if e == MEASURED else float(e)
                label = "measured" if e == MEASURED else f"{1e3 * e:g} ms"
                out.append(Job(exp, mode, "execution", label, value, overrides(mode, e)))
    for lat in LATENCIES:
        out.append(Job("A", "mpc_neso_ac", "latency", f"latency {1e3 * lat:g} ms", lat,
                       (f"components.mpc.latency={lat}", f"components.contact_qp.latency={lat}")))
    return out


def _row(rows, exp, mode, value):
    if value == 0.0:
        return next((r for r in rows if r["group"] == "main" and r["experiment"] == exp
                     and r["mode"] == mode), None)
    return next((r for r in rows if r["group"] == "execution" and r["experiment"] == exp
                 and r["mode"] == mode and r["value"] == value), None)


def _values(rows, exp, mode) -> list[float]:
    found = {r["value"] for r in rows if r["group"] == "execution" and r["experiment"] == exp
             and r["mode"] == mode}
    return [0.0, *sorted(v for v in found if v >= 0), *([-1.0] if -1.0 in found else [])]


def _timing(r, mode) -> dict:
    """The execution-time figures of the component that carries the model."""
    t = r.get("execution_timing") or {}
    return t.get(UNIT[mode]) or {}


def _f(v, fmt="{:.1f}"):
    return "-" if v is None else fmt.format(v)


def _label(r, value) -> str:
    if value == -1.0:
        lat = (_timing(r, r["mode"]).get("latency_ms") or {}) if r else {}
        return f"measured (p50 {_f(lat.get('p50'), '{:.1f}')} ms)"
    return f"{1e3 * value:g} ms"


def execution_table(rows: list[dict]):
    """Per experiment, mode and execution time: outcome, slip, tracking, overruns."""
    header = ["experiment", "mode", "execution time", "outcome", "max slip [mm]",
              "rms tracking [mm]", "overruns", "skipped releases", "latency p50 / max [ms]"]
    body = []
    for exp in PAPER:
        for mode in EXEC_MODES:
            for v in _values(rows, exp, mode):
                r = _row(rows, exp, mode, v)
                if r is None:
                    continue
                ok = r.get("status") == "completed"
                t = _timing(r, mode) if ok else {}
                lat = t.get("latency_ms") or {}
                paper = next((" (paper)" if m == mode else f" (paper's {MODE_NAMES[m]})"
                              for m, t in PAPER[exp].items() if t == v), "")
                body.append([exp, MODE_NAMES[mode], _label(r, v) + paper, _outcome(r),
                             _f(r.get("max_slip_mm") if ok else None),
                             _f(r.get("rms_tracking_error_mm") if ok else None),
                             str(t.get("overruns", 0 if v == 0.0 else "-")),
                             str(t.get("skipped", 0 if v == 0.0 else "-")),
                             f"{_f(lat.get('p50'))} / {_f(lat.get('max'))}" if lat else "-"])
    return header, body


def first_drop(rows, exp, mode) -> float | None:
    """The smallest execution time of the grid at which the box is not held (None: held at
    every time run)."""
    for v in (x for x in _values(rows, exp, mode) if x >= 0):
        r = _row(rows, exp, mode, v)
        if r is not None and r.get("status") == "completed" and not r["held"]:
            return v
    return None


def _latency_row(rows, value):
    return next((r for r in rows if r["group"] == "latency" and r["value"] == value), None)


def _slip(r) -> str:
    if r is None or r.get("status") != "completed":
        return "-"
    if r["held"]:
        return f"held, {r['max_slip_mm']:.1f} mm"
    return f"dropped at {r['dropped_at']:.2f} s"


def latency_note(rows: list[dict]) -> str:
    """The explanation's test: each delay as an execution time under skip and as a pure
    latency (experiment A, MPC + NESO + AC), read from the rows."""
    pairs = [(v, _row(rows, "A", "mpc_neso_ac", v), _latency_row(rows, v)) for v in LATENCIES]
    pairs = [(v, e, lat) for v, e, lat in pairs if lat is not None]
    if not pairs:
        return ""
    told = "; ".join(f"{1e3 * v:g} ms: {_slip(e)} under skip, {_slip(lat)} as a latency"
                     for v, e, lat in pairs)
    return ("The test of the explanation, experiment A with MPC + NESO + AC: the same delay "
            "as an execution time under skip (beyond the 100 ms period every other release "
            "is skipped, so the answers also come half as often) and as a pure latency of "
            "the MPC and the QP (an answer every 100 ms, several in flight): " + told + ".")


def execution_note(rows: list[dict]) -> str:
    """Where each controller stops holding the box, beside the paper's claim."""
    parts = ["The paper measures 76.4 ms (A) and 77.1 ms (B) per control loop for the split "
             "MPC + contact QP against 857 ms and 901 ms for the EMPC, and calls that the "
             "advantage of its approach; its MPC ran on another computer in MATLAB, "
             "connected by ROS. Here each controller's output appears that long after its "
             "release and releases during a computation are skipped."]
    for exp in PAPER:
        for mode in EXEC_MODES:
            vals = [v for v in _values(rows, exp, mode) if v >= 0 and
                    (_row(rows, exp, mode, v) or {}).get("status") == "completed"]
            if len(vals) < 2:
                continue
            d = first_drop(rows, exp, mode)
            paper = PAPER[exp][mode]
            pr = _row(rows, exp, mode, paper)
            at_paper = f"; at the paper's {1e3 * paper:g} ms it {_outcome(pr)}" if pr else ""
            if d is None:
                parts.append(f"{exp}, {MODE_NAMES[mode]}: held at every time up to "
                             f"{1e3 * max(vals):g} ms{at_paper}.")
            else:
                below = max((v for v in vals if v < d), default=0.0)
                parts.append(f"{exp}, {MODE_NAMES[mode]}: held up to {1e3 * below:g} ms, "
                             f"not at {1e3 * d:g} ms{at_paper}.")
    later = latency_note(rows)
    return " ".join(parts + ([later] if later else []))


def execution_figure(rows: list[dict], path):
    """Per experiment: each controller's max slip over its execution time (dropped: a
    cross at 20 mm), the paper's times as dotted lines."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8), sharey=True)
    for ax, exp in zip(axes, PAPER, strict=True):
        for k, mode in enumerate(EXEC_MODES):
            pts = [(v, _row(rows, exp, mode, v)) for v in _values(rows, exp, mode) if v >= 0]
            pts = [(v, r) for v, r in pts if r is not None and r.get("status") == "completed"]
            held = [(1e3 * v, r["max_slip_mm"]) for v, r in pts if r["held"]]
            drop = [(1e3 * v, 20.0) for v, r in pts if not r["held"]]
            c = f"C{k}"
            ax.plot([x for x, _ in held], [y for _, y in held], "o-", color=c, ms=5,
                    label=f"{MODE_NAMES[mode]} held")
            ax.plot([x for x, _ in drop], [y for _, y in drop], "x", color=c, ms=9, mew=2,
                    label=f"{MODE_NAMES[mode]} dropped" if drop else None)
            ax.axvline(1e3 * PAPER[exp][mode], color=c, ls=":", lw=1)
        ax.set_xscale("symlog", linthresh=50.0)
        ax.set_xlabel("execution time of one control step [ms] (dotted: the paper's)")
        ax.set_ylabel("max slip [mm] (x: dropped)")
        ax.set_title(f"Experiment {exp}, policy skip", fontsize=9)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="upper left")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path
