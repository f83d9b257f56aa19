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
    return run_modes(name, params, seconds, sample, seed, force_noise, torque_noise, model,
                     settle, (two_point,), window)[two_point]


def run_modes(name: str, params: dict, seconds: float, sample: float, seed: int,
              force_noise=FORCE_NOISE, torque_noise=TORQUE_NOISE,
              model: NursingArmModel | None = None, settle: float | None = None,
              modes=("paper",), window: float = 0.0) -> dict:
    """``run_case`` for several two-point modes of one hold: mode -> CaseResult. The modes
    only differ in how the estimate reads the same wrench, so they share the plant's run
    (its samples and noise): each mode's result is the one ``run_case`` gives for it."""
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
    times, series = [], {m: ([], [], {}, {}, {}) for m in modes}
    for k in range(count):
        reads = []
        for j in range(spacing):
            out = pl.step(period)
            if j >= spacing - n:
                reads.append((out, {arm: {link: pt for link, pt, _ in pl.contacts(arm)}
                                    for arm in ("left", "right")}))
        ft = {s: mean_wrench([o[f"ft_{s}"] for o, _ in reads]) for s in ("l", "r")}
        times.append(pl.time)
        for mode, (truth, mass, cog, contacts, true_contacts) in series.items():
            est = estimate_held_cylinder(model, posture, ft["l"], ft["r"], out["q_left"],
                                         out["q_right"], gravity=pl.p.gravity,
                                         two_point=mode)
            if not est.valid:
                raise RuntimeError(f"estimation case {name}: no contact found at estimate "
                                   f"{k}")
            com, points = _window_truth(name, reads, est.cog)
            truth.append(com)
            mass.append(est.mass)
            for key, p in est.cog.items():
                cog.setdefault(key, []).append(p)
                contacts.setdefault(key, []).append(est.contacts[key])
                true_contacts.setdefault(key, []).append(points[key])

    def stack(d):
        return {k: np.array(v) for k, v in d.items()}
    return {mode: CaseResult(name, np.array(times), np.array(truth), stack(cog), np.array(mass),
                             stack(contacts), stack(true_contacts))
            for mode, (truth, mass, cog, contacts, true_contacts) in series.items()}


def shared_holds(cases: dict = MAIN_CASES) -> dict:
    """The main cases grouped by the hold they need: the first case's name of each group ->
    (plant parameters, {case name: two-point mode}); the two two-point cases share one."""
    groups = {}
    for name, (p, mode) in cases.items():
        first = next((f for f, (q, _) in groups.items() if q == p), name)
        groups.setdefault(first, (p, {}))[1][name] = mode
    return groups


def main_cases(quick: bool, seed: int = 7, force_noise=FORCE_NOISE,
               torque_noise=TORQUE_NOISE) -> dict:
    """The main cases (``MAIN_CASES``) at one noise level; both two-point modes read the
    same hold (``run_modes``)."""
    seconds = 0.5 if quick else 2.0
    seeds = {"single u=0.10": seed, "single u=0.25": seed + 1}
    out = {}
    for first, (p, names) in shared_holds().items():
        runs = run_modes(first, p, seconds, SAMPLE, seeds.get(first, seed + 2), force_noise,
                         torque_noise, modes=tuple(dict.fromkeys(names.values())))
        out.update({name: _renamed(runs[mode], name) for name, mode in names.items()})
    return {name: out[name] for name in MAIN_CASES}


def _renamed(r: CaseResult, name: str) -> CaseResult:
    return CaseResult(name, r.times, r.truth, r.cog, r.mass, r.contacts, r.true_contacts)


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
                        modes=("paper",), per_hold: int = 1) -> dict:
    """``count`` estimates, each the mean over ``window`` s of samples, ``per_hold`` of them
    (consecutive, not overlapping) from each hold of a fresh plant (seed + k for the k-th
    hold, settled as ``run_case`` settles it): mode -> CaseResult (``run_modes``). Posture
    (1) is a neutral equilibrium in which the cylinder creeps along the forearms (1.4 mm in
    the first 2 s, 46 mm in 10 s, off the arms after about 13 s), so one long hold cannot
    give many long windows; with ``per_hold`` 1 every estimate has a hold of its own and is
    taken at the same time after the settle. The noise of non-overlapping windows is
    independent either way; the truth is averaged over each window's own samples."""
    if per_hold < 1 or count < 1:
        raise ValueError(f"estimation case {name}: count {count!r} and per_hold {per_hold!r} "
                         f"must be >= 1")
    spacing = max(window, SAMPLE)
    runs = [run_modes(name, params, min(per_hold, count - k0) * spacing, SAMPLE, seed + k,
                      force_noise, torque_noise, modes=modes, window=window)
            for k, k0 in enumerate(range(0, count, per_hold))]

    def cat(mode, key):
        return {k: np.concatenate([getattr(r[mode], key)[k] for r in runs])
                for k in runs[0][mode].cog}
    return {m: CaseResult(name, np.concatenate([r[m].times for r in runs]),
                          np.concatenate([r[m].truth for r in runs]), cat(m, "cog"),
                          np.concatenate([r[m].mass for r in runs]), cat(m, "contacts"),
                          cat(m, "true_contacts"))
            for m in modes}


