"""Generate the Kinova Gen3 7-DoF URDF from Kinova's published kinematic and inertial data.

The numbers are those of ``shared/data/kinova_gen3_7dof.md`` (Kinova's ``ros_kortex``
description). Each body is placed in its parent's frame by a position and a (w, x, y, z)
quaternion; every joint turns about the child's local z axis. Two variants are written:

* ``controller``: the controller's own model (``controller/models/kinova_gen3.urdf``):
  kinematics, inertia, limits and the tool flange;
* ``plant``: the simulated arm (``plant_dart/urdf/kinova_gen3_pad.urdf``): the same chain
  with collision cylinders along each link, a 6-axis F/T sensor welded to the flange, and the
  flat gripper pad on a prismatic joint along the tool z axis (the pad's normal compliance:
  the plant applies its spring and damper, since URDF cannot state a joint stiffness), behind
  it two light slides along the pad's x and y (its tangential compliance).

Run ``python tools/gen3_urdf.py`` to regenerate both.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

# body, position in parent, quaternion (w, x, y, z) in parent, com, inertia quat, mass,
# principal moments, symmetric joint range (None: continuous).
BODIES = [
    ("base_link", None, None, (-0.000648, -0.000166, 0.084487),
     (0.999294, 0.00139618, -0.0118387, 0.035636), 1.697,
     (0.00462407, 0.00449437, 0.00207755), None),
    ("shoulder_link", (0, 0, 0.15643), (0, 1, 0, 0), (-2.3e-05, -0.010364, -0.07336),
     (0.707051, 0.0451246, -0.0453544, 0.704263), 1.3773,
     (0.00488868, 0.00457, 0.00135132), None),
    ("half_arm_1_link", (0, 0.005375, -0.12838), (1, 1, 0, 0), (-4.4e-05, -0.09958, -0.013278),
     (0.482348, 0.516286, -0.516862, 0.483366), 1.1636,
     (0.0113017, 0.011088, 0.00102532), 2.24),
    ("half_arm_2_link", (0, -0.21038, -0.006375), (1, -1, 0, 0), (-4.4e-05, -0.006641, -0.117892),
     (0.706144, 0.0213722, -0.0209128, 0.707437), 1.1636,
     (0.0111633, 0.010932, 0.00100671), None),
    ("forearm_link", (0, 0.006375, -0.21038), (1, 1, 0, 0), (-1.8e-05, -0.075478, -0.015006),
     (0.483678, 0.515961, -0.515859, 0.483455), 0.9302,
     (0.00834839, 0.008147, 0.000598606), 2.57),
    ("spherical_wrist_1_link", (0, -0.20843, -0.006375), (1, -1, 0, 0),
     (1e-06, -0.009432, -0.063883), (0.703558, 0.0707492, -0.0707492, 0.703558), 0.6781,
     (0.00165901, 0.001596, 0.000346988), None),
    ("spherical_wrist_2_link", (0, 0.00017505, -0.10593), (1, 1, 0, 0),
     (1e-06, -0.045483, -0.00965), (0.44426, 0.550121, -0.550121, 0.44426), 0.6781,
     (0.00170087, 0.001641, 0.00035013), 2.09),
    ("bracelet_link", (0, -0.10593, -0.00017505), (1, -1, 0, 0),
     (0.000281, 0.011402, -0.029798), (0.394358, 0.596779, -0.577293, 0.393789), 0.5,
     (0.000657336, 0.000587019, 0.000320645), None),
]
EFFORT = (39, 39, 39, 39, 9, 9, 9)  # N m
VELOCITY = (1.39, 1.39, 1.39, 1.39, 1.22, 1.22, 1.22)  # rad/s
FLANGE_OFFSET = (0.0, 0.0, -0.061525)  # then a rotation of pi about x
CONTINUOUS_LIMIT = 2 * math.pi  # a continuous joint gets a wide position limit for simulators
LINK_RADIUS = 0.04  # collision cylinders of the plant variant, m

# Tool of the plant variant, along the flange's z axis (values of a Robotiq FT 300-class
# sensor and a light flat pad; parameters of the generator).
SENSOR = {"length": 0.0375, "radius": 0.0375, "mass": 0.3}
PAD_BASE = {"length": 0.02, "size": (0.08, 0.05), "mass": 0.1}
PAD = {"thickness": 0.01, "size": (0.08, 0.05), "mass": 0.05, "travel": 0.02}
SHEAR = {"mass": 0.01, "travel": 0.01}  # the pad's two tangential slides (x, then y)


def quat_to_matrix(q):
    """Rotation matrix of a (w, x, y, z) quaternion, normalised first."""
    w, x, y, z = q
    n = math.sqrt(w * w + x * x + y * y + z * z)
    w, x, y, z = w / n, x / n, y / n, z / n
    return (
        (1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)),
        (2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)),
        (2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)),
    )


def matrix_to_rpy(R):
    """URDF roll-pitch-yaw (R = Rz(yaw) Ry(pitch) Rx(roll)) of a rotation matrix."""
    pitch = math.atan2(-R[2][0], math.hypot(R[0][0], R[1][0]))
    if abs(math.cos(pitch)) < 1e-12:  # gimbal lock: put everything into roll
        return math.atan2(-R[1][2], R[1][1]), pitch, 0.0
    return math.atan2(R[2][1], R[2][2]), pitch, math.atan2(R[1][0], R[0][0])


def _f(values):
    return " ".join(repr(float(v)) + "" for v in values)


def inertia_tensor(quat, moments):
    """Inertia tensor in the body frame from principal moments and principal-axes orientation."""
    R = quat_to_matrix(quat)
    return [[sum(R[i][k] * moments[k] * R[j][k] for k in range(3)) for j in range(3)]
            for i in range(3)]


def _segment_collision(end) -> list[str]:
    """A collision cylinder from the link origin to ``end`` (the next joint, link frame)."""
    L = math.sqrt(sum(e * e for e in end))
    if L < 1e-9:
        return []
    d = [e / L for e in end]
    # Rotate z onto d: axis z x d, angle acos(d_z).
    ax = (-d[1], d[0], 0.0)
    n = math.hypot(ax[0], ax[1])
    if n < 1e-12:
        R = ((1, 0, 0), (0, 1, 0), (0, 0, 1)) if d[2] > 0 else ((1, 0, 0), (0, -1, 0), (0, 0, -1))
    else:
        ang = math.acos(max(-1.0, min(1.0, d[2])))
        half = ang / 2
        q = (math.cos(half), ax[0] / n * math.sin(half), ax[1] / n * math.sin(half), 0.0)
        R = quat_to_matrix(q)
    mid = [e / 2 for e in end]
    return ["    <collision>", f'      <origin xyz="{_f(mid)}" rpy="{_f(matrix_to_rpy(R))}"/>',
            f'      <geometry><cylinder radius="{LINK_RADIUS}" length="{L!r}"/></geometry>',
            "    </collision>"]


def _box_inertia(m, a, b, c):
    return (m * (b * b + c * c) / 12, m * (a * a + c * c) / 12, m * (a * a + b * b) / 12)


def _inertial(com, mass, I) -> list[str]:
    return ["    <inertial>", f'      <origin xyz="{_f(com)}" rpy="0 0 0"/>',
            f'      <mass value="{mass!r}"/>',
            f'      <inertia ixx="{I[0][0]!r}" ixy="{I[0][1]!r}" ixz="{I[0][2]!r}" '
            f'iyy="{I[1][1]!r}" iyz="{I[1][2]!r}" izz="{I[2][2]!r}"/>', "    </inertial>"]


def _tool_text(prefix: str) -> list[str]:
    """F/T sensor, pad base and compliant pad of the plant variant, along the flange z."""
    s, pb, pd = SENSOR, PAD_BASE, PAD
    Is = _box_inertia(s["mass"], 2 * s["radius"], 2 * s["radius"], s["length"])
    Ib = _box_inertia(pb["mass"], *pb["size"], pb["length"])
    Ip = _box_inertia(pd["mass"], *pd["size"], pd["thickness"])
    diag = lambda I: [[I[0], 0, 0], [0, I[1], 0], [0, 0, I[2]]]  # noqa: E731
    half_s, half_b, half_p = s["length"] / 2, pb["length"] / 2, pd["thickness"] / 2
    return [
        # The sensor's measuring frame is its link frame, at the flange face.
        f'  <link name="{prefix}ft_sensor_link">', *_inertial((0, 0, half_s), s["mass"], diag(Is)),
        "    <collision>", f'      <origin xyz="0 0 {half_s!r}" rpy="0 0 0"/>',
        f'      <geometry><cylinder radius="{s["radius"]}" length="{s["length"]}"/></geometry>',
        "    </collision>", "  </link>",
        f'  <joint name="{prefix}ft_sensor_mount" type="fixed">',
        f'    <parent link="{prefix}end_effector_link"/>',
        f'    <child link="{prefix}ft_sensor_link"/>', '    <origin xyz="0 0 0" rpy="0 0 0"/>',
        "  </joint>",
        f'  <link name="{prefix}pad_base_link">', *_inertial((0, 0, half_b), pb["mass"], diag(Ib)),
        "    <collision>", f'      <origin xyz="0 0 {half_b!r}" rpy="0 0 0"/>',
        f'      <geometry><box size="{pb["size"][0]} {pb["size"][1]} {pb["length"]}"/></geometry>',
        "    </collision>", "  </link>",
        f'  <joint name="{prefix}pad_base_mount" type="fixed">',
        f'    <parent link="{prefix}ft_sensor_link"/>',
        f'    <child link="{prefix}pad_base_link"/>',
        f'    <origin xyz="0 0 {s["length"]!r}" rpy="0 0 0"/>', "  </joint>",
        # The pad's frame is at the centre of its contact face; q = 0: the face is
        # `travel` beyond the pad base.
        f'  <link name="{prefix}pad_link">', *_inertial((0, 0, -half_p), pd["mass"], diag(Ip)),
        "    <collision>", f'      <origin xyz="0 0 {-half_p!r}" rpy="0 0 0"/>',
        f'      <geometry><box size="{pd["size"][0]} {pd["size"][1]} {pd["thickness"]}"/>'
        "</geometry>", "    </collision>", "  </link>",
        *_shear_text(prefix),
        f'  <joint name="{prefix}pad_slide" type="prismatic">',
        f'    <parent link="{prefix}pad_tilt_y_link"/>', f'    <child link="{prefix}pad_link"/>',
        f'    <origin xyz="0 0 {pb["length"] + pd["travel"]!r}" rpy="0 0 0"/>',
        '    <axis xyz="0 0 1"/>',
        f'    <limit lower="{-pd["travel"]!r}" upper="{pd["travel"]!r}" effort="1000" '
        'velocity="10"/>', "  </joint>"]


def _shear_text(prefix: str) -> list[str]:
    """Two light links on prismatic joints along the pad's x and y: tangential compliance."""
    m, tr = SHEAR["mass"], SHEAR["travel"]
    i = m * 1e-4
    inertia = [[i, 0, 0], [0, i, 0], [0, 0, i]]
    out = []
    joints = (("pad_shear_x", "prismatic", "pad_base_link", "pad_shear_x_link", "1 0 0", tr),
              ("pad_shear_y", "prismatic", "pad_shear_x_link", "pad_shear_y_link", "0 1 0", tr),
              ("pad_tilt_x", "revolute", "pad_shear_y_link", "pad_tilt_x_link", "1 0 0", 0.3),
              ("pad_tilt_y", "revolute", "pad_tilt_x_link", "pad_tilt_y_link", "0 1 0", 0.3))
    for joint, kind, parent, child, xyz, lim in joints:
        out += [f'  <link name="{prefix}{child}">', *_inertial((0, 0, 0), m, inertia),
                "  </link>",
                f'  <joint name="{prefix}{joint}" type="{kind}">',
                f'    <parent link="{prefix}{parent}"/>', f'    <child link="{prefix}{child}"/>',
                '    <origin xyz="0 0 0" rpy="0 0 0"/>', f'    <axis xyz="{xyz}"/>',
                f'    <limit lower="{-lim!r}" upper="{lim!r}" effort="1000" velocity="10"/>',
                "  </joint>"]
    return out


