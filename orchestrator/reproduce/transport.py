"""The transport paper's experiments as a list of runs: experiments A and B in every mode
(``ac`` twice, and the paper-literal observer wiring), experiment A's push from 1 to 4 N,
the parameters that decide whether the box is held (the contact QP's f_L and mu_qp margin,
the NESO gains), and where experiment A's tracking error comes from (the arms' joint-speed
limits, the MPC's prediction model), MPC + AC and MPC + NESO + AC over the reserve rule's
design rate r, and experiment B with weights removed.

Each job is one ``duet run`` of ``configs/experiment_a.toml`` or ``experiment_b.toml`` with
a mode and overrides; :func:`batch_job` makes it a job of :mod:`orchestrator.batch`, whose
row is the run's summary plus what the report derives from its signals (:func:`read_row`).
"""

from __future__ import annotations

import json
import math
import tomllib
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from controller.contact_qp import ContactQPParams
from controller.mpc import MPCParams
from controller.observer import ESOParams

from .. import batch
from ..config import MODES_DIR, toml_value
from ..plots import columns

CONFIGS = MODES_DIR.parent
EXPERIMENTS = {"A": "experiment_a.toml", "B": "experiment_b.toml"}
MODES = ("ac", "mpc_ac", "mpc_neso_ac", "empc_neso_ac", "mpc_neso_ac_literal",
         "mpc_neso_ac_grip")
BEYOND_PAPER = ("mpc_neso_ac_grip",)  # left out of the quick reproduction
G = 9.81
BOX_MASS, MU = MPCParams().mass, ContactQPParams().mu  # the controller's nominal box
AC_NORMALS = {"mu m g/2 (literal)": 0.0,  # 0: the component's default, mu m g / 2
              "m g/(2 mu)": round(BOX_MASS * G / (2 * MU), 3)}
PUSHES = (1.0, 2.0, 3.0, 4.0)  # N
F_LOWER = (0.1, 0.25, 1.0, 2.0)  # N per contact point
MARGINS = (0.5, 0.6, round(ContactQPParams().margin, 3), 0.8, 0.9)  # mu_qp = margin mu
# Experiment A, proposed controller: the Gen3's joint-speed limits (x 1, x 3 in the plant and
# the admittance's scaling) and the MPC's prediction model (the admittance-held box, or the
# paper's free mass), for where the tracking error comes from.
TRACKING = {"Gen3 joint speeds, admittance model": (),
            "joint speeds x 3, admittance model": (
                "components.plant.parameters.joint_velocity_scale=3.0",
                "components.admittance.parameters.velocity_limit_scale=3.0"),
            "Gen3 joint speeds, free-mass model": (
                'components.mpc.parameters.model="free_mass"',),
            "joint speeds x 3, free-mass model": (
                "components.plant.parameters.joint_velocity_scale=3.0",
                "components.admittance.parameters.velocity_limit_scale=3.0",
                'components.mpc.parameters.model="free_mass"')}
NESO_SCALES = (0.5, 1.0, 2.0, 4.0)  # Table I's beta_1..3 times this
NESO_BETA = ESOParams().beta
PARAMETER_MODE = "mpc_neso_ac"
# The contact QP's reserve R = r (lag + Ts) rests on the design rate r (N/s): the outcomes
# of the two MPC modes over r, in both experiments (full run only).
RATES = (2.0, 3.0, 3.5, 4.0, 5.0, 5.5, 6.0, 8.0)
RATE_MODES = ("mpc_ac", "mpc_neso_ac")


def _experiment_a_pushes() -> list[dict]:
    """Experiment A's force events as its configuration gives them."""
    data = tomllib.loads((CONFIGS / EXPERIMENTS["A"]).read_text())
    return [e for e in data["scenario"]["events"] if e["type"] == "force"]


# The main runs' values: a varied parameter at this value is the main run itself.
DEFAULTS = {"f_lower": ContactQPParams().f_lower,
            "margin": round(ContactQPParams().margin, 3),
            "neso": 1.0, "rate": ContactQPParams().disturbance_rate,
            "push": max(e["magnitude"] for e in _experiment_a_pushes())}


