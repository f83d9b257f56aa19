"""Grip reflex: a 1 kHz squeeze raise on the friction margin each pad measures (beyond the
transport paper, which leaves the squeeze to the 10 Hz contact QP).

Between two contact-QP updates (100 ms) a load step or a fast push can take a pad past its
friction limit before the MPC and the observer know of it. Grippers that hold unknown loads
react at the sensor's rate instead: they raise the squeeze when the measured tangential force
comes near the friction limit (slip or friction-margin feedback). This is that reaction,
per pad k, in its sensor frame (the pad's face: z into the object, x and y along it).

Measured pad force on the box (the observer's tool-inertia account, fmu/components/
observer.py): the tared reading r_k is the environment's wrench on the tool, and the tool's
mass m_t between sensor and pad moves with the box, so

    f_k = -r_k - m_t R_k' a,          n_k = f_k,z,   t_k = max(|f_k,x|, |f_k,y|)

with R_k the sensor's orientation and a the tool's acceleration (world): the admittance
makes the tool follow the reference velocity with the lag T = M / B (Table I: 5 ms), so
a = (v_ref - v_tool) / T with v_tool the lagged reference (eq. G0; the reference's own
steps, 30 mm/s at the lift's start, would otherwise read as 30 m/s^2). The reflex acts on
f_k low-passed with the time constant ``smoothing`` (5 ms): a slip builds over tens of
milliseconds, a single contact sample's spike does not. The
controller's friction model is the contact QP's pyramid |f_x|, |f_y| <= mu n (per axis), so
the pad's utilisation is rho_k = t_k / (mu n_k); the reflex acts when it comes within the
margin of the pyramid, rho_k > rho_on. The normal force that brings the pad back to rho_on is

    N_req,k = t_k / (mu rho_on)                                          (eq. G1)

and the squeeze to add on top of the QP's normal force N_qp,k (the normal component of its
desired reading, N_qp,k = -w_qp,k,z) is the same at both pads (a squeeze is an internal
force: equal and opposite, it moves nothing):

    dN* = min(max(0, max_k (N_req,k - N_qp,k)), N_max - max_k N_qp,k)    (eq. G2)

with N_max = ``grip_max``. The added squeeze follows dN* through a first-order filter, faster
on the way up than on the way back (the squeeze returns to the QP's value when the margin is
back):

    dN <- dN + k dt (dN* - dN),   k = k_up if dN* > dN else k_down       (eq. G3)

and both desired readings get dN more normal force (the pad's centre lies on the sensor's
z axis, so no moment changes), with a boost on the pad's normal-force error while the
reflex acts:

    w_k,z = w_qp,k,z - dN - g K_b max(0, N_qp,k + dN - n_k),  g = min(1, dN / 1 N)  (eq. G4)

(n_k smoothed as above).

Gain and stability. While a pad sticks, t_k is set by the load it carries, not by the
squeeze, so eq. G1 does not feed back on the normal force it asks for: the reflex is the
filter G3 on a measured signal, stable for 0 < k dt < 2 and monotone (no overshoot) for
k dt <= 1. Downstream, the admittance turns the desired normal force into a pad force
through M s^2 + B s + k_pad (Table I's M = 1, B = 200 with the pads' 5 kN/m: poles at -29 and
-171 1/s), so on its own the squeeze follows no faster than about 29 1/s: a 300 g weight
dropped in at once then slides the box 10 mm before the pads hold it. The boost of eq. G4
turns the loop into (1 + K_b) k_pad / (M s^2 + B s + (1 + K_b) k_pad), damping ratio
zeta = B / (2 sqrt(M (1 + K_b) k_pad)); K_b = 3 gives zeta = 0.71 and omega_n = 141 rad/s, the
fastest rise without more than 4 % overshoot, so K_b <= B^2 / (2 M k_pad) - 1 = 3 is the
bound (with the 5 ms smoothing's lag the loop has a little less damping than that). The boost
acts only while the reflex adds squeeze and only to press harder: an always-on boost on the
raw reading drove the pads unstable in a run without any disturbance (the plant's state broke
at 4.7 s); gated, on the smoothed reading, no run of the report did. k_up = 200 1/s (5 ms,
k_up dt = 0.2) keeps the reflex itself faster than the loop it drives. While a pad slides,
t_k = mu n_k, so N_req,k = n_k / rho_on grows with the squeeze it gets (loop gain 1 / rho_on
> 1): the squeeze rises until the pad sticks again, or up to N_max, which is the bound that
matters then. The way back needs no slowness of its own: dN* is computed from the load the
pad carries now, so it stays up as long as the load does and falls as the QP takes the load
over (its N_qp rises at its next updates, once the observer has learnt the load); k_down =
5 1/s (200 ms, two QP periods) follows it, so a transient (the transport's start, a short
push) costs little squeeze on average.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from .casadi_call import dense_function

IN_NAMES = ("dn", "v_tool", "f_l", "f_r", "wrench_qp_l", "wrench_qp_r", "ft_l", "ft_r",
            "v_ref", "R_l", "R_r", "mu", "rho_on", "k_up", "k_down", "grip_max", "tool_mass",
            "tool_lag", "smoothing", "boost", "period")
OUT_NAMES = ("dn_next", "v_tool_next", "f_l_next", "f_r_next", "wrench_des_l", "wrench_des_r",
             "utilisation", "target")


@dataclass(frozen=True)
class GripParams:
    """The reflex's friction model, margin, gains and bound (module docstring)."""

    mu: float = 0.18  # the contact QP's friction coefficient (its pyramid)
    rho_on: float = 0.8  # utilisation of the pyramid above which the reflex acts
    k_up: float = 200.0  # 1/s, rise rate of eq. G3
    k_down: float = 5.0  # 1/s, return rate of eq. G3
    grip_max: float = 80.0  # N per pad (see fmu/components/grip.py for the reason)
    tool_mass: float = 0.49  # kg between each wrist sensor and its pad
    tool_lag: float = 0.005  # s, the admittance's M / B (Table I): the tool's velocity lag
    smoothing: float = 0.005  # s, time constant of the measured pad forces' low-pass
    boost: float = 3.0  # the normal-force boost K_b of eq. G4 (<= B^2 / (2 M k_pad) - 1)
    period: float = 1e-3

    def __post_init__(self):
        for name in ("mu", "k_up", "k_down", "grip_max", "tool_lag", "smoothing", "period"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0):
                raise ValueError(f"grip {name} must be positive, got {v}")
        if not 0 < self.rho_on <= 1:
            raise ValueError(f"grip rho_on must be in (0, 1], got {self.rho_on}")
        if not (np.isfinite(self.boost) and self.boost >= 0):
            raise ValueError(f"grip boost must be >= 0, got {self.boost}")
        if not (np.isfinite(self.tool_mass) and self.tool_mass >= 0):
            raise ValueError(f"grip tool_mass must be >= 0, got {self.tool_mass}")
        for name in ("k_up", "k_down"):
            if getattr(self, name) * self.period > 1:
                raise ValueError(f"grip {name} * period must be <= 1 (a monotone eq. G3), "
                                 f"got {getattr(self, name) * self.period:g}")
        for name in ("tool_lag", "smoothing"):
            if getattr(self, name) < self.period:
                raise ValueError(f"grip {name} must be at least the period, got "
                                 f"{getattr(self, name):g} s")


