"""The estimation paper's scene: a nursing-care upper body holding a cylinder on its arms
(estimation paper, Sec. 4, Tables 1-2, Figs. 5-6).

Model (the tables are garbled and leave the rotation axes unnamed; each choice below is a
parameter or can be overridden with ``angles``):

* World: z up, x forward, y left; the torso origin {O} at ``torso_height``. Table 1's vectors
  are all along the link frames' z axes: from O the shoulder A lies 0.2 m out along the
  lateral axis, then B, D, the F/T sensor S, the elbow pivot E and the flexion axis H follow
  along the arm. Table 1 prints the left arm's B->D as [0 0 -0.1], which breaks the
  left/right mirror; the mirrored +0.1 is used (``left_bd_sign``).
* Joints, in Table 2's order (O-A, A-B, B-D, D-S, S-E, E-H), read so that both rows of Table 2
  give the postures the text describes:
  - O-A is the shoulder's elevation about the lateral axis (world -y for both arms): 0 hangs
    the arm down, 90 deg holds it horizontal, posture (2)'s 60 deg tilts it 30 deg below
    the horizontal, which is Fig. 6's theta_1 = 30 deg;
  - A-B turns the arm from the lateral axis towards the front (mirrored): Table 2's -80/+80
    deg point both arms forward splayed 10 deg outwards, which is the 10 deg of the shoulder
    Sec. 4.2 mentions; with it the two contacts of posture (1) at u = 0.10 m are 0.58 m
    apart, against the paper's L_RL = 0.597 m;
  - B-D and S-E roll about the arm's axis, D-S is the sensor mount (fixed);
  - E-H is the elbow's flexion (mirrored): posture (2)'s +90/-90 deg lift the forearm 60 deg
    above the horizontal, Fig. 6's theta_2 = 60 deg, so that upper arm and forearm form a
    right-angled crook under the cylinder.
  The 30 deg of the arm of Sec. 4.2 is then posture (2)'s 30 deg elevation; both offsets of
  Sec. 4.2 are kept as parameters (``shoulder_offset_deg`` adds to the splay,
  ``arm_offset_deg`` to the elevation), 0 by default because the table already has them.
* The forearm beyond H is a cylinder of radius 0.05 m (``arm_radius``) along H's z axis,
  ``forearm_length`` long; the other links are cylinders of the same radius.
* The F/T sensor sits on the upper arm between D and S: it reads the wrench the distal part
  (sensor, elbow, forearm) receives from the environment, tared for that part's weight, in
  the S frame (force; moment about S; z along the arm). It samples at ``ft_rate`` (100 Hz,
  the Robotiq FT 300's streaming rate; a whole number of the 1 kHz time steps) and holds
  each reading until the next sample, as a streaming sensor's driver does.
* The paper's own axes (its origin frame O, in which Figs. 10-17 give the centre of gravity)
  follow from the same reading (``paper_axes``): Table 1 puts the left shoulder at +0.2 m on
  O's z and the right one at -0.2 m, so the paper's z is the shoulder-to-shoulder axis
  towards the left arm, Duet's +y; Table 2's zero elevation hangs the arm along O's x, so the
  paper's x points down (Duet's -z) and its y = z x x points backwards (Duet's -x). The signs
  of x and y rest on this reading; which Duet axis each paper axis is does not.

Posture (1) (Fig. 5, single contact): both arms straight forward, horizontal. The cylinder
(L = 1 m, R = 0.0825 m, 3.8 kg) lies across both forearms with its axis along y, touching each
forearm on top at distance u from H. On two horizontal cylinders it is in neutral
equilibrium: it is placed exactly above the contacts and nothing pushes it, so it stays.

Posture (2) (Fig. 6, two-point contact): each arm cradles the cylinder in its crook, touching
it at A on the upper arm and at B on the forearm, both (R + r) tan 45 deg = 0.1325 m from the
flexion axis (the paper's eq. 30). Table 1 puts the sensor only 0.115 m before H, so A would
lie behind the sensor, where eq. 28 (F_S = F_A + F_B) cannot hold; posture (2) therefore
lengthens S->E by ``elbow_extension`` (0.06 m). The cylinder is placed where it touches both
links of both arms; the crook holds it (no rolling), u plays no part.

Collision detection is Bullet's (``collision``): FCL's cylinder-cylinder contacts, which the
transport scene does not use, made the wedged cylinder of posture (2) lock in an arbitrary
squeeze (at mu = 0.5 the forces on one arm left at 46 and 79 deg from the vertical instead
of 30 and 60) and gave one-step wrench spikes of 6 N every ~0.15 s; with Bullet the forces
match the frictionless hand statics within 0.1 % at mu = 0.5, without spikes, and the
cylinder moves less than a micrometre in 1 s.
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
DETECTORS = {"bullet": "BulletCollisionDetector", "fcl": "FCLCollisionDetector",
             "ode": "OdeCollisionDetector"}
ACTUATED = ("A", "B", "D", "E", "H")  # D-S is the sensor mount


@dataclass
class NursingParams:
    """Parameters of the estimation paper's scene (defaults: its Sec. 4)."""

    posture: int = 1  # 1: single contact (Fig. 5), 2: two-point contact (Fig. 6)
    u: float = 0.10  # m, posture (1): contact distance from the flexion axis along the forearm
    time_step: float = 1e-3
    gravity: float = 9.8  # the paper's value
    torso_height: float = 1.0
    arm_radius: float = 0.05
    forearm_length: float = 0.35
    link_mass: float = 1.0  # kg per link body (the paper gives none)
    object_mass: float = 3.8
    object_length: float = 1.0
    object_radius: float = 0.0825
    mu: float = 0.5  # arm-cylinder friction
    collision: str = "bullet"  # collision detector: "bullet", "fcl" or "ode"
    shoulder_offset_deg: float = 0.0  # added to the splay (Table 2 already has 10 deg)
    arm_offset_deg: float = 0.0  # added to the elevation below the horizontal
    left_bd_sign: float = 1.0  # +1: mirror the right arm's B->D; -1: Table 1 as printed
    elbow_extension: float | None = None  # m added to S->E; None: 0 (posture 1), 0.06 (2)
    # Sensor noise (std, white, every sample): one value for all three channels, or three
    # for the S frame's x, y, z (z along the arm), as a datasheet gives them per axis.
    ft_force_noise: float | tuple = 0.0  # N
    ft_torque_noise: float | tuple = 0.0  # N m
    # The sensor's sample rate: a reading is taken at every 1/ft_rate s (a whole number of
    # time steps) and held between; 100 Hz is the Robotiq FT 300's streaming rate.
    ft_rate: float = 100.0  # Hz
    angles: dict = field(default_factory=dict)  # optional override of Table 2, per arm

    @classmethod
    def from_mapping(cls, values: dict | None) -> NursingParams:
        values = dict(values or {})
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(values) - known)
        if unknown:
            raise ValueError(f"nursing plant: unknown parameter(s) {', '.join(unknown)}")
        p = cls(**values)
        if p.posture not in (1, 2):
            raise ValueError(f"nursing plant parameter posture must be 1 or 2, got "
                             f"{p.posture!r}")
        if p.elbow_extension is None:
            p.elbow_extension = 0.0 if p.posture == 1 else 0.06
        if p.collision not in DETECTORS:
            raise ValueError(f"nursing plant parameter collision must be one of "
                             f"{', '.join(DETECTORS)}, got {p.collision!r}")
        for n in ("time_step", "gravity", "arm_radius", "forearm_length", "link_mass",
                  "object_mass", "object_length", "object_radius"):
            v = getattr(p, n)
            if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
                raise ValueError(f"nursing plant parameter {n} must be positive, got {v!r}")
        if not 0 < p.u < p.forearm_length - p.object_radius:
            raise ValueError(f"nursing plant parameter u must be in (0, forearm_length - "
                             f"object_radius), got {p.u!r}")
        if not (isinstance(p.ft_rate, int | float) and math.isfinite(p.ft_rate)
                and p.ft_rate > 0):
            raise ValueError(f"nursing plant parameter ft_rate must be a positive rate in Hz, "
                             f"got {p.ft_rate!r}")
        steps = 1.0 / (p.ft_rate * p.time_step)
        if steps < 1 - 1e-9 or abs(steps - round(steps)) > 1e-6:
            raise ValueError(f"nursing plant parameter ft_rate must give a whole number of "
                             f"time steps ({p.time_step:g} s) per sample, got {p.ft_rate!r} Hz "
                             f"({steps:.6g} steps)")
        for n in ("mu", "elbow_extension"):
            v = getattr(p, n)
            if not (isinstance(v, int | float) and math.isfinite(v) and v >= 0):
                raise ValueError(f"nursing plant parameter {n} must be >= 0, got {v!r}")
        for n in ("ft_force_noise", "ft_torque_noise"):
            v = getattr(p, n)
            a = np.asarray(v, dtype=float) if isinstance(v, int | float | list | tuple) else None
            if a is None or a.shape not in ((), (3,)) or not np.all(np.isfinite(a) & (a >= 0)):
                raise ValueError(f"nursing plant parameter {n} must be one or three values "
                                 f">= 0 (x, y, z of the sensor frame), got {v!r}")
        for arm, a in p.angles.items():
            if arm not in ("left", "right") or len(a) != 6 or not np.all(np.isfinite(a)):
                raise ValueError(f"nursing plant parameter angles.{arm} must be 6 finite "
                                 f"angles (deg) of the left or right arm, got {a!r}")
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
    sn.setName(f"{bn.getName()}/shape")
    sn.setRelativeTransform(_iso(np.eye(3), (0.0, 0.0, center_z)))
    sn.createCollisionAspect()
    sn.createDynamicsAspect()
    sn.getDynamicsAspect().setFrictionCoeff(mu)
    return sn


