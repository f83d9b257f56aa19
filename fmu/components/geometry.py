"""Grasp geometry from the controller's own arm model: sensor and pad frames in the world."""

from __future__ import annotations

import functools

import casadi as ca
import numpy as np

from controller.casadi_call import dense_function
from controller.contact_qp import (
    Grasp,
    grasp_constraints_sx,
    grasp_from_pads,
    grasp_matrix_sx,
    sensor_wrench,
)
from controller.kinematics import gen3_urdf_path, load_chain
from controller.pose_checks import inputs_refused_sx
from controller.qp import daqp_bounds_sx
from controller.spatial import quat_to_matrix, quat_to_matrix_sx

from .placement import base_pose, check_placement, pitch_matrix_sx

PAD_OFFSET = 0.0775  # m, flange face to the pad's contact face along the flange z axis


def pose(box_pose) -> np.ndarray:
    """4x4 pose from a (position, quaternion w-x-y-z) 7-vector."""
    T = np.eye(4)
    T[:3, :3] = quat_to_matrix(box_pose[3:])
    T[:3, 3] = box_pose[:3]
    return T


class ArmModels:
    """Both arms' kinematics (the controller's URDF) placed at their bases: position and
    pitch from ``placement`` (fmu.components.placement; None: the default placement)."""

    def __init__(self, placement: dict | None = None, pad_offset: float = PAD_OFFSET):
        self.chain = load_chain(gen3_urdf_path(), "base_link", "end_effector_link")
        self.kin = {s: self.chain.fast() for s in ("l", "r")}
        self.placement = check_placement("arm model", placement or {})
        self.base = {s: base_pose(self.placement, s) for s in ("l", "r")}
        self.pad_offset = pad_offset

    def sensor(self, side: str, q) -> np.ndarray:
        """4x4 world pose of the F/T sensor frame (the tool flange)."""
        T, _ = self.kin[side].evaluate(q)
        return self.base[side] @ T

    def pad(self, T_sensor: np.ndarray) -> np.ndarray:
        """4x4 world pose of the pad's contact face (z into the object)."""
        T = T_sensor.copy()
        T[:3, 3] = T_sensor[:3, 3] + self.pad_offset * T_sensor[:3, 2]
        return T


def grasp_in_box(arms: ArmModels, box_pose, q_l, q_r, pad_size) -> tuple[Grasp, dict]:
    """The grasp (pad corners, normals) in the box frame from the measured box pose and the
    joint positions, and each sensor's pose in the box frame."""
    T_bw = np.linalg.inv(pose(box_pose))
    sensors, pads = {}, []
    for s, q in (("l", q_l), ("r", q_r)):
        Ts = arms.sensor(s, q)
        sensors[s] = T_bw @ Ts
        Tp = T_bw @ arms.pad(Ts)
        pads.append((Tp[:3, 3], Tp[:3, :3]))
    return grasp_from_pads(pads, pad_size), sensors


def desired_readings(grasp: Grasp, forces, sensors: dict) -> dict:
    """Desired F/T readings of both arms from the contact forces (eq. 21, reading sign)."""
    out = {}
    for k, s in enumerate(("l", "r")):
        T_bs = sensors[s]
        R_sb = T_bs[:3, :3].T
        pts = (grasp.points[4 * k:4 * k + 4] - T_bs[:3, 3]) @ R_sb.T
        out[f"wrench_des_{s}"] = -sensor_wrench(forces[4 * k:4 * k + 4], pts, R_sb)
    return out


#: the ``geometry`` input of :func:`grasp_function`: pad size (2), the left and right arm
#: base positions (3 + 3), the pad offset (1), the bases' pitch about world y (1)
GEOMETRY_SIZE = 10


def geometry_parameters(arms: ArmModels, pad_size) -> np.ndarray:
    """The ``geometry`` input of :func:`grasp_function` for these arms and pads."""
    return np.concatenate([np.asarray(pad_size, float), arms.base["l"][:3, 3],
                           arms.base["r"][:3, 3], [arms.pad_offset],
                           [arms.placement["base_pitch"]]])


def _inverse_pose_sx(box_pose):
    """T_bw (4x4): the inverse of the box pose's T_wb, R^T and -R^T p (casadi)."""
    Rt = quat_to_matrix_sx(box_pose[3:]).T
    return ca.vertcat(ca.horzcat(Rt, -ca.mtimes(Rt, box_pose[:3])), ca.DM([[0, 0, 0, 1]]))


