"""The estimation paper's scene: a nursing-care upper body holding a cylinder on its arms
(estimation paper, Sec. 4, Tables 1-2).

Model (the tables are garbled; each choice below is a parameter):

* World: z up, x forward, y left; the torso origin {O} at ``torso_height``. In the zero
  posture every link frame has its z axis along the arm, pointing outwards (left arm +y,
  right arm -y), so Table 1's vectors (all along z) lay the arm out sideways: shoulder A at
  0.2 m from O, then B, D, the F/T sensor S, the elbow pivot E and the flexion axis H.
  Table 1 prints the left arm's B->D as [0 0 -0.1], which breaks the left/right mirror; the
  mirrored +0.1 is used (``left_bd_sign``).
* Joints, in Table 2's order (O-A, A-B, B-D, D-S, S-E, E-H): O-A turns the arm about the
  vertical (mirrored between the arms, so +90 deg points both arms forward), A-B and S-E roll
  about the arm's axis, B-D pitches, D-S is the sensor mount (fixed), E-H is the elbow
  flexion. Section 4.2's offsets: the 10 deg of the shoulder splay both arms outwards (the
  turn O-A is 90 - 10 deg), the 30 deg of the arm add to the A-B roll.
* The forearm beyond H is a cylinder of radius 0.05 m (``arm_radius``) along H's z axis,
  ``forearm_length`` long; the other links are cylinders of the same radius.
* The F/T sensor sits on the upper arm between D and S: it reads the wrench the distal part
  (sensor, elbow, forearm) receives from the environment, tared for that part's weight, in
  the S frame (force; moment about S).

Posture (1) of Table 2 (single contact): with the rolls only orienting the frames, both
arms point straight forward, horizontal, splayed 10 deg out. The cylinder (L = 1 m,
R = 0.0825 m, 3.8 kg) lies across both forearms with its axis along y, touching each forearm
on top at distance u from H. On two horizontal cylinders it is in neutral equilibrium: it is
placed exactly above the contacts and nothing pushes it, so it stays (a push makes it roll).
Posture (2) (two-point contact) is not built yet.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

import dartpy as dart
import numpy as np

TABLE1_RIGHT = ((0, 0, -0.2), (0, 0, -0.1), (0, 0, -0.1), (0, 0, -0.11), (0, 0, -0.045),
                (0, 0, -0.07))
TABLE1_LEFT = ((0, 0, 0.2), (0, 0, 0.1), (0, 0, -0.1), (0, 0, 0.11), (0, 0, 0.045),
               (0, 0, 0.07))
TABLE2 = {1: {"left": (90, -80, 0, 0, 0, 0), "right": (90, 80, 0, 0, 0, 0)},
          2: {"left": (60, -80, 0, 0, 0, 90), "right": (60, 80, 0, 0, 0, -90)}}
LINKS = ("A", "B", "D", "S", "E", "H")


@dataclass
class NursingParams:
    """Parameters of the estimation paper's scene (defaults: its Sec. 4)."""

    posture: int = 1
    u: float = 0.10  # m, contact distance from the flexion axis origin along the forearm
    time_step: float = 1e-3
    gravity: float = 9.8  # the paper's value
    torso_height: float = 1.0
    arm_radius: float = 0.05
    forearm_length: float = 0.35
    link_mass: float = 1.0  # kg per link body (the paper gives none)
    object_mass: float = 3.8
    object_length: float = 1.0
    object_radius: float = 0.0825
    mu: float = 0.5
    shoulder_offset_deg: float = 10.0
    arm_offset_deg: float = 30.0
    left_bd_sign: float = 1.0  # +1: mirror the right arm's B->D; -1: Table 1 as printed
    ft_force_noise: float = 0.0
    ft_torque_noise: float = 0.0
    angles: dict = field(default_factory=dict)  # optional override of Table 2, per arm

    @classmethod
    def from_mapping(cls, values: dict | None) -> NursingParams:
        values = dict(values or {})
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(values) - known)
        if unknown:
            raise ValueError(f"nursing plant: unknown parameter(s) {', '.join(unknown)}")
        p = cls(**values)
        if p.posture not in (1,):
            raise ValueError(f"nursing plant: posture must be 1 (posture 2 is not built yet), "
                             f"got {p.posture!r}")
        for n in ("time_step", "gravity", "arm_radius", "forearm_length", "link_mass",
                  "object_mass", "object_length", "object_radius"):
            v = getattr(p, n)
            if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
                raise ValueError(f"nursing plant parameter {n} must be positive, got {v!r}")
        if not 0 < p.u < p.forearm_length - p.object_radius:
            raise ValueError(f"nursing plant parameter u must be in (0, forearm_length - "
                             f"object_radius), got {p.u!r}")
        if p.mu < 0:
            raise ValueError(f"nursing plant parameter mu must be >= 0, got {p.mu!r}")
        return p