def arm_layout(p: NursingParams, arm: str):
    """Link lengths, joint axes (in the link frames), base rotation and joint angles (deg) of
    one arm, as the module docstring reads Tables 1-2."""
    side = 1.0 if arm == "left" else -1.0
    vecs = [np.array(v, float) for v in (TABLE1_LEFT if arm == "left" else TABLE1_RIGHT)]
    if arm == "left":
        vecs[2] = vecs[2] * -p.left_bd_sign  # B->D as the mirror of the right arm
    lengths = [abs(v[2]) for v in vecs]
    lengths[4] += p.elbow_extension
    # Base frame at O: z along the lateral axis outwards, x down (the arm hanging).
    R0 = np.column_stack([(0, 0, -1), (-side, 0, 0), (0, side, 0)]).astype(float)
    axes = [(0, 0, -side), (0, -side, 0), (0, 0, 1), None, (0, 0, 1), (1, 0, 0)]
    a = list(p.angles.get(arm, TABLE2[p.posture][arm]))
    a[0] -= p.arm_offset_deg
    a[1] -= side * p.shoulder_offset_deg
    return lengths, axes, R0, a


def paper_axes() -> np.ndarray:
    """The paper's origin frame O in the world: columns its x, y, z (module docstring). It is
    the left arm's base frame of ``arm_layout``; ``v @ paper_axes()`` gives a world vector (or
    rows of them) on the paper's axes."""
    return arm_layout(NursingParams.from_mapping({}), "left")[2].copy()


