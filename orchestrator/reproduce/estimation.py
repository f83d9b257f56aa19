"""The estimation paper's simulations (its Sec. 4): the 3.8 kg cylinder on the nursing-care
arms in DART, the contact points and the centre of gravity estimated from both F/T sensors
over time by the controller's pipeline (controller.held_cylinder), against DART's truth.

Cases: single contact (posture 1) at u = 0.10 m and u = 0.25 m, two-point contact
(posture 2, theta_1 = 30, theta_2 = 60 deg). Each estimate uses one raw sensor sample (no
filtering), every ``sample`` seconds. Also: the error as a function of the sensor noise (the
paper gives no level), and with a controller-side model that differs from the plant.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from controller.held_cylinder import estimate_held_cylinder
from controller.nursing_arm import TABLE1_LENGTHS, NursingArmModel
from plant_dart.nursing import NursingPlant

# Sensor noise of the main runs (std per channel): about a small strain-gauge F/T sensor's.
FORCE_NOISE = 0.05  # N
TORQUE_NOISE = 0.0025  # N m
CASES = {"single u=0.10": {"posture": 1, "u": 0.10},
         "single u=0.25": {"posture": 1, "u": 0.25},
         "two-point": {"posture": 2}}
PAPER_MAX_MM = {"single u=0.10": "0.2 (z)", "single u=0.25": "0.2 (z)",
                "two-point": "about 0.3 (z)"}


@dataclass
class CaseResult:
    """Time series of one case: times, truth (n, 3) and the CoG estimates (key -> (n, 3));
    the estimated contact points and DART's (key -> (n, 3))."""

    name: str
    times: np.ndarray
    truth: np.ndarray
    cog: dict
    mass: np.ndarray
    contacts: dict
    true_contacts: dict

    def contact_errors_mm(self) -> dict:
        """Per contact: max and RMS of the distance to DART's contact point (mm)."""
        out = {}
        for k, est in self.contacts.items():
            d = np.linalg.norm(est - self.true_contacts[k], axis=1) * 1e3
            out[k] = {"max": float(d.max()), "rms": float(np.sqrt((d ** 2).mean()))}
        return out

    def errors_mm(self) -> dict:
        """Per estimate: max |error| and RMS error per component (mm)."""
        out = {}
        for k, est in self.cog.items():
            e = (est - self.truth) * 1e3
            out[k] = {"max": np.abs(e).max(axis=0), "rms": np.sqrt((e ** 2).mean(axis=0))}
        return out


def run_case(name: str, params: dict, seconds: float, sample: float, seed: int,
             force_noise: float = FORCE_NOISE, torque_noise: float = TORQUE_NOISE,
             model: NursingArmModel | None = None, settle: float = 0.2,
             two_point: str = "paper") -> CaseResult:
    """Hold the posture, estimate every ``sample`` s from the noisy sensors, keep the truth."""
    pl = NursingPlant({**params, "ft_force_noise": force_noise, "ft_torque_noise": torque_noise})
    pl.reset(seed)
    if model is None:
        model = NursingArmModel(elbow_extension=pl.p.elbow_extension)
    posture = pl.p.posture
    pl.step(settle)
    times, truth, mass, cog, contacts, true_contacts = [], [], [], {}, {}, {}
    link_of = {"L": ("left", "H"), "R": ("right", "H"), "LA": ("left", "S"),
               "LB": ("left", "H"), "RA": ("right", "S"), "RB": ("right", "H")}
    for k in range(int(round(seconds / sample))):
        out = pl.step(sample)
        est = estimate_held_cylinder(model, posture, out["ft_l"], out["ft_r"], out["q_left"],
                                     out["q_right"], gravity=pl.p.gravity,
                                     two_point=two_point)
        if not est.valid:
            raise RuntimeError(f"estimation case {name}: no contact found at sample {k}")
        times.append(pl.time)
        truth.append(out["object_com"])
        mass.append(est.mass)
        dart = {arm: {link: pt for link, pt, _ in pl.contacts(arm)} for arm in ("left", "right")}
        for key, p in est.cog.items():
            cog.setdefault(key, []).append(p)
            contacts.setdefault(key, []).append(est.contacts[key])
            arm, link = link_of[key]
            if link not in dart[arm]:
                raise RuntimeError(f"estimation case {name}: DART reports no contact of the "
                                   f"{arm} arm's link {link} at sample {k}")
            true_contacts.setdefault(key, []).append(dart[arm][link])

    def stack(d):
        return {k: np.array(v) for k, v in d.items()}
    return CaseResult(name, np.array(times), np.array(truth), stack(cog), np.array(mass),
                      stack(contacts), stack(true_contacts))


def main_cases(quick: bool, seed: int = 7) -> dict:
    """The three cases with the main noise level, and the two-point case with A and B
    fitted to the measured moment instead of placed by eq. 30's geometry."""
    seconds = 0.5 if quick else 2.0
    out = {name: run_case(name, p, seconds, 0.01, seed + i)
           for i, (name, p) in enumerate(CASES.items())}
    name = "two-point (A, B fitted to the moment)"
    out[name] = run_case(name, CASES["two-point"], seconds, 0.01, seed + 2, two_point="fitted")
    return out


NOISE_LEVELS = (0.0, 0.01, 0.02, 0.05, 0.1, 0.2)  # N; torque noise = 0.05 m x force noise


def noise_sweep(quick: bool, seed: int = 11) -> dict:
    """Max and RMS of the worst component's error per case and force-noise level (mm)."""
    levels = NOISE_LEVELS[::2] + (NOISE_LEVELS[-1],) if quick else NOISE_LEVELS
    seconds = 0.3 if quick else 1.0
    table = {}
    for name, p in CASES.items():
        for i, sf in enumerate(levels):
            r = run_case(name, p, seconds, 0.01, seed + i, sf, 0.05 * sf)
            errs = r.errors_mm()
            table[(name, sf)] = {
                "max": max(float(e["max"].max()) for e in errs.values()),
                "rms": max(float(e["rms"].max()) for e in errs.values())}
    return table


def model_error_sweep(quick: bool, seed: int = 13) -> dict:
    """Single contact, no noise: the CoG error (norm, mm, worst estimate) against u for a
    controller model whose arm radius, link offsets or elbow angle differ from the plant's."""
    us = (0.05, 0.15, 0.25) if quick else (0.05, 0.10, 0.15, 0.20, 0.25)
    L = list(TABLE1_LENGTHS)
    variants = {
        "exact model": NursingArmModel(),
        "radius +3 mm": NursingArmModel(radius=0.053),
        "E->H +5 mm": NursingArmModel(link_lengths=tuple(L[:5] + [L[5] + 0.005])),
        "D->S +5 mm": NursingArmModel(link_lengths=tuple(L[:3] + [L[3] + 0.005] + L[4:])),
        "elbow angle +1 deg": NursingArmModel(joint_offsets=(0, 0, 0, 0, np.radians(1.0))),
    }
    table = {}
    for vname, model in variants.items():
        for u in us:
            r = run_case(f"u={u}", {"posture": 1, "u": u}, 0.1, 0.05, seed, 0.0, 0.0, model)
            err = max(float(np.linalg.norm(est - r.truth, axis=1).max())
                      for est in r.cog.values())
            table[(vname, u)] = err * 1e3
    return table
