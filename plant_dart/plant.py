"""The transport plant: what an adapter (in-process or FMU) steps.

``Plant(params)`` builds the scene (:mod:`plant_dart.scene`); ``reset(seed)`` rebuilds it
and seeds the sensor noise; ``step(commands, dt)`` applies the joint velocity commands of both
arms for ``dt`` (a whole number of DART steps) and returns the outputs. Inputs and outputs are
named signals with sizes and units (``INPUTS``, ``OUTPUTS``), numpy in and out.

Pad compliance: each pad slides on a prismatic joint along its normal with a spring
k (q_rest - q) - d qdot applied as an explicit joint force every DART step. (DART's own joint
spring, integrated implicitly, passed only ~60 % of its force into a static contact in a probe
with these numbers, which breaks the slip threshold.) q_rest is set so that the spring holds
``pad_preload`` at the start.

Sensors: the wrist F/T sensors measure the tared wrench on the tool (:mod:`plant_dart.wrist`)
and the camera the box's pose; their rates, bias, noise, latency and faults are the
engine-neutral :mod:`sensors` classes', stepped here inside the plant's step with the plant's
one random generator (the encoders and F/T of the left arm, then the right's, then the
camera).

Read-out (the plant's own cost beside DART's ``world.step``). Every output is computed at
every plant step, from one read of each thing DART holds: each arm's joint positions and
velocities, the poses of the box, the pads and the sensors (as rows of floats), the sensors'
body forces, the contact list; the maths on them is scalar Python (:mod:`plant_dart.frames`:
numpy's call cost is larger than the work for 3-vectors). The ground truth that only judges a
run (:mod:`plant_dart.truth`: pad forces, slip, cone margin, friction reserve) is computed
every step too, and not at the recording rate or on access: the run's judge reads the slips,
cone margins and friction reserves at every tick (the summary's extremes and their times are
exact per tick), so they are needed every step anyway, and a lazily filled mapping would cost
more per read than the few arrays it saves. Arithmetic is kept in the order of the readable
version where a result reaches DART or a law (spring forces, pushes, F/T, encoders, camera):
those are bit for bit what it gives; the judged truth agrees with it to round-off
(tests/plant_dart/test_readout.py steps both side by side). Outputs are new arrays at every
step (a held F/T sample or camera frame stays the same array while held) that the plant never
touches afterwards.
"""

from __future__ import annotations

import copy
import math
import time

import dartpy as dart
import numpy as np

from sensors import Camera, ForceTorqueSensor

from .events import parse_events, parse_faults
from .frames import in_frame, quat_wxyz
from .kinematics import world_jacobian, world_pose
from .params import PlantParams
from .scene import ARM_JOINTS, build_world
from .truth import grip, joint_torques, pad_forces
from .viewer import collision_shapes
from .wrist import ToolWrench

SIDES = ("l", "r")
_NAMES = (("l", "left"), ("r", "right"))  # side, arm
_WORLD = dart.dynamics.Frame.World()
INPUTS = {f"qd_{s}": (7, "rad/s", f"joint velocity command, {n} arm")
          for s, n in (("l", "left"), ("r", "right"))}
