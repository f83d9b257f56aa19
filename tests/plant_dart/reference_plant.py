"""Test-only reference: the plant's read-out as it was before the lean one was written.

Kept verbatim (imports made absolute, the class renamed) so that tests can step it beside
:class:`plant_dart.plant.Plant` with the same commands and compare every output; it reads
everything the slow, readable way from DART's API. Only what stepping and reading need is
kept: the state save and restore, the viewer's posed shapes and the sensor poses, which the
read-out never used and the plant still has, are left out, and the signal tables (INPUTS,
OUTPUTS) are the plant's. What follows is its original docstring.

The transport plant: what an adapter (in-process or FMU) steps.

``Plant(params)`` builds the scene (:mod:`plant_dart.scene`); ``reset(seed)`` rebuilds it
and seeds the sensor noise; ``step(commands, dt)`` applies the joint velocity commands of both
arms for ``dt`` (a whole number of DART steps) and returns the outputs. Inputs and outputs are
named signals with sizes and units (``INPUTS``, ``OUTPUTS``), numpy in and out.

Pad compliance: each pad slides on a prismatic joint along its normal with a spring
k (q_rest - q) - d qdot applied as an explicit joint force every DART step. (DART's own joint
spring, integrated implicitly, passed only ~60 % of its force into a static contact in a probe
with these numbers, which breaks the slip threshold.) q_rest is set so that the spring holds
``pad_preload`` at the start.

F/T sensors (sensor frame = the flange face, force then moment about its origin): the wrench
the environment exerts on the tool (sensor, pad base, pad), from the sensor link's body force
(the wrench the arm passes to it) minus the tool's own gravity, as a tared sensor reads it.
"""

from __future__ import annotations

import math
import time

import dartpy as dart
import numpy as np

from plant_dart.events import parse_events, parse_faults
from plant_dart.params import PlantParams
from plant_dart.plant import INPUTS, OUTPUTS, SIDES  # the interface, not the read-out
from plant_dart.scene import ARM_JOINTS, TOOL_LINKS, build_world

_WORLD = dart.dynamics.Frame.World()


