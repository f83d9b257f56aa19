"""The report's tables, built from the rows of the runs (and the estimation results) as
(header, rows) pairs of strings, and the qualitative outcomes CI checks."""

from __future__ import annotations

import numpy as np

from . import estimation
from .transport import DEFAULTS, F_LOWER, FAULTS, MARGINS, MODES, NESO_SCALES, PUSHES, TRACKING

PAPER_OUTCOME = {
    ("A", "ac"): "not held", ("B", "ac"): "not held",
    ("A", "mpc_ac"): "falls at the z push", ("B", "mpc_ac"): "falls at the third weight",
    ("A", "mpc_neso_ac"): "held", ("B", "mpc_neso_ac"): "held",
    ("A", "empc_neso_ac"): "(timing baseline)", ("B", "empc_neso_ac"): "(timing baseline)",
    ("A", "mpc_neso_ac_literal"): "held (the paper's wiring)",
    ("B", "mpc_neso_ac_literal"): "held (the paper's wiring)",
    ("A", "mpc_neso_ac_grip"): "(beyond the paper)",
    ("B", "mpc_neso_ac_grip"): "(beyond the paper)"}
PAPER_LOOP_MS = {"A": (76.4, 857.0), "B": (77.1, 901.0)}  # MPC + QP, EMPC
LIFT_END = 1.0  # s: the box is squeezed and lifted before the transport starts


def short_outcome(r) -> str:
    """A run's row as its outcome: held, dropped at t (and in which part of the scenario),
    failed, or - without a row."""
    if r is None:
        return "-"
    if r.get("status") != "completed":
        return "failed"
    if r["held"]:
        return "held"
    return f"dropped at {r['dropped_at']:.2f} s, {phase(r['dropped_at'], r['events'])}"


def phase(t: float | None, events: list) -> str:
    """Which part of the scenario a drop at ``t`` falls in."""
    if t is None:
        return "held"
    if t < LIFT_END:
        return "while lifting"
    forces = [e for e in events if e.get("type") == "force"]
    masses = sorted((e for e in events if e.get("type") == "mass"), key=lambda e: e["start"])
    for e in forces:
        if e["start"] <= t <= e["start"] + e["duration"] + 0.5:
            axis = "xyz"[int(np.argmax(np.abs(e["direction"])))]
            return f"during the {axis} push"
    if masses:
        done = [e for e in masses if e["start"] <= t]
        if not done:
            return "before the first weight"
        total = sum(e["mass"] for e in done)
        if done[-1]["mass"] < 0:  # a removal (plant_dart.events)
            return (f"after removing {-done[-1]['mass'] * 1e3:.0f} g at "
                    f"{done[-1]['start']:g} s ({total * 1e3:.0f} g left)")
        i = sum(1 for e in done if e["mass"] > 0) - 1
        nth = ("first", "second", "third", "fourth", "fifth", "sixth")[i] if i < 6 \
            else f"{i + 1}th"
        return (f"after the {nth} weight ({done[-1]['mass'] * 1e3:.0f} g, "
                f"{total * 1e3:.0f} g in all)")
    if forces and t < min(e["start"] for e in forces):
        return "before the first push"
    return "between or after the pushes"


def outcome(row: dict) -> str:
    if row.get("status") != "completed":
        return f"failed: {row.get('error', '')[:80]}"
    if row["held"]:
        return "held"
    return f"dropped at {row['dropped_at']:.2f} s, {phase(row['dropped_at'], row['events'])}"


def _f(v, fmt="{:.1f}"):
    return "-" if v is None else fmt.format(v)


def _mode_label(row):
    return row["mode"] + (f" ({row['label']})" if row["group"] == "main" and row["label"]
                          else "")


def _ratio(r):
    e, t = r.get("rms_disturbance_error_n"), r.get("rms_true_disturbance_n")
    return "-" if e is None or not t else f"{e:.2f} ({100 * e / t:.0f} %)"


