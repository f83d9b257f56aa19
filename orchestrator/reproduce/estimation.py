"""The estimation paper's simulations (its Sec. 4): the 3.8 kg cylinder on the nursing-care
arms in DART, the contact points and the centre of gravity estimated from both F/T sensors
over time by the controller's pipeline (controller.held_cylinder), against DART's truth.

Cases: single contact (posture 1) at u = 0.10 m and u = 0.25 m, two-point contact
(posture 2, theta_1 = 30, theta_2 = 60 deg) with A and B placed from the geometry (eq. 30's
distance) and with their common distance fitted to the measured moment. An estimate takes the
mean wrench of a window of the sensor's samples (controller.wrench_window; the window a whole
number of samples at the plant's ``ft_rate``, 100 Hz as the FT 300 streams); window 0 is one
raw sample, every ``SAMPLE`` seconds, as the main table has it. Each case runs with a real
wrist sensor's noise and without noise. Also: the error over the averaging window at that
noise, over the sensor's noise level at a 1 s window, and with a controller-side model that
differs from the plant.

Errors are given on the paper's axes (``plant_dart.nursing.paper_axes``): paper x = Duet -z
(down), paper y = Duet -x (backwards), paper z = Duet +y (shoulder to shoulder, towards the
left arm); the paper's errors (0.2 mm single, about 0.3 mm two-point) are on its z.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from controller.held_cylinder import estimate_held_cylinder
from controller.nursing_arm import TABLE1_LENGTHS, NursingArmModel
from controller.wrench_window import mean_wrench, window_samples
from plant_dart.nursing import NursingPlant, paper_axes

# The headline F/T noise: a Robotiq FT 300, a 6-axis wrist F/T sensor. Its datasheet's
# signal noise (1 sigma per channel, in the sensor's frame, z its tool axis), as DeepMind's
# dm_robotics records it for its model of the sensor ("extracted from the manufacturer's
# datasheet"; google-deepmind/dm_robotics, py/moma/models/end_effectors/wrist_sensors/
# robotiq_fts300.py): Fx, Fy 1.2 N, Fz 0.5 N; Mx, My 0.02 N m, Mz 0.12 N m; range 300 N,
# 30 N m. The sensor streams at 100 Hz (FT 300-S manual, sec. 4.4.2, in steps of 0.01 N and
# 0.001 N m), one sample per estimate every 10 ms here. Mounted in line with the upper arm,
# its z lies along the arm, as the plant's S frame's z does.
SENSOR = "Robotiq FT 300"
FORCE_NOISE = (1.2, 1.2, 0.5)  # N, sensor frame x, y, z
TORQUE_NOISE = (0.02, 0.02, 0.12)  # N m
SAMPLE = 0.01  # s between estimates (the FT 300's 100 Hz)
# Time the scene settles before the first estimate: posture (1) starts at rest on the
# forearms; in posture (2) the split of the weight between the two crooks takes about a
# second to settle (at 0.2 s it still moves the lever rule's point by 0.4 mm).
SETTLE = {1: 0.2, 2: 1.0}
CASES = {"single u=0.10": {"posture": 1, "u": 0.10},
         "single u=0.25": {"posture": 1, "u": 0.25},
         "two-point": {"posture": 2}}
# The main cases: (plant parameters, two-point mode of controller.held_cylinder).
MAIN_CASES = {"single u=0.10": (CASES["single u=0.10"], "paper"),
              "single u=0.25": (CASES["single u=0.25"], "paper"),
              "two-point, A and B by eq. 30's geometry": (CASES["two-point"], "paper"),
              "two-point, A and B fitted to the moment": (CASES["two-point"], "fitted")}
PAPER_MAX_MM = {1: "0.2 (z)", 2: "about 0.3 (z)"}  # per posture, with noise (Sec. 4.3)
AXES_NOTE = ("paper x = Duet -z (down), paper y = Duet -x (backwards), paper z = Duet +y "
             "(the shoulder-to-shoulder axis, towards the left arm)")
PAPER_AXES = paper_axes()


def to_paper(v) -> np.ndarray:
    """World vectors (..., 3) on the paper's axes x, y, z."""
    return np.asarray(v, float) @ PAPER_AXES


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
        """Per estimate: max |error| and RMS error on the paper's axes x, y, z (mm)."""
        out = {}
        for k, est in self.cog.items():
            e = to_paper(est - self.truth) * 1e3
            out[k] = {"max": np.abs(e).max(axis=0), "rms": np.sqrt((e ** 2).mean(axis=0))}
        return out


LINK_OF = {"L": ("left", "H"), "R": ("right", "H"), "LA": ("left", "S"),
           "LB": ("left", "H"), "RA": ("right", "S"), "RB": ("right", "H")}


