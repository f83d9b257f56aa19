"""The transport paper's premise, an unknown load: boxes heavier than the controller's model,
first weights beyond the contact QP's reserve, a fast push, and the squeeze without any
disturbance, each with the proposed controller and with the grip reflex (full run only).
Everything in the table and the note is read from the runs' rows."""

from __future__ import annotations

from controller.contact_qp import ContactQPParams
from controller.mpc import MPCParams

from ..config import toml_value
from .tables import short_outcome as _outcome
from .transport import Job

LOAD_MODES = ("mpc_neso_ac", "mpc_neso_ac_grip")
MODE_NAMES = {"mpc_neso_ac": "MPC + NESO + AC", "mpc_neso_ac_grip": "+ grip reflex"}
MODEL_MASS = MPCParams().mass
RESERVE = ContactQPParams().reserve
_PUSH = {"type": "force", "direction": [0.0, 0.0, -1.0], "magnitude": 4.0, "start": 4.0,
         "duration": 3.0, "ramp": 0.5, "frame": "box"}  # 4 N rising at 8 N/s
#: label -> (experiment, overrides)
CASES = {
    "A, box 0.45 kg": ("A", ("components.plant.parameters.box_mass=0.45",)),
    "A, box 0.6 kg": ("A", ("components.plant.parameters.box_mass=0.6",)),
    "A, box 0.8 kg": ("A", ("components.plant.parameters.box_mass=0.8",)),
    "B, box 0.45 kg": ("B", ("components.plant.parameters.box_mass=0.45",)),
    "B, first weight 200 g": ("B", ("scenario.events=" + toml_value(
        [{"type": "mass", "mass": 0.2, "start": 3.0}]),)),
    "B, first weight 300 g": ("B", ("scenario.events=" + toml_value(
        [{"type": "mass", "mass": 0.3, "start": 3.0}]),)),
    # the explanation's test: a reserve above the step (R = r (lag + Ts)) holds it
    "B, first weight 300 g, r = 8 N/s": ("B", ("scenario.events=" + toml_value(
        [{"type": "mass", "mass": 0.3, "start": 3.0}]),
        "components.contact_qp.parameters.disturbance_rate=8.0")),
    "A, 4 N push rising at 8 N/s": ("A", ("scenario.events=" + toml_value([_PUSH]),)),
    "A, no disturbance": ("A", ("scenario.events=[]",)),
}


def load_jobs() -> list[Job]:
    """Every case in both modes (group ``load``, value = the case's index)."""
    return [Job(exp, mode, "load", label, float(i), over)
            for i, (label, (exp, over)) in enumerate(CASES.items()) for mode in LOAD_MODES]


def _row(rows, label, mode):
    return next((r for r in rows if r["group"] == "load" and r["label"] == label
                 and r["mode"] == mode), None)


def _f(v, fmt="{:.1f}"):
    return "-" if v is None else fmt.format(v)


def _torque(r) -> str:
    t = r.get("torque_nearest") if r else None
    if not t:
        return "-"
    share = 100 * t["fraction_of_limit"]
    return f"{t['arm']} joint {t['joint']}: {t['torque_nm']:.1f} N m ({share:.0f} %)"


def load_table(rows: list[dict]):
    """Per case and mode: outcome, lift-off, slip, mean squeeze, the joint nearest its limit."""
    header = ["case", "mode", "outcome", "lift-off [s]", "slip at lift-off [mm]",
              "max slip [mm]", "mean squeeze per pad [N]", "joint nearest its Gen3 limit"]
    body = []
    for label in CASES:
        for mode in LOAD_MODES:
            r = _row(rows, label, mode)
            if r is None:
                continue
            ok = r.get("status") == "completed"
            body.append([label, MODE_NAMES[mode], _outcome(r),
                         _f(r.get("liftoff_at_s") if ok else None, "{:.2f}"),
                         _f(r.get("liftoff_slip_mm") if ok else None),
                         _f(r.get("max_slip_mm") if ok else None),
                         _f(r.get("mean_squeeze_n") if ok else None), _torque(r)])
    return header, body


def _ratio(a, b):
    if not a or not b or a.get("status") != "completed" or b.get("status") != "completed":
        return None
    if a.get("mean_squeeze_n") is None or b.get("mean_squeeze_n") is None:
        return None
    return b["mean_squeeze_n"] / a["mean_squeeze_n"] - 1.0