def outcome_table(rows: list[dict]):
    """Mode x experiment: outcome, max slip, RMS tracking error, smallest friction reserve,
    the observer's error (and its share of the true disturbance's RMS), the paper."""
    header = ["experiment", "mode", "outcome", "max slip [mm]",
              "RMS tracking error from t0 [mm]", "min friction reserve [N]",
              "disturbance estimate error, RMS [N] (of the true RMS)", "the paper"]
    body = []
    for exp in ("A", "B"):
        for r in (r for r in rows if r["group"] == "main" and r["experiment"] == exp):
            body.append([exp, _mode_label(r), outcome(r), _f(r.get("max_slip_mm")),
                         _f(r.get("rms_tracking_error_mm")),
                         _f(r.get("min_friction_reserve_n"), "{:.2f}"), _ratio(r),
                         PAPER_OUTCOME[(exp, r["mode"])]])
    return header, body


def fault_table(rows: list[dict]):
    """Experiment A, proposed controller, with a sensor or component failing."""
    header = ["fault", "run", "outcome", "max slip [mm]", "disturbance estimate error, RMS [N]"]
    body = []
    for label in FAULTS:
        r = next((r for r in rows if r["group"] == "faults" and r["label"] == label), None)
        if r is None:
            continue
        if r.get("status") != "completed":
            body.append([label, "-", outcome(r), "-", "-"])
            continue
        run, what = r.get("run_status", "completed"), outcome(r)
        if run == "failed":
            run += f" at {r.get('time_reached_s', 0):.3f} s: {r.get('run_error', '')}"
            what = "held until then" if r["held"] else what
        body.append([label, run, what, _f(r.get("max_slip_mm")),
                     _f(r.get("rms_disturbance_error_n"), "{:.2f}")])
    return header, body


def tracking_table(rows: list[dict]):
    """Experiment A, proposed controller: RMS tracking error by joint speeds and MPC model."""
    header = ["arms and MPC model", "outcome", "RMS tracking error from t0 [mm]",
              "joint speed commands clipped by the plant"]
    body = []
    for i, label in enumerate(TRACKING):
        r = next((r for r in rows if r["experiment"] == "A" and r["mode"] == "mpc_neso_ac"
                  and ((r["group"] == "main" and not r["label"]) if i == 0 else
                       (r["group"] == "tracking" and r["label"] == label))), None)
        if r is None:
            continue
        body.append([label, outcome(r), _f(r.get("rms_tracking_error_mm")),
                     str(r.get("clipped_commands", "-"))])
    return header, body


def placement_table(rows: list[dict]):
    """Experiment A, proposed controller: tracking and estimate error of each placement of
    the arms ([scene]), the controller's kinematics placed as the plant's."""
    from .transport import PLACEMENTS

    header = ["placement of the arms", "outcome", "RMS tracking error from t0 [mm]",
              "disturbance estimate error, RMS [N]"]
    body = []
    for label in ("default: bases at (0, +-0.40, 0.10) m, no pitch", *PLACEMENTS):
        r = next((r for r in rows if r["experiment"] == "A" and r["mode"] == "mpc_neso_ac"
                  and ((r["group"] == "main" and not r["label"]) if label.startswith(
                      "default") else (r["group"] == "placement" and r["label"] == label))),
                 None)
        if r is not None:
            body.append([label, outcome(r), _f(r.get("rms_tracking_error_mm")),
                         _f(r.get("rms_disturbance_error_n"), "{:.2f}")])
    return header, body


def _lookup(rows, exp, mode, group, value):
    """The row of one parameter value; at the default value, the mode's (first) main run."""
    if value == DEFAULTS[group]:
        group, value = "main", None
    return next((r for r in rows if (r["experiment"], r["mode"], r["group"], r["value"]) ==
                 (exp, mode, group, value)), None)


def _short(row):
    if row is None:
        return "-"
    if row.get("status") != "completed":
        return "failed"
    return "held" if row["held"] else f"dropped {row['dropped_at']:.2f} s"


def push_table(rows: list[dict]):
    """Experiment A with pushes of 1 to 4 N, every mode."""
    header = ["mode"] + [f"{f:g} N" for f in PUSHES]
    return header, [[m] + [_short(_lookup(rows, "A", m, "push", f)) for f in PUSHES]
                    for m in MODES]