def _cross(a, b) -> np.ndarray:
    """Cross product of two 3-vectors (numpy's cross costs ~30 us a call here)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                     a[0] * b[1] - a[1] * b[0]])


def _quat_wxyz(R: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z) of a rotation matrix (Shepperd's method)."""
    t = np.trace(R)
    if t > 0:
        s = math.sqrt(t + 1.0) * 2
        q = [0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s]
    else:
        i = int(np.argmax(np.diag(R)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = math.sqrt(1.0 + R[i, i] - R[j, j] - R[k, k]) * 2
        q = [0.0] * 4
        q[0] = (R[k, j] - R[j, k]) / s
        q[i + 1] = 0.25 * s
        q[j + 1] = (R[j, i] + R[i, j]) / s
        q[k + 1] = (R[k, i] + R[i, k]) / s
    q = np.array(q)
    return q if q[0] >= 0 else -q


class ReferencePlant:
    """Two velocity-commanded Gen3 arms holding the transport box in DART."""

    inputs = INPUTS
    outputs = OUTPUTS
    dart_step_times: list | None = None  # set to [] to record each DART step's wall time

    def __init__(self, params: dict | PlantParams | None = None):
        self.p = params if isinstance(params, PlantParams) else PlantParams.from_mapping(params)
        self.force_events, self.mass_events = parse_events(self.p.events)
        self.ft_faults = [f for f in parse_faults(self.p.events) if f.kind == "ft_dropout"]
        self.camera_faults = [f for f in parse_faults(self.p.events) if f.kind == "camera_loss"]
        self.reset(0)

    # -- lifecycle -------------------------------------------------------------------------
    def reset(self, seed: int = 0) -> dict:
        """Rebuild the scene at its start state; ``seed`` seeds all sensor noise."""
        h = build_world(self.p)
        self.world, self.box_bn, self.arms = h["world"], h["box_bn"], h["arms"]
        self.box_skel = h["box"]
        self.rng = np.random.default_rng(seed)
        self.time = 0.0
        self.steps = 0
        k = self.p.pad_stiffness
        self._pad_rest = self.p.pad_preload / k
        self._tool = {s: [self.arms[n].getBodyNode(b) for b in TOOL_LINKS]
                      for s, n in zip(SIDES, ("left", "right"), strict=True)}
        self._sensor = {s: self.arms[n].getBodyNode("ft_sensor_link")
                        for s, n in zip(SIDES, ("left", "right"), strict=True)}
        self._pad = {s: self.arms[n].getBodyNode("pad_link")
                     for s, n in zip(SIDES, ("left", "right"), strict=True)}
        if self.p.joint_velocity_scale != 1.0:  # a what-if arm: faster or slower joints
            for sk in self.arms.values():
                for j in ARM_JOINTS:
                    jt = sk.getJoint(j)
                    jt.setVelocityUpperLimit(0, jt.getVelocityUpperLimit(0)
                                             * self.p.joint_velocity_scale)
                    jt.setVelocityLowerLimit(0, jt.getVelocityLowerLimit(0)
                                             * self.p.joint_velocity_scale)
        self._vlim = np.array([self.arms["left"].getJoint(j).getVelocityUpperLimit(0)
                               for j in ARM_JOINTS])
        self._qlo = np.array([self.arms["left"].getJoint(j).getPositionLowerLimit(0)
                              for j in ARM_JOINTS])
        self._qhi = np.array([self.arms["left"].getJoint(j).getPositionUpperLimit(0)
                              for j in ARM_JOINTS])
        self._tool_mass, self._tool_mc0 = {}, {}
        for sd, name in zip(SIDES, ("left", "right"), strict=True):
            # Tool mass and first moment in the sensor frame with the pad slides at 0; the
            # slides move the shear links and the pad by (qx, 0, 0), (qx, qy, 0), (qx, qy, qz).
            T = np.asarray(self._sensor[sd].getWorldTransform().matrix())
            qs = self.arms[name].getPositions()[[7, 8, 11]]
            masses = {bn.getName(): bn.getMass() for bn in self._tool[sd]}
            mass, mc = 0.0, np.zeros(3)
            for bn in self._tool[sd]:
                c = T[:3, :3].T @ (np.asarray(bn.getCOM()) - T[:3, 3])
                mass += bn.getMass()
                mc += bn.getMass() * c
            moving = ("pad_tilt_x_link", "pad_tilt_y_link", "pad_link")
            self._slide_mass = np.array([
                masses["pad_shear_x_link"] + masses["pad_shear_y_link"]
                + sum(masses[n] for n in moving),
                masses["pad_shear_y_link"] + sum(masses[n] for n in moving),
                masses["pad_link"]])
            self._tool_mass[sd] = mass
            self._tool_mc0[sd] = mc - self._slide_mass * qs
        self._cache_frames()
        self._box_in_pad0 = {s: self._box_in_pad(s) for s in SIDES}
        self._mass_added = 0.0
        self._next_mass = 0
        self.clipped = 0
        self.limit_hits = 0
        self.dropped_at = None
        self._cam = None
        self._cam_frames = 0  # frame k is captured at the first step at or after k / rate
        self._cam_queue = []  # frames captured but not yet delivered: (deliver time, pose)
        self._ft = {}
        self._ft_held = {}  # side -> reading held through an ft_dropout
        self._out = {}
        self._ft_samples = 0
        self._pad_force = {s: np.zeros(3) for s in SIDES}
        self._ext = np.zeros(3)
        self._commands = {n: np.zeros(12) for n in ("left", "right")}
        self._contact_pairs()
        self._measure()
        return self.read()

    def _contact_pairs(self):
        self._box_half_y = self.p.box_size[1] / 2.0

    def _pad_contact_forces(self) -> dict:
        """Force of each pad on the box (world), summed over the contacts on the box's y faces.

        A contact on the box face at +y (within 2 mm of the face plane) is the left pad's, at
        -y the right pad's; its force is taken as pushing into the box (contacts only push),
        whichever body DART lists first. (Telling the bodies apart by shape name costs ~12 us
        per dartpy call.) An arm link touching a y face would be counted with the pad.
        """
        contacts = self.world.getLastCollisionResult().getContacts()
        forces = {s: np.zeros(3) for s in SIDES}
        if not contacts:
            return forces
        P = np.array([c.point for c in contacts])
        F = np.array([c.force for c in contacts])
        R, o = self._T_box[:3, :3], self._T_box[:3, 3]
        yb = (P - o) @ R[:, 1]
        fy = F @ R[:, 1]
        near = np.abs(np.abs(yb) - self._box_half_y) < 2e-3
        for s, sign in (("l", 1.0), ("r", -1.0)):
            on = near & (sign * yb > 0)
            if np.any(on):
                f = F[on]
                # The left pad pushes the box towards -y (and the right one towards +y).
                flip = np.where(-sign * fy[on] >= 0.0, 1.0, -1.0)
                forces[s] = flip @ f
        return forces

    # -- stepping --------------------------------------------------------------------------
    def _check_commands(self, commands) -> dict:
        out = {}
        for name, (size, _u, _d) in INPUTS.items():
            if name not in commands:
                raise ValueError(f"plant: input signal {name!r} missing")
            v = np.asarray(commands[name], dtype=float)
            if v.shape != (size,):
                raise ValueError(f"plant: input signal {name!r} must have {size} values, "
                                 f"got shape {v.shape}")
            if not math.isfinite(v @ v):  # NaN or inf anywhere makes the dot non-finite
                raise ValueError(f"plant: input signal {name!r} contains NaN or inf")
            out[name] = v
        if len(commands) != len(INPUTS):
            extra = sorted(set(commands) - set(INPUTS))
            raise ValueError(f"plant: unknown input signal(s) {', '.join(extra)}")
        return out

    def step(self, commands: dict, dt: float | None = None) -> dict:
        """Apply the commands for ``dt`` seconds (default one step) and return the outputs."""
        cmd = self._check_commands(commands)
        h = self.p.time_step
        n = 1 if dt is None else dt / h
        if dt is not None and (not math.isfinite(dt) or dt <= 0 or abs(n - round(n)) > 1e-9):
            raise ValueError(f"plant: dt must be a positive multiple of time_step {h}, got {dt}")
        n = int(round(n)) * int(self.p.substeps)
        for s, name in zip(SIDES, ("left", "right"), strict=True):
            v = cmd[f"qd_{s}"]
            over = np.abs(v) > self._vlim
            if np.any(over):
                self.clipped += int(np.count_nonzero(over))
                v = np.clip(v, -self._vlim, self._vlim)
            self._commands[name][:7] = v
        for _ in range(n):
            self._substep()
        for name in ("left", "right"):  # joint-limit contacts, counted once per plant step
            q = self.arms[name].getPositions()[:7]
            self.limit_hits += int(np.count_nonzero((q <= self._qlo + 1e-6)
                                                    | (q >= self._qhi - 1e-6)))
        self._measure()
        self._check_state()
        return self.read()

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
            if not v @ v <= bound * bound:  # the norm; NaN compares false
                raise ValueError(f"plant: the simulated state broke at t = {self.time:.6g} s: "
                                 f"{name} = {np.array2string(v, precision=4)} (bound "
                                 f"{bound:g}); the physics cannot be trusted from here")

    def _substep(self) -> None:
        t = self.time
        while (self._next_mass < len(self.mass_events)
               and self.mass_events[self._next_mass].start <= t + 1e-12):
            self._add_mass(self.mass_events[self._next_mass])
            self._next_mass += 1
        f = np.zeros(3)
        R = self._T_box[:3, :3]
        for ev in self.force_events:
            fe = ev.force(t)
            f += R @ fe if ev.frame == "box" else fe
        self._ext = f
        self.box_bn.setExtForce(f, np.zeros(3), False, True)
        p = self.p
        k = np.array([p.pad_shear_stiffness, p.pad_shear_stiffness, p.pad_tilt_stiffness,
                      p.pad_tilt_stiffness, p.pad_stiffness])
        d = np.array([p.pad_shear_damping, p.pad_shear_damping, p.pad_tilt_damping,
                      p.pad_tilt_damping, p.pad_damping])
        rest = np.array([0.0, 0.0, 0.0, 0.0, self._pad_rest])
        for name in ("left", "right"):
            # Commands: 7 joint velocities, then the forces of the pad's springs and dampers
            # (shear x, shear y, tilt x, tilt y, normal). DART clears them after each step.
            sk = self.arms[name]
            cmd = self._commands[name]
            cmd[7:] = k * (rest - sk.getPositions()[7:]) - d * sk.getVelocities()[7:]
            sk.setCommands(cmd)
        if self.dart_step_times is None:
            self.world.step()
        else:
            t0 = time.perf_counter()
            self.world.step()
            self.dart_step_times.append(time.perf_counter() - t0)
        self.box_bn.clearExternalForces()
        self.steps += 1
        self.time = self.steps * self.p.time_step / self.p.substeps
        self._after_step()

    def _add_mass(self, ev) -> None:
        """Add a point-like mass to the box (its inertia grows as a point mass's)."""
        ine = self.box_bn.getInertia()
        m0 = ine.getMass()
        c0 = np.asarray(ine.getLocalCOM())
        m1 = m0 + ev.mass
        c1 = (m0 * c0 + ev.mass * ev.offset) / m1
        I = np.asarray(ine.getMoment())
        for m, c in ((m0, c0), (ev.mass, ev.offset)):
            r = c - c1
            I = I + m * ((r @ r) * np.eye(3) - np.outer(r, r))
        new = dart.dynamics.Inertia(m1, c1, I)
        self.box_bn.setInertia(new)
        self._mass_added += ev.mass

    def _cache_frames(self) -> None:
        """World poses read once per step: box, pads and sensors (4x4 arrays)."""
        self._T_box = np.asarray(self.box_bn.getWorldTransform().matrix())
        self._T_pad = {s: np.asarray(self._pad[s].getWorldTransform().matrix()) for s in SIDES}
        self._T_sensor = {s: np.asarray(self._sensor[s].getWorldTransform().matrix())
                          for s in SIDES}

    def _box_in_pad(self, s: str) -> np.ndarray:
        Tp = self._T_pad[s]
        return Tp[:3, :3].T @ (self._T_box[:3, 3] - Tp[:3, 3])

    def _after_step(self) -> None:
        self._cache_frames()
        self._pad_force = self._pad_contact_forces()
        if self.dropped_at is None:
            for s in SIDES:
                d = self._box_in_pad(s) - self._box_in_pad0[s]
                if math.hypot(d[0], d[1]) > self.p.drop_slip or d[2] > self.p.drop_slip:
                    self.dropped_at = self.time

    # -- outputs ---------------------------------------------------------------------------
    def ft_reading(self, s: str) -> np.ndarray:
        """Tared wrench of the environment on the tool, sensor frame: [force; moment].

        -(wrench of the arm on the sensor link) - (tool gravity), with the tool's centre of
        mass following the pad slide.
        """
        R = self._T_sensor[s][:3, :3]
        bf = np.asarray(self._sensor[s].getBodyForce())  # DART order: moment, force
        fg = self._tool_mass[s] * (R[2] * -self.p.gravity)  # R^T (0, 0, -g) m
        name = "left" if s == "l" else "right"
        # (the pad's small tilt is neglected in the tool's centre of mass)
        mc = self._tool_mc0[s] + self._slide_mass * self.arms[name].getPositions()[[7, 8, 11]]
        tg = _cross(mc / self._tool_mass[s], fg)
        return np.concatenate([-bf[3:] - fg, -bf[:3] - tg])

    def read(self) -> dict:
        """All outputs at the current time (reading twice gives the same values).

        The arrays are made anew at every step and not touched afterwards by the plant;
        callers that modify them should copy them first.
        """
        return dict(self._out)

    def _due(self, count: int, rate: float) -> bool:
        """Whether sample ``count`` of a sensor at ``rate`` is due at the current step."""
        return self.time >= count / rate - 1e-9

    def _ft_fault(self, s: str, out: dict) -> None:
        """A wrist sensor's dropout (events ft_dropout): its last reading held, or zeros.
        The noise is drawn as without it, so the rest of the run's random stream is kept."""
        fault = next((f for f in self.ft_faults if s in f.sides and f.active(self.time)), None)
        if fault is None:
            self._ft_held.pop(s, None)
            return
        if fault.value == "zero":
            out[f"ft_{s}"] = np.zeros(6)
            return
        if s not in self._ft_held:  # the reading the controller had before the dropout
            self._ft_held[s] = self._out.get(f"ft_{s}", out[f"ft_{s}"]).copy()
        out[f"ft_{s}"] = self._ft_held[s].copy()

    def _measure(self) -> None:
        """Sample every sensor and the ground truth once per plant step (seeded noise)."""
        out = {}
        p = self.p
        sample_ft = self._due(self._ft_samples, p.ft_rate)
        if sample_ft:
            while self._due(self._ft_samples, p.ft_rate):
                self._ft_samples += 1
        for s, name in zip(SIDES, ("left", "right"), strict=True):
            sk = self.arms[name]
            pos = np.asarray(sk.getPositions())
            q = pos[:7].copy()
            if p.encoder_noise > 0:
                q = q + self.rng.normal(0.0, p.encoder_noise, 7)
            out[f"q_{s}"] = q
            out[f"pad_slide_{s}"] = pos[[7, 8, 11]]  # ground truth, for judging and viewing
            out[f"pad_tilt_{s}"] = pos[9:11].copy()
            out[f"qd_meas_{s}"] = sk.getVelocities()[:7].copy()
            if sample_ft:
                # Before the first step DART has no body forces yet: at the start the pads
                # touch the box without force, so the tared sensor reads zero.
                ft = (self.ft_reading(s) if self.steps else np.zeros(6)) + np.asarray(
                    p.ft_bias, float)
                if p.ft_force_noise > 0 or p.ft_torque_noise > 0:
                    ft = ft + self.rng.normal(0.0, 1.0, 6) * np.repeat(
                        [p.ft_force_noise, p.ft_torque_noise], 3)
                self._ft[s] = ft
            out[f"ft_{s}"] = self._ft[s].copy()
            if self.ft_faults:
                self._ft_fault(s, out)
        pos, quat = self._T_box[:3, 3].copy(), _quat_wxyz(self._T_box[:3, :3])
        # Camera: frames captured at camera_rate, each available camera_latency later; the
        # last available frame is held (the first frame is available from the start).
        if self._due(self._cam_frames, p.camera_rate):
            while self._due(self._cam_frames, p.camera_rate):
                self._cam_frames += 1
            noisy = pos + (self.rng.normal(0.0, p.camera_noise, 3) if p.camera_noise > 0
                           else 0.0)
            if not any(f.active(self.time) for f in self.camera_faults):  # else: frame lost
                self._cam_queue.append((self.time + p.camera_latency,
                                        np.concatenate([noisy, quat])))
        while self._cam_queue and (self._cam is None
                                   or self._cam_queue[0][0] <= self.time + 1e-12):
            self._cam = self._cam_queue.pop(0)[1]
        out["box_pose_cam"] = self._cam.copy()
        out["box_pos"], out["box_quat"] = pos, quat
        sv = np.asarray(self.box_bn.getSpatialVelocity(_WORLD, _WORLD))
        out["box_twist"] = np.concatenate([sv[3:], sv[:3]])
        for s in SIDES:
            f = self._pad_force[s]
            n = self._T_pad[s][:3, 2]
            fn = f @ n
            ft = np.linalg.norm(f - fn * n)
            d = self._box_in_pad(s) - self._box_in_pad0[s]
            out[f"pad_force_{s}"] = f.copy()
            out[f"slip_{s}"] = np.array([1e3 * math.hypot(d[0], d[1])])
            out[f"cone_margin_{s}"] = np.array([p.mu * max(fn, 0.0) - ft])
            if p.lcp_solver == "fbf":  # isotropic Coulomb cone
                reserve = p.mu * max(fn, 0.0) - ft
            else:  # Dantzig's boxed LCP: a pyramid, |F_t| <= mu N along each pad axis
                Tp = self._T_pad[s]
                reserve = p.mu * max(fn, 0.0) - max(abs(f @ Tp[:3, 0]), abs(f @ Tp[:3, 1]))
            out[f"friction_reserve_{s}"] = np.array([reserve])
            out[f"squeeze_{s}"] = np.array([max(fn, 0.0)])
            sk = self.arms["left" if s == "l" else "right"]
            # gravity and Coriolis read apart, less the constraints' joint forces (J'F)
            tau = sk.getGravityForces() + sk.getCoriolisForces() - sk.getConstraintForces()
            out[f"joint_torque_{s}"] = np.asarray(tau)[:7].copy()
        out["dropped"] = np.array([0.0 if self.dropped_at is None else 1.0])
        out["external_force"] = self._ext.copy()
        out["added_mass"] = np.array([self._mass_added])
        self._out = out