OUTPUTS = {
    **{f"q_{s}": (7, "rad", "joint positions") for s in SIDES},
    **{f"qd_meas_{s}": (7, "rad/s", "joint velocities") for s in SIDES},
    **{f"ft_{s}": (6, "N|N.m", "wrist F/T wrench on the tool, sensor frame") for s in SIDES},
    "box_pose_cam": (7, "m|1", "camera: box position and quaternion (w, x, y, z), world"),
    "box_pos": (3, "m", "true box position, world"),
    "box_quat": (4, "1", "true box orientation (w, x, y, z)"),
    "box_twist": (6, "m/s|rad/s", "true box linear and angular velocity, world"),
    **{f"pad_force_{s}": (3, "N", "true force of the pad on the box, world") for s in SIDES},
    **{f"slip_{s}": (1, "mm", "box slip relative to the pad since the start") for s in SIDES},
    **{f"cone_margin_{s}": (1, "N", "mu N - |F_t| of the pad's total contact force")
       for s in SIDES},
    **{f"friction_reserve_{s}": (1, "N", "margin to slip of the pad's total force under the "
                                 "contact solver's friction model (pyramid or cone)")
       for s in SIDES},
    "dropped": (1, "1", "1 once the box slipped more than drop_slip or left the pads"),
    **{f"pad_slide_{s}": (3, "m", "pad compliance: shear x, shear y and normal slide (truth)")
       for s in SIDES},
    **{f"pad_tilt_{s}": (2, "rad", "pad compliance: tilt about x and y (truth)") for s in SIDES},
    "external_force": (3, "N", "applied disturbance force, world"),
    "added_mass": (1, "kg", "mass added to the box so far"),
    **{f"squeeze_{s}": (1, "N", "normal force of the pad on the box, max(F.n, 0) (truth)")
       for s in SIDES},
    **{f"joint_torque_{s}": (7, "N.m", "joint torques a torque-driven arm would need here: "
                             "gravity, Coriolis and the contacts, g + C - J'F (truth)")
       for s in SIDES},
}


_ARM_KEYS = {s: tuple(f"{n}_{s}" for n in ("q", "pad_slide", "pad_tilt", "qd_meas", "ft"))
             for s in SIDES}
_TRUTH_KEYS = {s: tuple(f"{n}_{s}" for n in ("pad_force", "slip", "cone_margin",
                                             "friction_reserve")) for s in SIDES}
_TRUTH_SIZES = (3, 1, 1, 1, 1) * len(SIDES) + (1, 1)  # (grip's per side), dropped, added mass
_ZERO_WRENCH = [0.0] * 6


def _split(values: list, sizes: tuple) -> list:
    """One new array of ``values``, handed out as consecutive views of the given sizes."""
    a, out, i = np.array(values), [], 0
    for n in sizes:
        out.append(a[i:i + n])
        i += n
    return out