def _rot(axis, deg):
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    t = math.radians(deg)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + math.sin(t) * K + (1 - math.cos(t)) * K @ K


def _iso(R, p):
    T = dart.math.Isometry3()
    T.set_rotation(np.asarray(R, float))
    T.set_translation(np.asarray(p, float))
    return T


def _cylinder_node(bn, radius, length, center_z, mu):
    shape = dart.dynamics.CylinderShape(radius, length)
    sn = bn.createShapeNode(shape)
    sn.setRelativeTransform(_iso(np.eye(3), (0.0, 0.0, center_z)))
    sn.createCollisionAspect()
    sn.createDynamicsAspect()
    sn.getDynamicsAspect().setFrictionCoeff(mu)
    return sn


class NursingPlant:
    """Both arms of the nursing-care robot holding the cylinder, stepped in DART."""

    def __init__(self, params: dict | NursingParams | None = None):
        self.p = (params if isinstance(params, NursingParams)
                  else NursingParams.from_mapping(params))
        self.reset(0)

    def _angles(self, arm: str):
        a = list(self.p.angles.get(arm, TABLE2[self.p.posture][arm]))
        mirror = 1.0 if arm == "left" else -1.0
        a[0] = a[0] - self.p.shoulder_offset_deg
        a[1] = a[1] - mirror * self.p.arm_offset_deg
        return a

    def _build_arm(self, arm: str):
        p = self.p
        side = 1.0 if arm == "left" else -1.0
        vecs = [np.array(v, float) for v in (TABLE1_LEFT if arm == "left" else TABLE1_RIGHT)]
        if arm == "left":
            vecs[2] = vecs[2] * -p.left_bd_sign  # B->D as the mirror of the right arm
        lengths = [abs(v[2]) for v in vecs]
        # Link frames: z along the arm outwards; base rotation from the world.
        R0 = _rot((1, 0, 0), -90.0 * side)  # z -> +y (left) or -y (right)
        yaw_axis = R0.T @ np.array([0.0, 0.0, -side])  # +90 deg points the arm forward
        axes = [yaw_axis, (0, 0, 1), (1, 0, 0), None, (0, 0, 1), (1, 0, 0)]
        sk = dart.dynamics.Skeleton(f"nursing_{arm}")
        parent = None
        bodies = {}
        angles = self._angles(arm)
        for i, name in enumerate(LINKS):
            offset = np.array([0.0, 0.0, lengths[i]])
            if i == 0:
                T = _iso(R0, np.array([0.0, 0.0, p.torso_height]) + R0 @ offset)
            else:
                T = _iso(np.eye(3), offset)
            if axes[i] is None:
                j, bn = sk.createWeldJointAndBodyNodePair(parent)
            else:
                j, bn = sk.createRevoluteJointAndBodyNodePair(parent)
                j.setAxis(np.asarray(axes[i], float))
                j.setActuatorType(dart.dynamics.ActuatorType.VELOCITY)
            j.setTransformFromParentBodyNode(T)
            j.setName(f"{arm}_{'OABDSE'[i]}{name}")
            bn.setName(f"{arm}_{name}")
            nxt = lengths[i + 1] if i + 1 < len(LINKS) else p.forearm_length
            inertia = dart.dynamics.Inertia()
            inertia.setMass(p.link_mass)
            inertia.setLocalCOM(np.array([0.0, 0.0, nxt / 2]))
            inertia.setMoment(dart.dynamics.CylinderShape(p.arm_radius, nxt)
                              .computeInertia(p.link_mass))
            bn.setInertia(inertia)
            bn.setGravityMode(True)
            _cylinder_node(bn, p.arm_radius, nxt, nxt / 2, p.mu)
            bodies[name] = bn
            parent = bn
        q = np.radians([a for a, ax in zip(angles, axes, strict=True) if ax is not None])
        sk.setPositions(q)
        sk.setVelocities(np.zeros(len(q)))
        return sk, bodies

    def reset(self, seed: int = 0) -> dict:
        """Build the scene: both arms in the posture and the cylinder on the forearms."""
        p = self.p
        self.rng = np.random.default_rng(seed)
        self.world = dart.simulation.World()
        self.world.setGravity(np.array([0.0, 0.0, -p.gravity]))
        self.world.setTimeStep(p.time_step)
        self.world.getConstraintSolver().setCollisionDetector(
            dart.collision.FCLCollisionDetector())
        deact = self.world.getDeactivationOptions()
        deact.mEnabled = False
        self.world.setDeactivationOptions(deact)
        self.arms, self.bodies = {}, {}
        for arm in ("left", "right"):
            sk, bodies = self._build_arm(arm)
            self.world.addSkeleton(sk)
            self.arms[arm], self.bodies[arm] = sk, bodies
        # The cylinder across both forearms, touching each on top at distance u from H.
        pts = [self.forearm_point(a, p.u) for a in ("left", "right")]
        up = np.array([0.0, 0.0, 1.0])
        centre = 0.5 * (pts[0] + pts[1]) + p.object_radius * up
        obj = dart.dynamics.Skeleton("cylinder")
        j, bn = obj.createFreeJointAndBodyNodePair()
        shape = dart.dynamics.CylinderShape(p.object_radius, p.object_length)
        sn = bn.createShapeNode(shape)
        sn.createCollisionAspect()
        sn.createDynamicsAspect()
        sn.getDynamicsAspect().setFrictionCoeff(p.mu)
        inertia = dart.dynamics.Inertia()
        inertia.setMass(p.object_mass)
        inertia.setMoment(shape.computeInertia(p.object_mass))
        bn.setInertia(inertia)
        j.setPositions(dart.dynamics.FreeJoint.convertToPositions(
            _iso(_rot((1, 0, 0), 90.0), centre)))
        self.world.addSkeleton(obj)
        self.object_bn = bn
        self.time = 0.0
        return self.read()

    def forearm_point(self, arm: str, u: float) -> np.ndarray:
        """Point on the forearm's top surface at distance u from H along its axis (world)."""
        T = np.asarray(self.bodies[arm]["H"].getWorldTransform().matrix())
        axis = T[:3, 2]
        up = np.array([0.0, 0.0, 1.0])
        radial = up - (up @ axis) * axis
        radial /= np.linalg.norm(radial)
        return T[:3, 3] + u * axis + self.p.arm_radius * radial

    def frame(self, arm: str, link: str) -> np.ndarray:
        """4x4 world pose of link frame ``link`` (one of A, B, D, S, E, H) of an arm."""
        return np.asarray(self.bodies[arm][link].getWorldTransform().matrix()).copy()

    def step(self, dt: float | None = None) -> dict:
        """Hold the posture (zero joint velocities) for dt seconds (default one step)."""
        n = 1 if dt is None else int(round(dt / self.p.time_step))
        for _ in range(n):
            for sk in self.arms.values():
                sk.setCommands(np.zeros(sk.getNumDofs()))
            self.world.step()
        self.time += n * self.p.time_step
        return self.read()

    def ft_reading(self, arm: str) -> np.ndarray:
        """Tared wrench of the environment on the distal arm (S, E, H), S frame."""
        S = self.bodies[arm]["S"]
        T = np.asarray(S.getWorldTransform().matrix())
        R, o = T[:3, :3], T[:3, 3]
        bf = np.asarray(S.getBodyForce())
        g = np.array([0.0, 0.0, -self.p.gravity])
        fg, tg = np.zeros(3), np.zeros(3)
        for name in ("S", "E", "H"):
            bn = self.bodies[arm][name]
            f = bn.getMass() * g
            fg += f
            tg += np.cross(np.asarray(bn.getCOM()) - o, f)
        return np.concatenate([-bf[3:] - R.T @ fg, -bf[:3] - R.T @ tg])

    def read(self) -> dict:
        out = {}
        for arm, s in (("left", "l"), ("right", "r")):
            ft = self.ft_reading(arm)
            if self.p.ft_force_noise > 0 or self.p.ft_torque_noise > 0:
                ft = ft + self.rng.normal(0.0, 1.0, 6) * np.repeat(
                    [self.p.ft_force_noise, self.p.ft_torque_noise], 3)
            out[f"ft_{s}"] = ft
        T = np.asarray(self.object_bn.getWorldTransform().matrix())
        out["object_pos"] = T[:3, 3].copy()
        return out