# The averaging windows (s) the window table runs at the headline noise, and the
# estimates per window. The full run gives each estimate a hold of its own (its windows
# reach 10 s, over which posture (1)'s cylinder creeps); the quick run takes its 4
# estimates as consecutive windows of one hold, at most 4 x 0.5 s = 2 s long (1.4 mm of
# creep), which skips 3 of 4 settles (posture (2)'s takes 1 s).
WINDOWS = (0.0, 0.1, 0.5, 1.0, 2.0, 10.0)
QUICK_WINDOWS = (0.0, 0.1, 0.5)
WINDOW_ESTIMATES = {False: 12, True: 4}
WINDOW_PER_HOLD = {False: 1, True: 4}


def window_sweep(quick: bool, seed: int = 17) -> dict:
    """Per main case and window, at the headline noise: ``worst_errors`` over K
    non-overlapping windows, the window's samples n, the estimates and the holds they come
    from (both two-point modes read the same holds)."""
    windows = QUICK_WINDOWS if quick else WINDOWS
    K, per_hold = WINDOW_ESTIMATES[quick], WINDOW_PER_HOLD[quick]
    seeds = {"single u=0.10": seed, "single u=0.25": seed + 100}
    table = {}
    for first, (p, names) in shared_holds().items():
        for i, w in enumerate(windows):
            runs = independent_windows(first, p, w, K, 1000 * (seeds.get(first, seed + 200) + i),
                                       modes=tuple(dict.fromkeys(names.values())),
                                       per_hold=per_hold)
            n = window_samples(w, 1.0 / SAMPLE)
            for name, mode in names.items():
                table[(name, w)] = {**worst_errors(runs[mode]), "n": n,
                                    "estimates": len(runs[mode].times),
                                    "holds": -(-K // per_hold)}
    return {key: table[key] for key in sorted(table, key=lambda k: (list(MAIN_CASES).index(
        k[0]), k[1]))}


# The longest still hold counted as practical when the window note says whether a window
# reaches the paper's figure: a minute of the held person (or the paper's cylinder) kept
# still in the arms. A judgement, not a measurement; the note gives every case's figure.
PRACTICAL_HOLD_S = 60.0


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
QUICK_NOISE_LEVELS = (0.0, 1 / 80, 1.2)
NOISE_SENSORS = {1.2: SENSOR + " (Fx, Fy noise)",
                 1 / 80: "ATI Gamma SI-65-5 (Fx, Fy resolution 1/80 N)",
                 1 / 320: "ATI Nano17 SI-12-0.12 (Fx, Fy resolution 1/320 N)"}
NOISE_WINDOW = 1.0  # s
# Estimates per noise level, each from a hold of its own: 10 in the full run, one in the
# quick run (its table shows the levels' order of magnitude, not their spread). Without
# noise every hold is the same (the seed only draws the noise), so that level takes one.
NOISE_ESTIMATES = {False: 10, True: 1}


def noise_sweep(quick: bool, seed: int = 11, window: float = NOISE_WINDOW) -> dict:
    """Per case and force-noise level: ``worst_errors`` of K non-overlapping estimates, each
    the mean over ``window`` s of samples, and K."""
    levels = QUICK_NOISE_LEVELS if quick else NOISE_LEVELS
    table = {}
    for name, p in CASES.items():
        for i, sf in enumerate(levels):
            K = NOISE_ESTIMATES[quick] if sf > 0 else 1
            r = independent_windows(name, p, window, K, 1000 * (seed + i), sf,
                                    0.05 * sf)["paper"]
            table[(name, sf)] = {**worst_errors(r), "estimates": K}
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