def parameter_table(rows: list[dict], mode: str):
    """f_L, mu_qp margin and NESO gains: outcome in both experiments."""
    header = ["parameter", "value", "experiment A", "experiment B"]
    body = []
    for group, name, values, fmt in (
            ("f_lower", "contact QP f_L [N per corner]", F_LOWER, "{:g}"),
            ("margin", "contact QP mu_qp / mu (default: the reserve rule)", MARGINS, "{:g}"),
            ("neso", "NESO gains beta_1..3 / Table I", NESO_SCALES, "x {:g}")):
        for v in values:
            body.append([name, fmt.format(v) + (" (default)" if v == DEFAULTS[group] else ""),
                         _short(_lookup(rows, "A", mode, group, v)),
                         _short(_lookup(rows, "B", mode, group, v))])
    return header, body


def timing_table(rows: list[dict]):
    """Per control loop while the box is held: MPC + contact QP against EMPC, beside the
    paper's figures."""
    header = ["experiment", "loops", "MPC + QP mean / median / p99 / max [ms]",
              "EMPC mean / median / p99 / max [ms]",
              "EMPC / (MPC + QP)", "paper: MPC + QP, EMPC [ms]", "paper's ratio",
              "budget [ms]"]
    body = []
    def loops(exp, mode):
        r = next((r for r in rows if (r["experiment"], r["mode"], r["group"]) ==
                  (exp, mode, "main") and r.get("loop_ms")), None)
        return np.asarray(r["loop_ms"]) if r else None

    for exp in ("A", "B"):
        a, b = loops(exp, "mpc_neso_ac"), loops(exp, "empc_neso_ac")
        pa, pb = PAPER_LOOP_MS[exp]

        def stats(x):
            return "-" if x is None else (f"{x.mean():.2f} / {np.median(x):.2f} / "
                                          f"{np.percentile(x, 99):.2f} / {x.max():.2f}")
        ratio = "-" if a is None or b is None else \
            f"{b.mean() / a.mean():.0f}x (medians {np.median(b) / np.median(a):.0f}x)"
        n = "-" if a is None or b is None else f"{len(a)}, {len(b)}"
        body.append([exp, n, stats(a), stats(b), ratio, f"{pa:g}, {pb:g}", f"{pb / pa:.1f}x",
                     "100"])
    return header, body


def _xyz(v) -> str:
    return " / ".join(f"{x:.3f}" for x in v)


def estimation_table(cases: dict, noise_free: dict):
    """CoG error per case and estimate on the paper's axes: max and RMS with the headline
    sensor noise, the max without noise, and the paper's max."""
    header = ["case", "estimate by",
              f"{estimation.SENSOR} noise: max abs error, paper x / y / z [mm]",
              f"{estimation.SENSOR} noise: RMS, paper x / y / z [mm]",
              "noise-free: max abs error, paper x / y / z [mm]",
              "paper's max, with noise [mm]"]
    body = []
    for name, case in cases.items():
        spec = estimation.MAIN_CASES.get(name)
        paper = estimation.PAPER_MAX_MM[spec[0]["posture"]] if spec else "-"
        free = noise_free[name].errors_mm() if name in noise_free else {}
        for key, e in case.errors_mm().items():
            body.append([name, key, _xyz(e["max"]), _xyz(e["rms"]),
                         _xyz(free[key]["max"]) if key in free else "-", paper])
    return header, body


def contact_table(cases: dict):
    """Estimated contact points against DART's: distance, max and RMS (mm), and the mass."""
    header = ["case", "contact", "max distance [mm]", "RMS distance [mm]",
              "estimated mass, mean +- std [kg] (true 3.8)"]
    body = []
    for name, case in cases.items():
        mass = f"{case.mass.mean():.4f} +- {case.mass.std():.4f}"
        for key, e in case.contact_errors_mm().items():
            body.append([name, key, f"{e['max']:.3f}", f"{e['rms']:.3f}", mass])
    return header, body


def _paper_mm(name: str) -> float:
    """The paper's max error (mm, on its z) for a case of ``estimation.MAIN_CASES``."""
    return 0.2 if estimation.MAIN_CASES[name][0]["posture"] == 1 else 0.3


