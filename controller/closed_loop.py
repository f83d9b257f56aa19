"""A closed loop of the laws on the box model alone, without robots or a physics engine.

The box is the rigid body of eq. 1 (translation only here: no moments are applied); the
MPC (eq. 11-17) runs every ``ts``, the contact QP (eq. 18-20) turns its body force into
contact forces whose sum the box receives, and the NESO (eq. 7) runs every ``dt`` on the
measured position and the applied force. Used by the tests, the controller benchmark and,
until the orchestrator exists, ``make run``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from .box_model import GRAVITY
from .contact_qp import ContactQP, ContactQPParams, Grasp
from .mpc import MPC, MPCParams
from .observer import NESO, ESOParams
from .reference import Ramp


@dataclass
class LoopConfig:
    """What the loop runs: duration, periods, masses, disturbances and which laws."""

    duration: float = 6.0
    dt: float = 1e-3
    true_mass: float = 0.28
    reference: Ramp = field(default_factory=lambda: Ramp((0.0, 0.0, 0.0), (0.0, 0.4, 0.1),
                                                         (0.0, 0.1, 0.025), 0.0))
    disturbance: Callable[[float], np.ndarray] = lambda t: np.zeros(3)
    use_estimate: bool = True  # feed the NESO's f_e into the MPC
    noise_std: float = 0.0  # position measurement noise, m
    seed: int = 0
    mpc: MPCParams = field(default_factory=MPCParams)
    contact: ContactQPParams | None = field(default_factory=ContactQPParams)
    observer: ESOParams = field(default_factory=ESOParams)
    log_instances: bool = False  # keep every MPC and contact-QP input (for benchmarks)


@dataclass
class LoopLog:
    t: np.ndarray
    p: np.ndarray
    p_ref: np.ndarray
    f_e_true: np.ndarray
    f_e_hat: np.ndarray
    saturated: int
    instances: list = field(default_factory=list)


def run_closed_loop(cfg: LoopConfig, grasp: Grasp | None = None) -> LoopLog:
    """Simulate the loop; the box starts at rest on the reference's start."""
    rng = np.random.default_rng(cfg.seed)
    steps = int(round(cfg.duration / cfg.dt))
    every = int(round(cfg.mpc.ts / cfg.dt))
    mpc = MPC(cfg.mpc)
    cqp = ContactQP(cfg.contact) if (cfg.contact is not None and grasp is not None) else None
    obs = NESO(cfg.observer)
    g = np.asarray(GRAVITY)
    p = np.asarray(cfg.reference.start, float).copy()
    v = np.zeros(3)
    obs.reset(y0=p)
    u = -cfg.mpc.mass * g
    log = {k: np.zeros((steps, 3)) for k in ("p", "p_ref", "fe", "fe_hat")}
    t_arr = np.arange(steps) * cfg.dt
    saturated = 0
    instances = []
    for k in range(steps):
        t = k * cfg.dt
        if k % every == 0:
            x0 = np.concatenate([obs.position, obs.velocity])
            fe_hat = obs.force_world if cfg.use_estimate else np.zeros(3)
            xref = cfg.reference.preview(t, cfg.mpc.horizon, cfg.mpc.ts)
            if cfg.log_instances:
                instances.append({"x0": x0, "xref": xref, "f_e": fe_hat.copy(),
                                  "u_prev": mpc.u_prev.copy()})
            u = mpc.solve(x0, xref, fe_hat).u
            if cqp is not None:
                res = cqp.solve(u, grasp)
                saturated += res.saturated
                if cfg.log_instances:
                    instances[-1]["demand"] = u.copy()
                u = res.achieved
        fe = np.asarray(cfg.disturbance(t), float)
        # Exact integration of the translational box over dt (forces held).
        a = (u + fe) / cfg.true_mass + g
        p = p + v * cfg.dt + 0.5 * a * cfg.dt**2
        v = v + a * cfg.dt
        y = p + (rng.normal(0.0, cfg.noise_std, 3) if cfg.noise_std > 0 else 0.0)
        # The observer knows the applied contact force and the model's gravity.
        obs.update(y, u + cfg.observer.mass * g)
        log["p"][k] = p
        log["p_ref"][k] = cfg.reference.sample(t + cfg.dt)[0]
        log["fe"][k] = fe + (cfg.true_mass - cfg.observer.mass) * g
        log["fe_hat"][k] = obs.force_world
    return LoopLog(t_arr + cfg.dt, log["p"], log["p_ref"], log["fe"], log["fe_hat"], saturated,
                   instances)