class Plant:
    """Two velocity-commanded Gen3 arms holding the transport box in DART.

    Between steps the plant owns its DART world: the pad springs of a step start from the
    joints read at the end of the last one, so whatever moves the joints in between goes
    through :meth:`set_state` or :meth:`posed_shapes` (which make it read them anew).
    """

    inputs = INPUTS
    outputs = OUTPUTS
    dart_step_times: list | None = None  # set to [] to record each DART step's wall time

    def __init__(self, params: dict | PlantParams | None = None):
        self.p = params if isinstance(params, PlantParams) else PlantParams.from_mapping(params)
        self.force_events, self.mass_events = parse_events(self.p.events)
        self._sensors(parse_faults(self.p.events))
        self.reset(0)

    def _sensors(self, faults: list) -> None:
        """The wrist F/T sensors and the camera, with their faults (events ft_dropout,
        camera_loss)."""
        p = self.p
        self.ft_sensors = {s: ForceTorqueSensor(
            p.ft_rate, p.ft_bias, p.ft_force_noise, p.ft_torque_noise,
            [f for f in faults if f.kind == "ft_dropout" and s in f.sides]) for s in SIDES}
        self.camera = Camera(p.camera_rate, p.camera_noise, p.camera_latency,
                             [f for f in faults if f.kind == "camera_loss"])

    # -- lifecycle -------------------------------------------------------------------------
    def reset(self, seed: int = 0) -> dict:
        """Rebuild the scene at its start state; ``seed`` seeds all sensor noise."""
        h = build_world(self.p)
        self.world, self.box_bn, self.arms = h["world"], h["box_bn"], h["arms"]
        self.box_skel = h["box"]
        self.rng = np.random.default_rng(seed)
        self.time = 0.0
        self.steps = 0
        self._pad = {s: self.arms[n].getBodyNode("pad_link") for s, n in _NAMES}
        self._scale_joint_speeds()
        self._joint_limits()
        self._tool = {s: ToolWrench(self.arms[n], self.p.gravity) for s, n in _NAMES}
        self._constants()
        self._cache_frames()
        self._box_in_pad0 = {s: self._box_in_pad(s) for s in SIDES}
        self._slip = {s: (0.0, 0.0, 0.0) for s in SIDES}  # box in pad - at the start
        self._mass_added = 0.0
        self._next_mass = 0
        self.clipped = 0
        self.limit_hits = 0
        self.dropped_at = None
        for sensor in (*self.ft_sensors.values(), self.camera):
            sensor.reset()
        self._out = {}
        self._ext = np.zeros(3)
        self._commands = {n: np.zeros(12) for n in ("left", "right")}
        self._measure()
        return self.read()

    def _scale_joint_speeds(self) -> None:
        """A what-if arm: the joint speed limits times joint_velocity_scale."""
        if self.p.joint_velocity_scale == 1.0:
            return
        for sk in self.arms.values():
            for j in ARM_JOINTS:
                jt = sk.getJoint(j)
                jt.setVelocityUpperLimit(0, jt.getVelocityUpperLimit(0)
                                         * self.p.joint_velocity_scale)
                jt.setVelocityLowerLimit(0, jt.getVelocityLowerLimit(0)
                                         * self.p.joint_velocity_scale)

    def _joint_limits(self) -> None:
        """Speed limits (commands are clipped to them) and the position limits, less 1e-6
        rad, that count as a joint-limit contact."""
        joints = [self.arms["left"].getJoint(j) for j in ARM_JOINTS]
        self._vlim = np.array([jt.getVelocityUpperLimit(0) for jt in joints])
        self._vlim_list = self._vlim.tolist()
        self._vlim_min = min(self._vlim_list)
        self._qlo = [jt.getPositionLowerLimit(0) + 1e-6 for jt in joints]
        self._qhi = [jt.getPositionUpperLimit(0) - 1e-6 for jt in joints]

    def _constants(self) -> None:
        """What every step uses and the parameters fix: the pad springs' gains and rest
        positions, the box's half width."""
        p = self.p
        self._pad_rest = p.pad_preload / p.pad_stiffness
        k = [p.pad_shear_stiffness, p.pad_shear_stiffness, p.pad_tilt_stiffness,
             p.pad_tilt_stiffness, p.pad_stiffness]
        d = [p.pad_shear_damping, p.pad_shear_damping, p.pad_tilt_damping, p.pad_tilt_damping,
             p.pad_damping]
        rest = [0.0, 0.0, 0.0, 0.0, self._pad_rest]
        # (joint index, k, d, rest) of the pad's shear x, shear y, tilt x, tilt y, normal
        self._springs = [(7 + i, float(k[i]), float(d[i]), rest[i]) for i in range(5)]
        self._box_half_y = p.box_size[1] / 2.0
        self._pos = {}  # side -> joint positions read at the end of the last step
        self._joints = {}  # side -> (positions, velocities) for the next step's springs

    # -- state save and restore ------------------------------------------------------------
    def get_state(self) -> dict:
        """A copy of everything the next step depends on.

        DART: positions, velocities and accelerations of every skeleton (arms, box, table)
        and the world's time; the box's inertia (mass events change it). The plant: time and
        step counters, the random generator, the sensors' states (the camera's frame count,
        queue and held frame, each F/T sensor's count, held sample and dropout), the next
        mass event, the external force, the counters and the drop time, and the outputs.
        DART keeps no other memory between steps here: contacts are detected anew and the
        boxed LCP is solved from scratch at every step, joint commands are set at every
        substep, and the slip baselines (the box in each pad at the start) are fixed at
        reset. One memory is not DART's state proper and cannot be read: the FCL collision
        detector's broad phase, whose history changes the order of the contacts and so the
        LCP's result in the last bits. :meth:`set_state` starts a fresh detector, so
        restoring one state twice gives bit-identical continuations; against the run that
        went on from the save they agree to round-off (about 1e-11 over 1 s of the held box,
        tests/fmu/test_state.py).
        """
        world = self.world
        skels = [world.getSkeleton(i) for i in range(world.getNumSkeletons())]
        ine = self.box_bn.getInertia()
        return copy.deepcopy({
            "skeletons": [(sk.getName(), np.asarray(sk.getPositions()).copy(),
                           np.asarray(sk.getVelocities()).copy(),
                           np.asarray(sk.getAccelerations()).copy()) for sk in skels],
            "world_time": world.getTime(),
            "box_inertia": (ine.getMass(), np.asarray(ine.getLocalCOM()).copy(),
                            np.asarray(ine.getMoment()).copy()),
            "rng": self.rng.bit_generator.state,
            "time": self.time, "steps": self.steps,
            "mass_added": self._mass_added, "next_mass": self._next_mass,
            "clipped": self.clipped, "limit_hits": self.limit_hits,
            "dropped_at": self.dropped_at,
            "camera": self.camera.state(),
            "ft": {s: sensor.state() for s, sensor in self.ft_sensors.items()},
            "ext": self._ext, "commands": self._commands,
            "out": self._out,
        })

    def set_state(self, state: dict) -> None:
        """Restore a state of :meth:`get_state` (taken from this plant or one built with the
        same parameters)."""
        state = copy.deepcopy(state)
        world = self.world
        names = [world.getSkeleton(i).getName() for i in range(world.getNumSkeletons())]
        if names != [sk[0] for sk in state["skeletons"]]:
            raise ValueError(f"plant state: skeletons {[sk[0] for sk in state['skeletons']]} "
                             f"do not match this plant's {names}")
        for i, (_name, q, v, a) in enumerate(state["skeletons"]):
            sk = world.getSkeleton(i)
            sk.setPositions(q)
            sk.setVelocities(v)
            sk.setAccelerations(a)
        self._joints = {}  # the springs read the restored joints
        world.setTime(state["world_time"])
        # a fresh broad phase: the continuation of a restore does not depend on what the
        # detector saw before it (see get_state)
        world.getConstraintSolver().setCollisionDetector(dart.collision.FCLCollisionDetector())
        m, c, moment = state["box_inertia"]
        self.box_bn.setInertia(dart.dynamics.Inertia(m, c, moment))
        self.rng.bit_generator.state = state["rng"]
        self.time, self.steps = state["time"], state["steps"]
        self._mass_added, self._next_mass = state["mass_added"], state["next_mass"]
        self.clipped, self.limit_hits = state["clipped"], state["limit_hits"]
        self.dropped_at = state["dropped_at"]
        self.camera.restore(state["camera"])
        for s, sensor in self.ft_sensors.items():
            sensor.restore(state["ft"][s])
        self._ext = state["ext"]
        self._commands = state["commands"]
        self._out = state["out"]
        self._cache_frames()

    # -- stepping --------------------------------------------------------------------------
    def _check_commands(self, commands) -> list:
        """Both commands as (float array, within the speed limits), or an error naming the
        bad signal (scalar checks: every value finite, -v_max <= v <= v_max)."""
        if commands.keys() != INPUTS.keys():
            for name in INPUTS:
                if name not in commands:
                    raise ValueError(f"plant: input signal {name!r} missing")
            extra = sorted(set(commands) - set(INPUTS))
            raise ValueError(f"plant: unknown input signal(s) {', '.join(extra)}")
        out = []
        for name, (size, _u, _d) in INPUTS.items():
            v = commands[name]
            if type(v) is not np.ndarray or v.dtype != float:
                v = np.asarray(v, dtype=float)
            if v.shape != (size,):
                raise ValueError(f"plant: input signal {name!r} must have {size} values, "
                                 f"got shape {v.shape}")
            vl = v.tolist()
            if not all(map(math.isfinite, vl)):
                raise ValueError(f"plant: input signal {name!r} contains NaN or inf")
            out.append((v, max(map(abs, vl)) <= self._vlim_min or all(
                [-b <= x <= b for x, b in zip(vl, self._vlim_list, strict=True)])))
        return out

    def _dart_steps(self, dt: float | None) -> int:
        """DART steps in a plant step of ``dt`` (a whole multiple of time_step) seconds."""
        h = self.p.time_step
        if dt is None:
            return int(self.p.substeps)
        n = dt / h
        if not math.isfinite(dt) or dt <= 0 or abs(n - round(n)) > 1e-9:
            raise ValueError(f"plant: dt must be a positive multiple of time_step {h}, got {dt}")
        return int(round(n)) * int(self.p.substeps)

    def _set_velocities(self, cmd: list) -> None:
        """The joint velocity commands of both arms, clipped to the speed limits (counted)."""
        for (v, within), name in zip(cmd, ("left", "right"), strict=True):
            if not within:
                over = np.abs(v) > self._vlim
                self.clipped += int(np.count_nonzero(over))
                v = np.clip(v, -self._vlim, self._vlim)
            self._commands[name][:7] = v

    def step(self, commands: dict, dt: float | None = None) -> dict:
        """Apply the commands for ``dt`` seconds (default one step) and return the outputs."""
        cmd = self._check_commands(commands)
        n = self._dart_steps(dt)
        self._set_velocities(cmd)
        for _ in range(n):
            self._substep()
        self._measure()
        self._count_limit_hits()
        self._check_state()
        return self.read()

    def _count_limit_hits(self) -> None:
        """Joints at their position limits (within 1e-6 rad), counted once per plant step."""
        lo, hi = self._qlo, self._qhi
        for s in SIDES:
            q = self._pos[s][:7]
            self.limit_hits += sum([x <= a or x >= b for a, b, x in zip(lo, hi, q, strict=True)])

    #: bounds on the norm of an output beyond which the simulated state is broken, not a
    #: result (m, m/s and rad/s, rad, N)
    #: (the box and the wrist sensors: the arms are velocity-commanded and clipped, so a
    #: broken simulation shows there first)
    STATE_BOUNDS = {"box_pos": 100.0, "box_twist": 1e3, "ft_l": 1e5, "ft_r": 1e5}

    def _check_state(self) -> None:
        """A non-finite or out-of-bound state stops the run, naming the signal and time."""
        out = self._out
        for name, bound in self.STATE_BOUNDS.items():
            v = out[name]
            if not v.dot(v) <= bound * bound:  # the norm; NaN compares false
                raise ValueError(f"plant: the simulated state broke at t = {self.time:.6g} s: "
                                 f"{name} = {np.array2string(v, precision=4)} (bound "
                                 f"{bound:g}); the physics cannot be trusted from here")

    def _substep(self) -> None:
        """One DART step: due mass events, the disturbance force, the pad springs, the step."""
        if self._next_mass < len(self.mass_events):
            self._due_masses()
        pushed = self.force_events and self._push()
        self._pad_springs()
        if self.dart_step_times is None:
            self.world.step()
        else:
            t0 = time.perf_counter()
            self.world.step()
            self.dart_step_times.append(time.perf_counter() - t0)
        if pushed:
            self.box_bn.clearExternalForces()
        self.steps += 1
        self.time = self.steps * self.p.time_step / self.p.substeps
        self._after_step()

    def _due_masses(self) -> None:
        """Add the mass events due at the current time."""
        t = self.time
        while (self._next_mass < len(self.mass_events)
               and self.mass_events[self._next_mass].start <= t + 1e-12):
            self._add_mass(self.mass_events[self._next_mass])
            self._next_mass += 1

    def _push(self) -> bool:
        """The sum of the force events acting now on the box, world frame (box-frame ones
        rotated by R), applied at its origin; whether any acts (none: no force is set)."""
        t = self.time
        f = np.zeros(3)
        self._ext = f
        acting = [ev for ev in self.force_events if ev.start <= t < ev.start + ev.duration]
        if not acting:
            return False
        R = self._box_pose[:3, :3]
        for ev in acting:
            fe = ev.force(t)
            f += R @ fe if ev.frame == "box" else fe
        self.box_bn.setExtForce(f, np.zeros(3), False, True)
        return True

    def _pad_springs(self) -> None:
        """Pad spring and damper forces k (q_rest - q) - d qdot as joint commands."""
        gains, joints = self._springs, self._joints
        for s, name in _NAMES:
            # Commands: 7 joint velocities, then the forces of the pad's springs and dampers
            # (shear x, shear y, tilt x, tilt y, normal). DART clears them after each step.
            sk = self.arms[name]
            cmd = self._commands[name]
            q, v = joints.pop(s) if s in joints else (sk.getPositions().tolist(),
                                                     sk.getVelocities().tolist())
            cmd[7:] = [k * (r - q[i]) - d * v[i] for i, k, d, r in gains]
            sk.setCommands(cmd)

    def _add_mass(self, ev) -> None:
        """Apply a mass event: its signed point masses (a removal's are negative), and the
        running total of added mass."""
        for m, c in ev.points():
            self._add_point(m, c)
        self._mass_added = ev.total

    def _add_point(self, m: float, c: np.ndarray) -> None:
        """Combine the box with a point mass m (< 0 takes one out) at c, box frame:
        m1 = m0 + m, c1 = (m0 c0 + m c) / m1, I1 = sum_k I_k + m_k (|r_k|^2 E - r_k r_k^T) with
        r_k = c_k - c1 (the parallel-axis theorem about the new centre of mass)."""
        ine = self.box_bn.getInertia()
        m0 = ine.getMass()
        c0 = np.asarray(ine.getLocalCOM())
        m1 = m0 + m
        c1 = (m0 * c0 + m * c) / m1
        I = np.asarray(ine.getMoment())
        for mk, ck in ((m0, c0), (m, c)):
            r = ck - c1
            I = I + mk * ((r @ r) * np.eye(3) - np.outer(r, r))
        self.box_bn.setInertia(dart.dynamics.Inertia(m1, c1, I))

    def _cache_frames(self) -> None:
        """World poses of the box and the pads, read once per DART step: the box's as a 4x4
        array (it rotates box-frame pushes), and all as rows of floats."""
        self._box_pose = np.asarray(self.box_bn.getTransform(_WORLD).matrix())
        self._box_pose_rows = self._box_pose.tolist()
        self._pad_pose_rows = {s: self._pad[s].getTransform(_WORLD).matrix().tolist()
                               for s in SIDES}

    def _box_in_pad(self, s: str) -> tuple:
        """The box's origin in pad s's frame."""
        T = self._box_pose_rows
        return in_frame(self._pad_pose_rows[s], (T[0][3], T[1][3], T[2][3]))

    def _after_step(self) -> None:
        """The slips d = box in pad - at the start, and the drop: |d_xy| or d_z > drop_slip."""
        self._cache_frames()
        lim = self.p.drop_slip
        for s in SIDES:
            b, b0 = self._box_in_pad(s), self._box_in_pad0[s]
            d = (b[0] - b0[0], b[1] - b0[1], b[2] - b0[2])
            self._slip[s] = d
            if self.dropped_at is None and (math.hypot(d[0], d[1]) > lim or d[2] > lim):
                self.dropped_at = self.time

    # -- outputs ---------------------------------------------------------------------------
    def ft_reading(self, s: str) -> np.ndarray:
        """Tared wrench of the environment on the tool, sensor frame, now (no noise, bias)."""
        name = "left" if s == "l" else "right"
        return np.array(self._tool[s].wrench(self.arms[name].getPositions().tolist()))

    def read(self) -> dict:
        """All outputs at the current time (reading twice gives the same values).

        The arrays are made anew at every step (a held reading is the same array until the
        next sample) and never touched afterwards by the plant; callers that modify them
        should copy them first.
        """
        return dict(self._out)

    def _measure(self) -> None:
        """Sample every sensor and the ground truth once per plant step (seeded noise: the
        encoders and F/T of the left arm, then the right's, then the camera)."""
        out = {}
        for s, name in _NAMES:
            self._read_arm(s, self.arms[name], out)
        self._read_box(out)
        self._read_truth(out)
        self._out = out

    def _read_arm(self, s: str, sk, out: dict) -> None:
        """Encoders (seeded noise), the wrist F/T (at its rate) and the pad joints of arm s."""
        p = self.p
        k_q, k_slide, k_tilt, k_qd, k_ft = _ARM_KEYS[s]
        pos = sk.getPositions()
        q = self._pos[s] = pos.tolist()
        out[k_q] = (pos[:7] + self.rng.normal(0.0, p.encoder_noise, 7)
                    if p.encoder_noise > 0 else pos[:7])
        out[k_slide] = np.array([q[7], q[8], q[11]])  # ground truth
        out[k_tilt] = pos[9:11]
        vel = sk.getVelocities()
        out[k_qd] = vel[:7]
        self._joints[s] = (q, vel.tolist())  # what the next step's pad springs start from
        ft = self.ft_sensors[s]
        if ft.due(self.time):
            # Before the first step DART has no body forces yet: at the start the pads
            # touch the box without force, so the tared sensor reads zero.
            ft.take(self._tool[s].wrench(q) if self.steps else _ZERO_WRENCH, self.rng)
        out[k_ft] = ft.output(self.time)

    def _read_box(self, out: dict) -> None:
        """The box's true pose and twist, and the camera's frame of it."""
        T = self._box_pose_rows
        quat = quat_wxyz(T)
        pos, out["box_quat"] = _split([T[0][3], T[1][3], T[2][3], *quat], (3, 4))
        out["box_pose_cam"] = self.camera.frame(self.time, pos, quat, self.rng)
        out["box_pos"] = pos
        sv = self.box_bn.getSpatialVelocity(_WORLD, _WORLD)  # DART order: angular, linear
        out["box_twist"] = sv[[3, 4, 5, 0, 1, 2]]

    def _read_truth(self, out: dict) -> None:
        """Ground truth for judging a run (:func:`plant_dart.truth.grip` per pad), the drop,
        the applied force, the added mass, the joint torques."""
        forces = pad_forces(self.world.getLastCollisionResult().getContacts(),
                            self._box_pose_rows, self._box_half_y)
        mu, cone = self.p.mu, self.p.lcp_solver == "fbf"
        values = []
        for f, s in zip(forces, SIDES, strict=True):
            values += grip(f, self._pad_pose_rows[s], self._slip[s], mu, cone)
        values += [0.0 if self.dropped_at is None else 1.0, self._mass_added]
        arrays = _split(values, _TRUTH_SIZES)
        for i, s in enumerate(SIDES):
            out.update(zip(_TRUTH_KEYS[s], arrays[5 * i:5 * i + 4], strict=True))
        out["dropped"], out["added_mass"] = arrays[10:]
        out["external_force"] = self._ext
        for i, (s, name) in enumerate(_NAMES):
            out[f"squeeze_{s}"] = arrays[5 * i + 4]
            out[f"joint_torque_{s}"] = joint_torques(self.arms[name])

    # -- the scene for a viewer ------------------------------------------------------------
    def posed_shapes(self, q_l=None, q_r=None) -> list[tuple]:
        """The scene's collision shapes with the arms at joint positions ``q_l``, ``q_r`` (7
        each, or 12 with the pad's shear x, shear y, tilt x, tilt y and normal slide; None: as
        they are), for a viewer: (skeleton/body, kind, size, 4x4 world pose)
        with kind ``box`` (size: full extents) or ``cylinder`` (size: radius, length along
        the shape's z). It moves the arms' joints: for replaying a recording, not during a
        run (the box and the table stay where they are)."""
        for q, name in ((q_l, "left"), (q_r, "right")):
            if q is not None:
                sk = self.arms[name]
                pos = sk.getPositions()
                q = np.asarray(q, float)
                pos[:len(q)] = q  # 7 arm joints, or 12 with the pad's shear, tilt, normal
                sk.setPositions(pos)
                self._joints = {}
        return collision_shapes(self.world)

    # -- kinematics exposed for tests and the estimator -------------------------------------
    def sensor_pose(self, side: str) -> np.ndarray:
        """4x4 pose of the F/T sensor frame (the tool flange) of an arm, world frame."""
        return world_pose(self._tool[side].sensor)

    def sensor_jacobian(self, side: str) -> np.ndarray:
        """6x7 Jacobian [v; w] of the sensor frame, world frame, for the 7 arm joints."""
        return world_jacobian(self._tool[side].sensor)