# Experiment A, proposed controller, with the faults a real cell has (added to its pushes)
FAULTS = {
    "left F/T sensor holds its reading, 4.5-5.0 s (in the z push)":
        {"type": "ft_dropout", "side": "left", "start": 4.5, "duration": 0.5, "value": "hold"},
    "both F/T sensors read zero, 8.5-8.6 s (in the x push)":
        {"type": "ft_dropout", "side": "both", "start": 8.5, "duration": 0.1, "value": "zero"},
    "camera lost, 4-6 s (the z push)": {"type": "camera_loss", "start": 4.0, "duration": 2.0},
    "the observer fails at 6 s": {"type": "component_fault", "component": "observer",
                                  "start": 6.0},
}


def _removal_events() -> list[dict]:
    """Experiment B's six weights (750 g by 13 s), then 250 g taken out at 15 s (the last
    100 g weight and 150 g of the 200 g before it: a partial removal) and 400 g at 17 s (the
    rest of that 200 g, the 100 g and 200 g weights, 50 g of the 100 g one), leaving 100 g."""
    data = tomllib.loads((CONFIGS / EXPERIMENTS["B"]).read_text())
    return [*data["scenario"]["events"], {"type": "mass", "mass": -0.25, "start": 15.0},
            {"type": "mass", "mass": -0.40, "start": 17.0}]


REMOVAL_STOP = 19.0  # s: 2 s after the last removal
QUICK_STOP = "simulation.stop_after_drop=0.5"


@dataclass(frozen=True)
class Job:
    """One run: experiment, mode, and what is varied (group, label, value, overrides)."""

    experiment: str
    mode: str
    group: str = "main"
    label: str = ""
    value: float | None = None
    overrides: tuple = field(default_factory=tuple)
    expect: str = "completed"  # the run's status this job expects (a fault may fail it)

    @property
    def name(self) -> str:
        tail = f"-{self.group}-{self.value:g}" if self.value is not None else ""
        if self.group == "main" and self.label:
            tail = "-" + ("literal" if "literal" in self.label else "mg2mu")
        return f"{self.experiment}-{self.mode}{tail}"


def _push(magnitude: float) -> list[str]:
    """Experiment A's pushes with another magnitude (same times, directions, ramps)."""
    events = [{**e, "magnitude": magnitude} for e in _experiment_a_pushes()]
    return [f"scenario.events={toml_value(events)}"]


def jobs(quick: bool) -> list[Job]:
    """Every run of the reproduction (``quick``: the two experiments in the paper's modes
    only; the grip reflex's mode, beyond the paper, runs in the full reproduction and in
    tests/orchestrator/test_unknown_load.py)."""
    out = []
    for exp in EXPERIMENTS:
        for mode in (m for m in MODES if not (quick and m in BEYOND_PAPER)):
            if mode == "ac":
                for label, normal in AC_NORMALS.items():
                    over = (f"components.desired.parameters.normal={normal}",) if normal \
                        else ()
                    out.append(Job(exp, mode, "main", label, None, over))
            else:
                out.append(Job(exp, mode))
    if quick:  # a dropped box's runs end 0.5 s after the drop: the rest is the box falling
        return [replace(j, overrides=(*j.overrides, QUICK_STOP)) for j in out]
    def varied(group, values):
        return [v for v in values if v != DEFAULTS[group]]  # the default is the main run

    for mode in MODES:
        for f in varied("push", PUSHES):
            out.append(Job("A", mode, "push", f"push {f:g} N", f, tuple(_push(f))))
    for exp in EXPERIMENTS:
        for v in varied("f_lower", F_LOWER):
            out.append(Job(exp, PARAMETER_MODE, "f_lower", f"f_L = {v:g} N", v,
                           (f"components.contact_qp.parameters.f_lower={v}",)))
        for v in varied("margin", MARGINS):
            out.append(Job(exp, PARAMETER_MODE, "margin", f"mu_qp = {v:g} mu", v,
                           (f"components.contact_qp.parameters.margin={v}",)))
        for v in varied("neso", NESO_SCALES):
            beta = [b * v for b in NESO_BETA]
            out.append(Job(exp, PARAMETER_MODE, "neso", f"beta x {v:g}", v,
                           (f"components.observer.parameters.beta={beta}",)))
    for i, (label, over) in enumerate(TRACKING.items()):
        if over:  # the first is the main run
            out.append(Job("A", PARAMETER_MODE, "tracking", label, float(i), over))
    for exp in EXPERIMENTS:
        for mode in RATE_MODES:
            for v in varied("rate", RATES):
                out.append(Job(exp, mode, "rate", f"r = {v:g} N/s", v,
                               (f"components.contact_qp.parameters.disturbance_rate={v}",)))
    out.append(Job("B", PARAMETER_MODE, "removal", "B's weights, then 250 g and 400 g out",
                   0.0, (f"scenario.events={toml_value(_removal_events())}",
                         f"simulation.stop_time={REMOVAL_STOP}")))
    out += placement_jobs()
    from .unknown_load import load_jobs  # its cases build on this module's Job

    out += load_jobs()
    from .execution_time import execution_jobs  # (its runs build on this module's Job)

    out += execution_jobs()
    pushes = _experiment_a_pushes()
    for i, (label, ev) in enumerate(FAULTS.items()):
        out.append(Job("A", PARAMETER_MODE, "faults", label, float(i),
                       (f"scenario.events={toml_value(pushes + [ev])}",),
                       "failed" if ev["type"] == "component_fault" else "completed"))
    return out