def window_table(windows: dict, cases: dict, noise_free: dict):
    """Per main case and averaging window at the headline noise: the worst estimate's CoG
    error on the paper's z and worst axis (max / RMS, mm), the square-root law's RMS from
    the main table's one-sample estimates (``cases``), the noise-free max and the paper's."""
    header = ["case", "window [s] (samples at 100 Hz)", "estimates",
              f"{estimation.SENSOR} noise: paper z, max / RMS [mm]",
              "worst axis, max / RMS [mm]",
              "paper z RMS by 1/sqrt(n) from the main table's one-sample RMS [mm]",
              "noise-free (one sample): paper z max [mm]", "paper's max, with noise [mm]"]
    body = []
    for (name, w), e in windows.items():
        one = estimation.worst_errors(cases[name]) if name in cases else None
        law = f"{one['z_rms'] / e['n'] ** 0.5:.3f}" if one else "-"
        free = (f"{estimation.worst_errors(noise_free[name])['z_max']:.4f}"
                if name in noise_free else "-")
        body.append([name, f"{w:g} ({e['n']})", str(e["estimates"]),
                     f"{e['z_max']:.3f} / {e['z_rms']:.3f}", f"{e['max']:.3f} / {e['rms']:.3f}",
                     law, free, estimation.PAPER_MAX_MM[
                         estimation.MAIN_CASES[name][0]["posture"]]])
    return header, body


def _span(values, unit: str) -> str:
    """'a-b unit' over values (or 'a unit' for one), three significant figures."""
    lo, hi = min(values), max(values)
    return f"{lo:.3g} {unit}" if f"{lo:.3g}" == f"{hi:.3g}" else f"{lo:.3g}-{hi:.3g} {unit}"


def window_verdicts(windows: dict) -> dict:
    """Per case of the window sweep: whether a window of the sweep reaches the paper's figure
    on z (``reached_s``: the shortest that does, else None) and, if none does, the hold the
    square-root law gives from the longest window (``need_samples``, ``need_s``), and whether
    it is within ``estimation.PRACTICAL_HOLD_S`` (``practical``)."""
    e = estimation
    rate = 1.0 / e.SAMPLE
    longest = max(w for _, w in windows)
    out = {}
    for name in dict.fromkeys(c for c, _ in windows):
        target = _paper_mm(name)
        rows = sorted((w, v) for (c, w), v in windows.items() if c == name)
        reached = [w for w, v in rows if v["z_max"] <= target]
        if reached:
            out[name] = {"target": target, "reached_s": reached[0], "practical": True}
            continue
        r = windows.get((name, longest))
        if r is None:
            continue
        need = e.sqrt_law_samples(r["z_max"], r["n"], target)
        out[name] = {"target": target, "reached_s": None, "z_max": r["z_max"], "n": r["n"],
                     "need_samples": need, "need_s": need / rate,
                     "practical": need / rate <= e.PRACTICAL_HOLD_S}
    return out


def window_note(windows: dict) -> str:
    """The text above the window table: what is averaged, and per case whether the paper's
    figure is reached at the headline noise, by a window of the sweep or (square-root law
    from the longest window) by a practical hold, all from the sweep's numbers."""
    e = estimation
    longest = max(w for _, w in windows)
    own = all(v.get("holds", v["estimates"]) == v["estimates"] for v in windows.values())
    how = ("each estimate is one window of a hold of its own (the cylinder of the single "
           "contact creeps along the forearms in a long hold: 46 mm in 10 s), so each row's "
           "estimates are independent draws" if own else
           "each row's estimates are consecutive windows of one hold (this short run's "
           "holds last at most 2 s, 1.4 mm of the single contact's creep), not overlapping, "
           "so their noise is independent")
    text = (f"Each estimate takes the mean wrench of a window of the sensor's samples (the "
            f"nursing plant's F/T samples at 100 Hz, as the {e.SENSOR} streams; a window of "
            f"T s holds n = 100 T samples, 0 s is one raw sample), with the {e.SENSOR}'s "
            f"noise; {how} (their number in the third column: the RMS of K of them is known "
            f"to about 1/sqrt(2K), 20 % for 12), and DART's truth is averaged over the same "
            f"samples. White noise's error falls as 1/sqrt(n): the sixth column is the "
            f"one-sample RMS of the table above (its many estimates) divided by sqrt(n), "
            f"beside the measured one. ")
    verdicts = window_verdicts(windows)
    parts = []
    for name, v in verdicts.items():
        if v["reached_s"] is not None:
            parts.append(f"{name}: reached at {v['reached_s']:g} s")
            continue
        parts.append(f"{name}: {v['z_max']:.3g} mm at {longest:g} s, so "
                     f"({v['z_max']:.3g} / {v['target']:g})^2 x {v['n']} = "
                     f"{v['need_samples']:.3g} samples, {v['need_s']:.3g} s "
                     f"({v['need_s'] / 60:.3g} min) of holding still")
    if all(v["reached_s"] is None for v in verdicts.values()):
        text += (f"At the {e.SENSOR}'s noise no window here reaches the paper's 0.2 mm "
                 f"(single contact) or 0.3 mm (two-point) on z. ")
    text += ("The paper's figure on z, case by case (by the square-root law from the "
             f"{longest:g} s row for a case none of whose windows does, with the load and the "
             "posture unchanged throughout): " + "; ".join(parts) + ". ")
    P = e.PRACTICAL_HOLD_S
    near = {n: v for n, v in verdicts.items() if v["practical"]}
    far = {n: v for n, v in verdicts.items() if not v["practical"]}
    held = [v["need_s"] for v in near.values() if v["reached_s"] is None] + [
        max(v["reached_s"], e.SAMPLE) for v in near.values() if v["reached_s"] is not None]
    if near and far:
        text += (f"So within a practical hold (at most {P:g} s) the paper's figure is reached "
                 f"for {' and '.join(near)} ({_span(held, 's')} of holding), but not for "
                 f"{' and '.join(far)} ({_span([v['need_s'] / 60 for v in far.values()], 'min')}"
                 f"), which would need a quieter sensor (next table).")
    elif far:
        text += (f"No practical hold (at most {P:g} s) reaches it in any case: the paper's "
                 f"figure needs a quieter sensor (next table).")
    else:
        text += f"Every case reaches it within a practical hold (at most {P:g} s)."
    return text