def load_note(rows: list[dict]) -> str:
    """What the table shows, with its figures and the reasons (computed from the rows)."""
    parts = [
        f"The controller's model is the nominal box, {MODEL_MASS:g} kg; the plant's box "
        "mass and the scenario are changed through the run configuration. Before the box "
        "leaves the table the observer reads the load the pads are seen to carry off the "
        "F/T (the box is at rest there, so eq. 6 is a force balance, and only its downward "
        "part is the box's: the table pushes up only; fmu/components/observer.py derives "
        "it), so the MPC asks for more as soon as the pads carry more than the model's "
        "weight without lifting it. Slip at lift-off is the pads' slip until the box is "
        "1 cm up (half the reference's 2 cm lift)."]
    heavy = [(label, _row(rows, label, "mpc_neso_ac")) for label in CASES if "box" in label]
    done = [(lab, r) for lab, r in heavy if r and r.get("status") == "completed"]
    if done:
        worst = max(done, key=lambda lr: lr[1].get("liftoff_slip_mm") or 0.0)
        parts.append(
            "MPC + NESO + AC lifts and holds every heavier box here" if all(
                r["held"] for _, r in done) else "MPC + NESO + AC does not hold every box")
        parts[-1] += (f"; the most slip at lift-off is {worst[1]['liftoff_slip_mm']:.1f} mm "
                      f"({worst[0]}).")
    for label in ("B, first weight 200 g", "B, first weight 300 g"):
        p, g = _row(rows, label, "mpc_neso_ac"), _row(rows, label, "mpc_neso_ac_grip")
        if p and g and p.get("status") == g.get("status") == "completed":
            w = 0.2 if "200" in label else 0.3
            parts.append(
                f"{label[3:].capitalize()} ({w * 9.81:.2f} N, above the reserve R = "
                f"{RESERVE:.2f} N): MPC + NESO + AC {_outcome(p)}; the grip reflex "
                f"{_outcome(g)} with {g['max_slip_mm']:.1f} mm of slip.")
    p = _row(rows, "B, first weight 300 g", "mpc_neso_ac")
    big = _row(rows, "B, first weight 300 g, r = 8 N/s", "mpc_neso_ac")
    if p and p.get("status") == "completed" and not p["held"]:
        parts.append(
            "The proposed controller drops a first weight above R because nothing of it "
            "reacts within the time the box takes to slide 20 mm: the reserve is what the "
            "grip has to spare, the observer needs its ramp lag (0.28 s) to learn the load and "
            "the MPC and contact QP answer at their next 100 ms update, while the weight's "
            f"excess over the reserve slides the box off in {p['dropped_at'] - 3.0:.2f} s. In "
            "experiment B the same controller holds because the 50 g and 100 g come first "
            "and the reserve grows with the load the QP plans for.")
        if big and big.get("status") == "completed":
            r8 = ContactQPParams(disturbance_rate=8.0).reserve
            parts.append(f"The test of that explanation: with the design rate r = 8 N/s "
                         f"(R = {r8:.2f} N, above the 2.94 N step) the same controller "
                         f"{_outcome(big)} the 300 g step"
                         + (f" ({big['max_slip_mm']:.1f} mm of slip)." if big["held"]
                            else ", so the reserve is not the whole story."))
    q = _ratio(_row(rows, "A, no disturbance", "mpc_neso_ac"),
               _row(rows, "A, no disturbance", "mpc_neso_ac_grip"))
    if q is not None:
        parts.append(f"Without any disturbance the reflex changes the mean squeeze by "
                     f"{100 * q:+.2f} % (the mean from t0 of both pads' normal forces).")
    t = [r.get("torque_nearest") for r in rows if r.get("group") == "load"
         and r.get("status") == "completed" and r.get("torque_nearest")]
    if t:
        top = max(t, key=lambda x: x["fraction_of_limit"])
        parts.append(
            "Joint torques: DART's velocity-driven joints need none, so each run computes "
            "what a torque-driven arm would need (gravity, Coriolis and the contacts, "
            "g + C - J'F) against the Gen3's limits (39 N m on joints 1-4, 9 N m on 5-7). "
            f"The nearest to its limit in these runs is the {top['arm']} arm's joint "
            f"{top['joint']} at {100 * top['fraction_of_limit']:.0f} % "
            f"({top['torque_nm']:.1f} N m)"
            + (": the shoulder, carrying the arm's own weight, is the limit a real Gen3 "
               "would meet first." if top["joint"] == 2 else "."))
    return " ".join(parts)