# Experiment A, proposed controller, with the arms' bases placed otherwise ([scene]): the
# controller's kinematics follow the scene, so tracking and the estimate should stay close
PLACEMENTS = {"bases pitched 0.15 rad about world y": ("scene.base_pitch=0.15",)}


def placement_jobs() -> list[Job]:
    """The runs of the placement table (the default placement is the main run)."""
    return [Job("A", PARAMETER_MODE, "placement", label, float(i + 1), over)
            for i, (label, over) in enumerate(PLACEMENTS.items())]


def true_disturbance(table: dict, gravity: float = G) -> np.ndarray:
    """The disturbance the NESO should see (world, N): the applied force plus the weight of
    the mass added to the box."""
    true = columns(table, "plant.external_force", 3).copy()
    true[:, 2] -= columns(table, "plant.added_mass", 1)[:, 0] * gravity
    return true


def loop_times_ms(run_dir: Path, dropped_at: float | None) -> dict:
    """Per control loop: MPC + contact QP, or EMPC, wall time (ms) of each loop that started
    while the box was held (after a drop the tumbling box makes the QPs hard, which says
    nothing about the loop the paper times)."""
    timing = json.loads((run_dir / "timing.json").read_text())["components"]
    if "empc" in timing:
        loops, period = np.asarray(timing["empc"]["step_us"]) / 1e3, timing["empc"]["period_s"]
    elif "mpc" in timing and "contact_qp" in timing:
        a, b = (np.asarray(timing[k]["step_us"]) for k in ("mpc", "contact_qp"))
        n = min(len(a), len(b))
        loops, period = (a[:n] + b[:n]) / 1e3, timing["mpc"]["period_s"]
    else:
        return {}
    held = loops if dropped_at is None else loops[:int(math.ceil(dropped_at / period))]
    return {"loop_ms": held.tolist()}


def batch_job(job: Job, out: str | Path) -> batch.Job:
    """The batch job (:mod:`orchestrator.batch`) that runs ``job`` into ``out/runs/NAME``;
    its row starts with the job's name, experiment, mode and what it varies."""
    fields = {"name": job.name, "experiment": job.experiment, "mode": job.mode,
              "group": job.group, "label": job.label, "value": job.value}
    return batch.Job(str(CONFIGS / EXPERIMENTS[job.experiment]), job.mode,
                     tuple(job.overrides), str(Path(out) / "runs" / job.name), fields,
                     read_row, expect=job.expect)


def read_row(run: batch.Finished) -> dict:
    """What the report reads of a run that ended as its job expected: its summary's figures,
    the loop times while the box was held, its events and stop time (nothing otherwise: the
    row is failed)."""
    if not run.ok:
        return {}
    summary, cfg = run.summary, run.config
    row = {"run_status": summary["status"], "run_error": summary.get("error", "")}
    row.update({k: summary[k] for k in (
        "held", "dropped_at", "max_slip_mm", "rms_tracking_error_mm", "rtf",
        "min_friction_reserve_n", "rms_disturbance_error_n", "rms_true_disturbance_n",
        "unsolved_qps", "clipped_commands", "time_reached_s")})
    row.update({k: summary.get(k) for k in (
        "liftoff_at_s", "liftoff_slip_mm", "mean_squeeze_n", "model_mismatch",
        "execution_timing")})
    row["torque_nearest"] = (summary.get("joint_torques") or {}).get("nearest")
    row["dist_rms_N"] = summary["rms_disturbance_error_n"]  # from t0 to the drop or end
    row.update(loop_times_ms(run.folder, summary["dropped_at"]))
    row["events"] = cfg.data.get("scenario", {}).get("events", [])
    row["stop_time"] = float(cfg.sim["stop_time"])
    return row