def noise_table(table: dict):
    """Per noise level and case: the paper's z, and the worst axis, max / RMS (mm)."""
    cases = list(dict.fromkeys(c for c, _ in table))
    levels = sorted({s for _, s in table})
    header = ["force noise [N]"]
    for c in cases:
        header += [f"{c}: paper z, max / RMS [mm]", f"{c}: worst axis, max / RMS [mm]"]
    body = []
    for s in levels:
        label = estimation.NOISE_SENSORS.get(s)
        row = [f"{s:.4g}" + (f" ({label})" if label else "")]
        for c in cases:
            e = table.get((c, s))
            row += ["-", "-"] if e is None else [f"{e['z_max']:.3f} / {e['z_rms']:.3f}",
                                                 f"{e['max']:.3f} / {e['rms']:.3f}"]
        body.append(row)
    return header, body


def paper_noise_level(table: dict, target_mm: float = 0.2) -> float | None:
    """The force noise (N) at which the single-contact cases' worst paper-z error first
    reaches the paper's ``target_mm``, interpolated linearly in the sweep; None if it never
    does."""
    levels = sorted({s for _, s in table})
    single = [c for c, _ in table if estimation.CASES.get(c, {}).get("posture") == 1]
    worst = [max(table[(c, s)]["z_max"] for c in single if (c, s) in table) for s in levels]
    for i in range(len(levels) - 1):
        (s0, s1), (e0, e1) = levels[i:i + 2], worst[i:i + 2]
        if e0 < target_mm <= e1:
            return s0 + (target_mm - e0) / (e1 - e0) * (s1 - s0)
    return None