def pad_force_sx(ft, R, a_tool, tool_mass):
    """The pad's force on the box in its sensor frame, f = -r - m_t R' a (casadi)."""
    return -ft[:3] - tool_mass * ca.mtimes(R.T, a_tool)


def grip_step_function() -> ca.Function:
    """One 1 kHz step of the reflex: the tool's acceleration, the smoothed pad forces and
    eq. G1-G3 for both pads (casadi)."""
    s = {n: ca.SX.sym(n, *shape) for n, shape in (
        ("dn", (1, 1)), ("v_tool", (3, 1)), ("f_l", (3, 1)), ("f_r", (3, 1)),
        ("wrench_qp_l", (6, 1)), ("wrench_qp_r", (6, 1)), ("ft_l", (6, 1)), ("ft_r", (6, 1)),
        ("v_ref", (3, 1)), ("R_l", (3, 3)), ("R_r", (3, 3)), ("mu", (1, 1)),
        ("rho_on", (1, 1)), ("k_up", (1, 1)), ("k_down", (1, 1)), ("grip_max", (1, 1)),
        ("tool_mass", (1, 1)), ("tool_lag", (1, 1)), ("smoothing", (1, 1)),
        ("boost", (1, 1)), ("period", (1, 1)))}
    dt, mu, rho = s["period"], s["mu"], s["rho_on"]
    a_tool = (s["v_ref"] - s["v_tool"]) / s["tool_lag"]  # eq. G0: the lagged reference
    v_tool = s["v_tool"] + dt * a_tool
    need, n_qp, util, smoothed, n_raw = [], [], [], [], []
    for side in ("l", "r"):
        f_now = pad_force_sx(s[f"ft_{side}"], s[f"R_{side}"], a_tool, s["tool_mass"])
        n_raw.append(f_now[2])
        f = s[f"f_{side}"] + dt / s["smoothing"] * (f_now - s[f"f_{side}"])
        smoothed.append(f)
        t = ca.fmax(ca.fabs(f[0]), ca.fabs(f[1]))
        qp = -s[f"wrench_qp_{side}"][2]
        need.append(t / (mu * rho) - qp)  # eq. G1, less what the QP gives
        n_qp.append(qp)
        util.append(t / (mu * ca.fmax(f[2], 1e-3)))
    room = s["grip_max"] - ca.fmax(n_qp[0], n_qp[1])
    target = ca.fmin(ca.fmax(0, ca.fmax(need[0], need[1])), ca.fmax(room, 0))  # eq. G2
    k = ca.if_else(target > s["dn"], s["k_up"], s["k_down"])
    dn = s["dn"] + k * dt * (target - s["dn"])  # eq. G3
    # eq. G4: the normal force asked of the admittance, with the boost on its error
    w = []
    for k, side in enumerate(("l", "r")):
        n_des = n_qp[k] + dn
        gate = ca.fmin(1, dn / 1.0)  # the boost only while the reflex adds squeeze
        extra = dn + gate * s["boost"] * ca.fmax(0, n_des - smoothed[k][2])
        w.append(s[f"wrench_qp_{side}"] - ca.vertcat(0, 0, extra, 0, 0, 0))
    outs = [dn, v_tool, *smoothed, w[0], w[1],
            ca.vertcat(*util), target]
    return dense_function("grip_step", [s[n] for n in IN_NAMES], outs, list(IN_NAMES),
                          list(OUT_NAMES))