def _window_truth(name, reads, keys):
    """DART's CoG and contact points over a window's samples: their means (the estimate
    averages the wrench over the same samples). A contact point is averaged over the samples
    at which DART reports that contact (in a long hold Bullet drops a resting contact for a
    step now and then)."""
    com = mean_wrench([o["object_com"] for o, _ in reads])
    points = {}
    for key in keys:
        arm, link = LINK_OF[key]
        pts = [dart[arm][link] for _, dart in reads if link in dart[arm]]
        if not pts:
            raise RuntimeError(f"estimation case {name}: DART reports no contact of the "
                               f"{arm} arm's link {link} in a window of {len(reads)} "
                               f"samples")
        points[key] = mean_wrench(pts)
    return com, points


def run_case(name: str, params: dict, seconds: float, sample: float, seed: int,
             force_noise=FORCE_NOISE, torque_noise=TORQUE_NOISE,
             model: NursingArmModel | None = None, settle: float | None = None,
             two_point: str = "paper", window: float = 0.0) -> CaseResult:
    """Hold the posture and estimate from the noisy sensors for ``seconds``, keeping the
    truth. Each estimate takes the mean wrench over the last ``window`` s of samples (0: the
    last sample); estimates are ``sample`` s apart, or a window apart when the window is
    longer (the windows do not overlap, so the estimates' noise is independent). Both are
    whole numbers of the sensor's samples (ValueError naming them otherwise). The truth is
    DART's, averaged over the same samples. The noise is one std for all channels or three
    (sensor frame x, y, z); ``settle`` defaults to ``SETTLE`` of the posture."""
    pl = NursingPlant({**params, "ft_force_noise": force_noise, "ft_torque_noise": torque_noise})
    pl.reset(seed)
    rate = pl.p.ft_rate
    n = window_samples(window, rate, "window", "ft_rate")
    spacing = max(window_samples(sample, rate, "sample", "ft_rate"), n)
    count = int(round(seconds * rate / spacing))
    if count < 1:
        raise ValueError(f"estimation case {name}: {seconds!r} s hold no estimate "
                         f"{spacing / rate:g} s apart")
    if model is None:
        model = NursingArmModel(elbow_extension=pl.p.elbow_extension)
    posture = pl.p.posture
    pl.step(SETTLE[posture] if settle is None else settle)
    period = pl.steps_per_sample * pl.p.time_step
    times, truth, mass, cog, contacts, true_contacts = [], [], [], {}, {}, {}
    for k in range(count):
        reads = []
        for j in range(spacing):
            out = pl.step(period)
            if j >= spacing - n:
                reads.append((out, {arm: {link: pt for link, pt, _ in pl.contacts(arm)}
                                    for arm in ("left", "right")}))
        ft = {s: mean_wrench([o[f"ft_{s}"] for o, _ in reads]) for s in ("l", "r")}
        est = estimate_held_cylinder(model, posture, ft["l"], ft["r"], out["q_left"],
                                     out["q_right"], gravity=pl.p.gravity,
                                     two_point=two_point)
        if not est.valid:
            raise RuntimeError(f"estimation case {name}: no contact found at estimate {k}")
        com, points = _window_truth(name, reads, est.cog)
        times.append(pl.time)
        truth.append(com)
        mass.append(est.mass)
        for key, p in est.cog.items():
            cog.setdefault(key, []).append(p)
            contacts.setdefault(key, []).append(est.contacts[key])
            true_contacts.setdefault(key, []).append(points[key])

    def stack(d):
        return {k: np.array(v) for k, v in d.items()}
    return CaseResult(name, np.array(times), np.array(truth), stack(cog), np.array(mass),
                      stack(contacts), stack(true_contacts))


def main_cases(quick: bool, seed: int = 7, force_noise=FORCE_NOISE,
               torque_noise=TORQUE_NOISE) -> dict:
    """The main cases (``MAIN_CASES``) at one noise level; both two-point modes see the same
    noise samples."""
    seconds = 0.5 if quick else 2.0
    seeds = {"single u=0.10": seed, "single u=0.25": seed + 1}
    return {name: run_case(name, p, seconds, SAMPLE, seeds.get(name, seed + 2), force_noise,
                           torque_noise, two_point=mode)
            for name, (p, mode) in MAIN_CASES.items()}


def worst_errors(r: CaseResult) -> dict:
    """The worst estimate's CoG error (mm): max and RMS on the paper's z and on its worst
    axis, over the run's estimates."""
    errs = r.errors_mm().values()
    return {"z_max": max(float(e["max"][2]) for e in errs),
            "z_rms": max(float(e["rms"][2]) for e in errs),
            "max": max(float(e["max"].max()) for e in errs),
            "rms": max(float(e["rms"].max()) for e in errs)}


def independent_windows(name: str, params: dict, window: float, count: int, seed: int,
                        force_noise=FORCE_NOISE, torque_noise=TORQUE_NOISE,
                        two_point: str = "paper") -> CaseResult:
    """``count`` estimates, each the mean over ``window`` s of a hold of its own (a fresh
    plant, seed + k, settled as ``run_case`` settles it): posture (1) is a neutral
    equilibrium in which the cylinder creeps along the forearms (1.4 mm in the first 2 s,
    46 mm in 10 s, off the arms after about 13 s), so one long hold cannot give many long
    windows; holds of their own keep every estimate at the same time after the settle."""
    runs = [run_case(name, params, max(window, SAMPLE), SAMPLE, seed + k, force_noise,
                     torque_noise, two_point=two_point, window=window) for k in range(count)]

    def cat(key):
        return {k: np.concatenate([getattr(r, key)[k] for r in runs]) for k in runs[0].cog}
    return CaseResult(name, np.concatenate([r.times for r in runs]),
                      np.concatenate([r.truth for r in runs]), cat("cog"),
                      np.concatenate([r.mass for r in runs]), cat("contacts"),
                      cat("true_contacts"))