class NursingPlant:
    """Both arms of the nursing-care robot holding the cylinder, stepped in DART."""

    def __init__(self, params: dict | NursingParams | None = None):
        self.p = (params if isinstance(params, NursingParams)
                  else NursingParams.from_mapping(params))
        self._ft_std = np.concatenate([np.broadcast_to(np.asarray(v, float), 3) for v in
                                       (self.p.ft_force_noise, self.p.ft_torque_noise)])
        self.reset(0)

    def _build_arm(self, arm: str):
        p = self.p
        lengths, axes, R0, angles = arm_layout(p, arm)
        sk = dart.dynamics.Skeleton(f"nursing_{arm}")
        parent = None
        bodies = {}
        for i, name in enumerate(LINKS):
            if i == 0:  # the elevation, about the lateral axis through O and A
                T = _iso(R0, np.array([0.0, 0.0, p.torso_height]) + R0 @ (0, 0, lengths[0]))
            elif i == 1:  # the turn forward acts at the shoulder A; B is 0.1 m along the arm
                T = _iso(np.eye(3), (0.0, 0.0, 0.0))
            else:
                T = _iso(np.eye(3), (0.0, 0.0, lengths[i]))
            if axes[i] is None:
                j, bn = sk.createWeldJointAndBodyNodePair(parent)
            else:
                j, bn = sk.createRevoluteJointAndBodyNodePair(parent)
                j.setAxis(np.asarray(axes[i], float))
                j.setActuatorType(dart.dynamics.ActuatorType.VELOCITY)
            j.setTransformFromParentBodyNode(T)
            if i == 1:
                j.setTransformFromChildBodyNode(_iso(np.eye(3), (0.0, 0.0, -lengths[1])))
            j.setName(f"{arm}_{'OABDSE'[i]}{name}")
            bn.setName(f"{arm}_{name}")
            seg = (0.0, 0.0) if i == 0 else (-lengths[1] if i == 1 else 0.0,
                                              lengths[i + 1] if i + 1 < len(LINKS)
                                              else p.forearm_length)
            length = seg[1] - seg[0]
            inertia = dart.dynamics.Inertia()
            inertia.setMass(p.link_mass)
            if length > 0:
                inertia.setLocalCOM(np.array([0.0, 0.0, 0.5 * (seg[0] + seg[1])]))
                inertia.setMoment(dart.dynamics.CylinderShape(p.arm_radius, length)
                                  .computeInertia(p.link_mass))
                _cylinder_node(bn, p.arm_radius, length, 0.5 * (seg[0] + seg[1]), p.mu)
            else:
                inertia.setMoment(1e-3 * np.eye(3))
            bn.setInertia(inertia)
            bn.setGravityMode(True)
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
            getattr(dart.collision, DETECTORS[p.collision])())
        deact = self.world.getDeactivationOptions()
        deact.mEnabled = False
        self.world.setDeactivationOptions(deact)
        self.arms, self.bodies = {}, {}
        for arm in ("left", "right"):
            sk, bodies = self._build_arm(arm)
            self.world.addSkeleton(sk)
            self.arms[arm], self.bodies[arm] = sk, bodies
        centre = self.cradle_centre() if p.posture == 2 else self._centre_on_forearms()
        obj = dart.dynamics.Skeleton("cylinder")
        j, bn = obj.createFreeJointAndBodyNodePair()
        shape = dart.dynamics.CylinderShape(p.object_radius, p.object_length)
        sn = bn.createShapeNode(shape)
        sn.setName("cylinder/shape")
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
        self._steps = 0  # DART steps since reset: the F/T's clock
        self._ft_count = 0  # F/T samples taken; sample k is due at step k * steps_per_sample
        return self.read()

    def _centre_on_forearms(self) -> np.ndarray:
        """Posture (1): the cylinder's axis above the two contacts at distance u from H."""
        pts = [self.forearm_point(a, self.p.u) for a in ("left", "right")]
        return 0.5 * (pts[0] + pts[1]) + self.p.object_radius * np.array([0.0, 0.0, 1.0])

    def link_lines(self, arm: str) -> dict:
        """Axes of the two links the cylinder rests on in posture (2): A on the upper arm
        (through E), B on the forearm (through H); (origin, unit direction), world."""
        E, H = self.frame(arm, "E"), self.frame(arm, "H")
        return {"A": (E[:3, 3], E[:3, 2]), "B": (H[:3, 3], H[:3, 2])}

    def cradle_centre(self) -> np.ndarray:
        """Posture (2): the cylinder (axis along y) touching both links of the left arm (the
        right one mirrors it): n.(c - o) = R + r for each link axis, n the unit common normal
        of the two axes pointing up."""
        y = np.array([0.0, 1.0, 0.0])
        rows, rhs = [], []
        for o, d in self.link_lines("left").values():
            n = np.cross(y, d)
            n = n / np.linalg.norm(n) * np.sign(n[2])
            rows.append(n[[0, 2]])
            rhs.append(n @ o + self.p.object_radius + self.p.arm_radius)
        x, z = np.linalg.solve(np.array(rows), np.array(rhs))
        return np.array([x, 0.0, z])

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
        self._steps += n
        return self.read()

    @property
    def steps_per_sample(self) -> int:
        """DART time steps between two F/T samples (1 / (ft_rate time_step))."""
        return round(1.0 / (self.p.ft_rate * self.p.time_step))

    def ft_samples(self, n: int) -> list[dict]:
        """Hold the posture for n F/T sample periods: the reading at each new sample."""
        out = []
        for _ in range(n):
            out.append(self.step(self.steps_per_sample * self.p.time_step))
        return out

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
        """The sensors and the truth now; the F/T readings are those of the last sample
        (taken at the first read at or after each 1/ft_rate, then held)."""
        if self._steps >= self._ft_count * self.steps_per_sample:
            self._ft_held = {}
            for arm, s in (("left", "l"), ("right", "r")):
                ft = self.ft_reading(arm)
                if np.any(self._ft_std > 0):
                    ft = ft + self.rng.normal(0.0, 1.0, 6) * self._ft_std
                self._ft_held[f"ft_{s}"] = ft
            self._ft_count = self._steps // self.steps_per_sample + 1
        out = {k: v.copy() for k, v in self._ft_held.items()}
        T = np.asarray(self.object_bn.getWorldTransform().matrix())
        out["object_pos"] = T[:3, 3].copy()
        out["object_com"] = np.asarray(self.object_bn.getCOM(), float).copy()
        for arm in ("left", "right"):
            out[f"q_{arm}"] = np.asarray(self.arms[arm].getPositions(), float).copy()
        return out

    def contacts(self, arm: str) -> list[tuple[str, np.ndarray, np.ndarray]]:
        """Ground truth of the last step: (link, point, force on the link) of every contact
        between the cylinder and the arm, world frame. The force is taken as pushing the link
        away from the cylinder's axis (contacts only push), whichever body DART lists first."""
        res = self.world.getLastCollisionResult()
        names = {bn.getName(): link for link, bn in self.bodies[arm].items()}
        T = np.asarray(self.object_bn.getWorldTransform().matrix())
        axis, c0 = T[:3, 2], T[:3, 3]  # the cylinder shape's axis is its z
        found = []
        for c in res.getContacts():
            pair = {c.collisionObject1.getShapeFrame().getName().split("/")[0],
                    c.collisionObject2.getShapeFrame().getName().split("/")[0]}
            link = [names[b] for b in pair if b in names]
            if "cylinder" not in pair or not link:
                continue
            pt, f = np.asarray(c.point, float).copy(), np.asarray(c.force, float).copy()
            radial = (pt - c0) - ((pt - c0) @ axis) * axis
            found.append((link[0], pt, f if f @ radial >= 0 else -f))
        return found
