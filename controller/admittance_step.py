"""Both arms' whole 1 kHz admittance step as one casadi Function (transport paper, eq. 21-25).

``dual_arm_step_function(chain)`` maps (state, inputs, parameters) to (next state, outputs).
Per arm k (l, r) with its base at b_k, pitched by a about the world y axis (R_b = R_y(a)),
and R_wb, p_wb the measured box pose:

    T_ws      = [R_b R_s, b_k + R_b p_s]              (forward kinematics in the base frame:
                                                       R_s, p_s, J its Jacobian)
    twist_des = X_sb [R_wb^T v_ref; 0]                (eq. 22: the box's reference twist
                                                       carried to the sensor, rigid grasp)
    eq. 23-24 on the wrench error (controller.admittance), then
    qdot      = J# [R_s v; R_s w]                     (eq. 25, damped pseudo-inverse; the
                                                       sensor twist in the base frame)
    qdot     /= max(1, max_i |qdot_i| / qdot_max_i)   (joint speed limits, direction kept)

and f_measured = -R_wb^T sum_k R_s,k f_k, the force both pads apply to the box in {b} (each
sensor reads the box's force on its tool). Every parameter is an input: tuning M, B, K
changes an input, nothing is generated again. An infinite joint speed limit means none.
``pose_ok`` is 1 when the box pose is a pose (controller.pose_checks).

Inputs:  state (24: twist_l, x_err_l, twist_r, x_err_r), q_l, q_r (7), ft_l, ft_r,
         wrench_des_l, wrench_des_r (6), v_ref (3), box_pose (7), M, B, K (6), period,
         damping_max, manipulability_threshold, velocity_limits (7), base_l, base_r (3),
         base_pitch (1).
Outputs: state_next (24), qd_l, qd_r (7), f_measured (3), manipulability (2: l, r),
         pose_ok.
"""

from __future__ import annotations

import casadi as ca

from .admittance import admittance_sx, damped_pinv_sx, speed_limited_sx
from .casadi_call import dense_function
from .kinematics import SerialChain
from .pose_checks import pose_ok_sx
from .spatial import quat_to_matrix_sx

IN_NAMES = ("state", "q_l", "q_r", "ft_l", "ft_r", "wrench_des_l", "wrench_des_r", "v_ref",
            "box_pose", "M", "B", "K", "period", "damping_max", "manipulability_threshold",
            "velocity_limits", "base_l", "base_r", "base_pitch")
OUT_NAMES = ("state_next", "qd_l", "qd_r", "f_measured", "manipulability", "pose_ok")


def _skew_sx(p):
    """Skew matrix S(p), S(p) w = p x w (transport paper, eq. 1), casadi SX."""
    return ca.vertcat(ca.horzcat(0, -p[2], p[1]), ca.horzcat(p[2], 0, -p[0]),
                      ca.horzcat(-p[1], p[0], 0))


def sensor_twist_sx(v_b, w_b, R_bs, p_bs):
    """Reference twist of the sensor frame from the box's (eq. 22), casadi SX."""
    R_sb = R_bs.T
    p_sb = -ca.mtimes(R_sb, p_bs)
    return ca.vertcat(ca.mtimes(R_sb, v_b) + ca.mtimes(ca.mtimes(_skew_sx(p_sb), R_sb), w_b),
                      ca.mtimes(R_sb, w_b))


def dual_arm_step_function(chain: SerialChain) -> ca.Function:
    """One step of the admittance component for both arms (module docstring)."""
    n = chain.dof
    shapes = {"state": 24, "q_l": n, "q_r": n, "ft_l": 6, "ft_r": 6, "wrench_des_l": 6,
              "wrench_des_r": 6, "v_ref": 3, "box_pose": 7, "M": 6, "B": 6, "K": 6,
              "period": 1, "damping_max": 1, "manipulability_threshold": 1,
              "velocity_limits": n, "base_l": 3, "base_r": 3, "base_pitch": 1}
    s = {k: ca.SX.sym(k, shapes[k]) for k in IN_NAMES}
    pose = s["box_pose"]
    R_wb, p_wb = quat_to_matrix_sx(pose[3:]), pose[:3]
    v_b = ca.mtimes(R_wb.T, s["v_ref"])
    fk = chain.casadi_function()
    c, sn = ca.cos(s["base_pitch"]), ca.sin(s["base_pitch"])
    R_b = ca.blockcat([[c, 0, sn], [0, 1, 0], [-sn, 0, c]])  # R_y(base_pitch)
    state, qd, w, f_w = [], {}, [], 0
    for k, side in enumerate("lr"):
        T, J = fk(s[f"q_{side}"])
        R_s = T[:3, :3]  # the sensor in the arm's base frame, where J is expressed
        R_ws, p_ws = ca.mtimes(R_b, R_s), s[f"base_{side}"] + ca.mtimes(R_b, T[:3, 3])
        ft = s[f"ft_{side}"]
        f_w = f_w - ca.mtimes(R_ws, ft[:3])
        R_bs = ca.mtimes(R_wb.T, R_ws)
        p_bs = ca.mtimes(R_wb.T, p_ws - p_wb)
        td = sensor_twist_sx(v_b, ca.DM.zeros(3), R_bs, p_bs)
        x = s["state"][12 * k:12 * k + 12]
        tw, xe = admittance_sx(x[:6], x[6:], ft - s[f"wrench_des_{side}"], td, s["M"],
                               s["B"], s["K"], s["period"])
        tw_base = ca.vertcat(ca.mtimes(R_s, tw[:3]), ca.mtimes(R_s, tw[3:]))
        q_dot, wk = damped_pinv_sx(J, tw_base, s["damping_max"],
                                   s["manipulability_threshold"])
        qd[side] = speed_limited_sx(q_dot, s["velocity_limits"])
        state += [tw, xe]
        w.append(wk)
    pose_ok = pose_ok_sx(pose)
    outs = [ca.vertcat(*state), qd["l"], qd["r"], ca.mtimes(R_wb.T, f_w), ca.vertcat(*w),
            pose_ok]
    return dense_function("admittance_step", [s[k] for k in IN_NAMES], outs, list(IN_NAMES),
                          list(OUT_NAMES))