def _pad_sx(T_bw, fk, q, base, pitch, offset, size):
    """One pad in {b}: its corners, axes (x, y, z: rows, 4 each) and the sensor pose T_bs,
    as :meth:`ArmModels.sensor` (T_ws = T_wb T_bs with T_wb = [R_y(pitch), base]),
    :meth:`ArmModels.pad` and controller.contact_qp.pad_corners compute them (casadi)."""
    T = fk(q)[0]
    Rb = pitch_matrix_sx(pitch)
    Ts = ca.vertcat(ca.horzcat(ca.mtimes(Rb, T[:3, :3]), base + ca.mtimes(Rb, T[:3, 3])),
                    T[3, :])
    T_bs = ca.mtimes(T_bw, Ts)
    Tp = ca.vertcat(ca.horzcat(Ts[:3, :3], Ts[:3, 3] + offset * Ts[:3, 2]), Ts[3, :])
    Tp = ca.mtimes(T_bw, Tp)
    a, b = size[0] / 2, size[1] / 2
    local = ca.vertcat(ca.horzcat(a, b, 0), ca.horzcat(-a, b, 0), ca.horzcat(-a, -b, 0),
                       ca.horzcat(a, -b, 0))
    corners = ca.repmat(Tp[:3, 3].T, 4, 1) + ca.mtimes(local, Tp[:3, :3].T)
    axes = [ca.repmat(Tp[:3, k].T, 4, 1) for k in range(3)]
    return corners, axes, T_bs


def _readout_sx(corners, forces_to_sensor):
    """W (6 x 12) of one pad: its desired reading -[sum R_sb f_i; sum r_i x R_sb f_i]
    (eq. 21, reading sign) is W f for the pad's four contact forces f (casadi)."""
    T_bs = forces_to_sensor
    R_sb = T_bs[:3, :3].T
    cols = []
    for i in range(4):
        r = ca.mtimes(R_sb, corners[i, :].T - T_bs[:3, 3])
        cols.append(-ca.vertcat(R_sb, ca.mtimes(ca.skew(r), R_sb)))
    return ca.horzcat(*cols)


@functools.lru_cache(maxsize=8)
def grasp_function(reserve: bool, moment_rows: bool) -> ca.Function:
    """casadi Function from the measured box pose and joint positions to the contact QP's
    rows and the read-out: inputs f_body (3 or 6), box_pose (7), q_l, q_r (7), geometry
    (:data:`GEOMETRY_SIZE`, :func:`geometry_parameters`), friction (mu, mu_qp, f_lower,
    f_upper, reserve R); outputs G, C, lo, hi (controller.contact_qp.grasp_matrix and
    grasp_constraints of the grasp :func:`grasp_in_box` finds), W (12 x 24: the desired
    readings of both arms, :func:`desired_readings`, are W f) and ``bad`` (1 when an input
    is not finite or the quaternion not a unit one: controller.pose_checks.inputs_refused_sx)."""
    fk = ArmModels().chain.casadi_function()
    m = 6 if moment_rows else 3
    f_body, box_pose = ca.SX.sym("f_body", m), ca.SX.sym("box_pose", 7)
    q_l, q_r = ca.SX.sym("q_l", 7), ca.SX.sym("q_r", 7)
    geo, fr = ca.SX.sym("geometry", GEOMETRY_SIZE), ca.SX.sym("friction", 5)
    T_bw = _inverse_pose_sx(box_pose)
    pads = [_pad_sx(T_bw, fk, q, geo[i:i + 3], geo[9], geo[8], geo[:2])
            for q, i in ((q_l, 2), (q_r, 5))]
    points = ca.vertcat(pads[0][0], pads[1][0])
    t_o, t_t, normals = (ca.vertcat(pads[0][1][k], pads[1][1][k]) for k in range(3))
    C, lo, hi = grasp_constraints_sx(normals, t_o, t_t, fr, reserve)
    G = grasp_matrix_sx(points, moment_rows)
    W = ca.diagcat(*[_readout_sx(corners, T_bs) for corners, _, T_bs in pads])
    bad = inputs_refused_sx(box_pose, [f_body, q_l, q_r])
    stacked = [ca.vertcat(G, C).T, daqp_bounds_sx(ca.vertcat(f_body, lo)),
               daqp_bounds_sx(ca.vertcat(f_body, hi)), C.T, daqp_bounds_sx(lo),
               daqp_bounds_sx(hi)]
    return dense_function("contact_grasp", [f_body, box_pose, q_l, q_r, geo, fr],
                          [G, C, lo, hi, W, bad, *stacked],
                          ["f_body", "box_pose", "q_l", "q_r", "geometry", "friction"],
                          ["G", "C", "lo", "hi", "W", "bad", *STACKED])


#: outputs of :func:`grasp_function` in the layout DAQP takes (controller.qp.DAQPSolver):
#: A1' ([G; C] transposed, i.e. A1 in C order), its bounds with the demand for G's rows,
#: then A2' = C' and its bounds; infinite bounds as +-1e20
STACKED = ("A1t", "lo1", "hi1", "A2t", "lo2", "hi2")