# The averaging windows (s) the window table runs at the headline noise (quick: the first
# three), and the independent estimates per window (one hold each).
WINDOWS = (0.0, 0.1, 0.5, 1.0, 2.0, 10.0)
WINDOW_ESTIMATES = {False: 12, True: 4}


def window_sweep(quick: bool, seed: int = 17) -> dict:
    """Per main case and window, at the headline noise: ``worst_errors`` over K
    non-overlapping windows, and the window's samples n (both two-point modes see the same
    noise samples)."""
    windows = WINDOWS[:3] if quick else WINDOWS
    K = WINDOW_ESTIMATES[quick]
    seeds = {"single u=0.10": seed, "single u=0.25": seed + 100}
    table = {}
    for name, (p, mode) in MAIN_CASES.items():
        for i, w in enumerate(windows):
            r = independent_windows(name, p, w, K, 1000 * (seeds.get(name, seed + 200) + i),
                                    two_point=mode)
            n = window_samples(w, 1.0 / SAMPLE)
            table[(name, w)] = {**worst_errors(r), "n": n, "estimates": len(r.times)}
    return table


def sqrt_law_samples(error_mm: float, n: int, target_mm: float) -> float:
    """Samples that take an error of white noise from ``error_mm`` at n samples to
    ``target_mm``: the error falls as 1/sqrt(n), so n' = n (error / target)^2."""
    return n * (error_mm / target_mm) ** 2


# N, the same std on every force channel; torque noise = 0.05 m x force noise, at a 1 s
# window (100 samples of the plant's 100 Hz). The named levels are datasheet figures (ATI's
# are resolutions, the smallest change the sensor resolves, taken here as its noise):
# the FT 300's Fx, Fy noise (above); ATI's Gamma, calibration SI-65-5 (65 N, enough for
# the 18.6 N each arm carries here), Fx, Fy resolution 1/80 N; ATI's Nano17, calibration
# SI-12-0.12 (12 N: too small for this load, the finest of ATI's strain-gauge sensors),
# Fx, Fy resolution 1/320 N (ATI's F/T model pages, www.ati-ia.com/products/ft/).
NOISE_LEVELS = (0.0, 1 / 320, 0.005, 1 / 80, 0.02, 0.05, 0.1, 0.2, 0.5, 1.2)
QUICK_NOISE_LEVELS = (0.0, 1 / 80, 0.1, 1.2)
NOISE_SENSORS = {1.2: SENSOR + " (Fx, Fy noise)",
                 1 / 80: "ATI Gamma SI-65-5 (Fx, Fy resolution 1/80 N)",
                 1 / 320: "ATI Nano17 SI-12-0.12 (Fx, Fy resolution 1/320 N)"}
NOISE_WINDOW = 1.0  # s
NOISE_ESTIMATES = {False: 10, True: 3}  # independent holds per level


def noise_sweep(quick: bool, seed: int = 11, window: float = NOISE_WINDOW) -> dict:
    """Per case and force-noise level: ``worst_errors`` of K non-overlapping estimates, each
    the mean over ``window`` s of samples."""
    levels = QUICK_NOISE_LEVELS if quick else NOISE_LEVELS
    K = NOISE_ESTIMATES[quick]
    table = {}
    for name, p in CASES.items():
        for i, sf in enumerate(levels):
            r = independent_windows(name, p, window, K, 1000 * (seed + i), sf, 0.05 * sf)
            table[(name, sf)] = worst_errors(r)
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


def summary(est: dict) -> dict:
    """The estimation results as plain numbers (mm) for ``estimation.json``: per main case and
    estimate the CoG error on the paper's axes with the headline noise and without, the
    contact errors, the window sweep and the noise sweep."""
    def errs(case):
        return {k: {"max": e["max"].tolist(), "rms": e["rms"].tolist()}
                for k, e in case.errors_mm().items()}
    return {"axes": AXES_NOTE, "sensor": SENSOR, "force_noise": FORCE_NOISE,
            "torque_noise": TORQUE_NOISE,
            "cases": {name: {"noise": errs(case), "noise_free": errs(est["noise_free"][name]),
                             "contacts": case.contact_errors_mm(),
                             "mass": [float(case.mass.mean()), float(case.mass.std())]}
                      for name, case in est["cases"].items()},
            "window_sweep": [{"case": c, "window_s": w, **v}
                             for (c, w), v in est["windows"].items()],
            "noise_window_s": NOISE_WINDOW,
            "noise_sweep": [{"case": c, "force_noise": s, **v}
                            for (c, s), v in est["noise"].items()]}