def noise_note(table: dict) -> str:
    """The text above the noise sweep, with the noise level at which the paper's 0.2 mm is
    reached at the sweep's window."""
    e = estimation
    T = e.NOISE_WINDOW
    n = round(T * 100)
    per_level = [v.get("estimates", 1) for (_c, s), v in table.items() if s > 0] or [1]
    text = (f"Each estimate the mean over a {T:g} s window ({n} samples at 100 Hz, "
            f"{e.NOISE_ESTIMATES[False]} independent holds per level in the full run "
            f"({_span(per_level, 'in this one')}), "
            f"one without noise, where every hold is the same); "
            f"the same std on every force channel, 0.05 m times it on every torque channel; "
            f"the error of the worst estimate on the paper's z and on its worst axis. The "
            f"named levels are datasheet figures: the {e.SENSOR}'s Fx, Fy noise (1.2 N), and "
            f"ATI's resolutions (the smallest change the sensor resolves, taken as its noise) "
            f"of its strain-gauge Gamma, calibration SI-65-5 (65 N range, enough for the "
            f"18.6 N each arm carries here; Fx, Fy 1/80 N = 0.0125 N), and of its Nano17, "
            f"calibration SI-12-0.12 (12 N range, too small for this load; Fx, Fy 1/320 N = "
            f"0.0031 N), from ATI's F/T model pages (www.ati-ia.com/products/ft/).")
    level = paper_noise_level(table)
    if level is not None:
        text += (f" At a {T:g} s window the paper's 0.2 mm on z (single contact) is reached "
                 f"at a force noise of about {level:.2g} N, "
                 f"{max(e.FORCE_NOISE) / level:.0f} times below the {e.SENSOR}'s "
                 f"{max(e.FORCE_NOISE):g} N. By the square-root law a noise sigma reaches it "
                 f"with a window of about {T:g} s x (sigma / {level:.2g} N)^2: "
                 f"{T * (max(e.FORCE_NOISE) / level) ** 2:.0f} s at 1.2 N.")
    for sigma, label in sorted(e.NOISE_SENSORS.items()):
        single = [v["z_max"] for (c, s), v in table.items() if s == sigma
                  and e.CASES.get(c, {}).get("posture") == 1]
        if single:
            verdict = "within" if max(single) <= 0.2 else "above"
            text += (f" {label.split(' (')[0]}: {max(single):.3f} mm, {verdict} the "
                     f"paper's 0.2 mm at {T:g} s.")
    return text


def model_error_table(table: dict):
    variants = list(dict.fromkeys(v for v, _ in table))
    us = sorted({u for _, u in table})
    header = ["controller model"] + [f"u = {u:g} m" for u in us]
    return header, [[v] + [f"{table[(v, u)]:.2f}" for u in us] for v in variants]


def _std(v, unit):
    return ", ".join(f"{a} {x:g}" for a, x in zip("xyz", v, strict=True)) + f" {unit}"


def estimation_note() -> str:
    """The text above the estimation table: axes, noise, the two two-point modes."""
    e = estimation
    return (
        f"Errors of the centre of gravity on the paper's axes: {e.AXES_NOTE}. The headline "
        f"noise is a real wrist sensor's, the {e.SENSOR}: its datasheet gives a signal noise "
        f"(1 sigma) of {_std(e.FORCE_NOISE, 'N')} and {_std(e.TORQUE_NOISE, 'N m')} (in the "
        f"sensor's frame, z its tool axis, here along the upper arm), as DeepMind's "
        f"dm_robotics records it for its model of the sensor. The sensor streams at 100 Hz; "
        f"each estimate here uses one raw sample, every {e.SAMPLE * 1e3:g} ms, with white "
        f"Gaussian noise of these levels on every channel. The paper adds normally "
        f"distributed noise of a level it does not state and reports a maximum error of "
        f"0.2 mm (single contact) and about 0.3 mm (two-point), on its z. The noise-free "
        f"column is the same run without noise. Two-point contact runs in two modes: A and B "
        f"placed where eq. 30 puts them from the geometry (their distance from the crook's "
        f"corner given, (R + r) tan theta_5), and their common distance fitted to the "
        f"measured moment under eq. 30's equal distances. The geometric mode holds by "
        f"construction: its contact points and the CoG's paper x and y come from the "
        f"encoders and the arm model alone; the sensors enter only through the lever rule "
        f"along the cylinder's axis (paper z) and the mass, so its x and y errors are the "
        f"same with and without noise. The fitted mode reads the distance from the moment, "
        f"where the two lever arms act against each other, so the noise moves the contacts "
        f"and the CoG's x and y much further than the lever rule moves its z. Estimates "
        f"start after {e.SETTLE[1]:g} s (single contact) and {e.SETTLE[2]:g} s (two-point) "
        f"of holding, once the split of the weight between the crooks has settled.")


def qualitative(rows: list[dict]) -> dict:
    """The qualitative outcomes of the main runs, keyed "A/mode[/label]": held, or the
    phase of the scenario in which the box dropped."""
    out = {}
    for r in rows:
        if r["group"] != "main":
            continue
        key = f"{r['experiment']}/{r['mode']}" + (f"/{r['label']}" if r["label"] else "")
        out[key] = "failed" if r.get("status") != "completed" else phase(r["dropped_at"],
                                                                   r["events"])
    return out