def urdf_text(prefix: str = "", plant: bool = False) -> str:
    """The URDF of one Gen3 arm (link names prefixed by ``prefix``); ``plant`` adds the tool."""
    out = ['<?xml version="1.0"?>',
           "<!-- Generated by tools/gen3_urdf.py from Kinova's published Gen3 7-DoF data. -->",
           f'<robot name="{prefix}kinova_gen3">']
    ends = [b[1] for b in BODIES[1:]] + [FLANGE_OFFSET]
    for (name, _pos, _quat, com, iquat, mass, moments, _rng), end in zip(BODIES, ends,
                                                                          strict=True):
        I = inertia_tensor(iquat, moments)
        out += [f'  <link name="{prefix}{name}">', *_inertial(com, mass, I)]
        if plant:
            out += _segment_collision(end)
        out += ["  </link>"]
    for i, (name, pos, quat, *_rest, rng) in enumerate(BODIES[1:], start=1):
        parent = BODIES[i - 1][0]
        rpy = matrix_to_rpy(quat_to_matrix(quat))
        lim = rng if rng is not None else CONTINUOUS_LIMIT
        out += [f'  <joint name="{prefix}joint_{i}" type="revolute">',
                f'    <parent link="{prefix}{parent}"/>', f'    <child link="{prefix}{name}"/>',
                f'    <origin xyz="{_f(pos)}" rpy="{_f(rpy)}"/>', '    <axis xyz="0 0 1"/>',
                f'    <limit lower="{-lim!r}" upper="{lim!r}" effort="{EFFORT[i - 1]}" '
                f'velocity="{VELOCITY[i - 1]}"/>',
                "  </joint>"]
    out += [f'  <link name="{prefix}end_effector_link"/>',
            f'  <joint name="{prefix}end_effector" type="fixed">',
            f'    <parent link="{prefix}bracelet_link"/>',
            f'    <child link="{prefix}end_effector_link"/>',
            f'    <origin xyz="{_f(FLANGE_OFFSET)}" rpy="{math.pi!r} 0.0 0.0"/>',
            "  </joint>"]
    if plant:
        out += _tool_text(prefix)
    out += ["</robot>", ""]
    return "\n".join(out)


def main(argv=None) -> None:
    root = Path(__file__).resolve().parent.parent
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--root", type=Path, default=root, help="repository root")
    args = p.parse_args(argv)
    for rel, plant in (("controller/models/kinova_gen3.urdf", False),
                       ("plant_dart/urdf/kinova_gen3_pad.urdf", True)):
        out = args.root / rel
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(urdf_text(plant=plant))
        print(f"wrote {out}")


if __name__ == "__main__":
    main()
