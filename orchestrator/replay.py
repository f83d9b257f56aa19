"""``duet replay RUN_DIR``: a run as a Rerun recording (``RUN_DIR/replay.rrd``) to watch in 3D.

Open it with ``rerun RUN_DIR/replay.rrd``. On the timeline ``sim_time`` (simulation time), at
every recorded sample:

* ``world/arms/{left,right}/LINK``: both arms' collision shapes (cylinders and boxes, as the
  plant's URDF gives them), posed by the recorded joint positions;
* ``world/box``: the box at its recorded pose; ``world/reference``: the reference path
  (static) and ``world/reference_now`` the reference's point;
* ``world/table``, ``world/floor`` (static);
* ``world/forces/...``: arrows of the external force, the NESO's estimate, the force both pads
  apply as the controller measures it (from the F/T) and the MPC's desired force (at the
  box), and at each pad its force as the plant computes it, as its wrist sensor measures it
  and as the contact QP wants it, at ``FORCE_SCALE`` m per N;
* ``signals/...``: the F/T readings, the slip and the friction reserve as time series.

Frames are the recorded rows, thinned to at most ``MAX_RATE`` (50 Hz).

What a run did not record is left out (a replay needs the plant's joint positions, box pose
and the reference; ``[record]`` records them by default at 100 Hz).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from controller.spatial import quat_to_matrix

from .plots import columns, read_signals
from .run_files import RunFileError, read_toml

FORCE_SCALE = 0.05  # m per N
MAX_RATE = 50.0  # Hz: frames of a replay (the recording's rows, thinned to this at most)
STATIC = ("box/", "table/", "floor/")


def _xyzw(R: np.ndarray) -> list[float]:
    """Quaternion (x, y, z, w) of a rotation matrix."""
    t = np.trace(R)
    if t > 0:
        s = 2.0 * np.sqrt(t + 1.0)
        return [(R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s,
                0.25 * s]
    i = int(np.argmax(np.diag(R)))
    j, k = (i + 1) % 3, (i + 2) % 3
    s = 2.0 * np.sqrt(1.0 + R[i, i] - R[j, j] - R[k, k])
    q = [0.0, 0.0, 0.0, 0.0]
    q[i] = 0.25 * s
    q[j] = (R[j, i] + R[i, j]) / s
    q[k] = (R[k, i] + R[i, k]) / s
    q[3] = (R[k, j] - R[j, k]) / s
    return q


def _shape(rr, kind: str, size, T):
    center, quat = [T[:3, 3].tolist()], [rr.Quaternion(xyzw=_xyzw(T[:3, :3]))]
    if kind == "box":
        return rr.Boxes3D(half_sizes=[(np.asarray(size) / 2).tolist()], centers=center,
                          quaternions=quat)
    return rr.Cylinders3D(radii=[float(size[0])], lengths=[float(size[1])], centers=center,
                          quaternions=quat)


def write_replay(run_dir: str | Path, out: str | Path | None = None,
                 animation: bool = True) -> Path:
    """Write the run's Rerun recording (and, with ``animation``, ``replay.gif`` beside it,
    which the run's index.html shows); returns the recording's path."""
    try:
        import rerun as rr
    except ImportError:
        raise ValueError("the Rerun SDK is not installed; install the replay extra "
                         "(pip install -e '.[replay]', which make setup does)") from None

    run = Path(run_dir)
    t = read_signals(run)
    needed = {"plant.q_l": 7, "plant.q_r": 7, "plant.box_pos": 3, "plant.box_quat": 4}
    cols = {k: columns(t, k, n) for k, n in needed.items()}
    lacking = [k for k, v in cols.items() if v is None]
    if lacking:
        raise ValueError(f"{run}: the recording lacks {', '.join(lacking)}; a replay needs "
                         "the plant's joint positions and box pose (record them)")
    plant = _scene(run)
    size = np.asarray(plant.p.box_size, float)
    path = Path(out) if out else run / "replay.rrd"
    if path.is_dir():
        raise ValueError(f"{path}: is a folder, where the recording goes (move it away)")
    rec = rr.RecordingStream("duet", recording_id=f"duet-{run.name}")
    rec.save(str(path))
    time = t["time"]
    ref = columns(t, "reference.p_ref", 3)
    if ref is not None:
        rec.log("world/reference", rr.LineStrips3D([ref.tolist()]), static=True)
    for name, kind, sz, T in plant.posed_shapes():
        if name.startswith(("table/", "floor/")):
            rec.log(f"world/{name.split('/')[0]}", _shape(rr, kind, sz, T), static=True)
    forces = {"external": ("plant.external_force", "world"),
              "estimate": ("observer.f_e_world", "world"),
              "measured": ("admittance.f_measured", "box"),
              "desired": ("mpc.f_body", "box")}
    fcols = {k: (columns(t, c, 3), frame) for k, (c, frame) in forces.items()}
    pads = {s: columns(t, f"plant.pad_force_{s}", 3) for s in ("l", "r")}
    ft = {s: columns(t, f"plant.ft_{s}", 6) for s in ("l", "r")}
    want = {}  # the desired readings, from the contact QP or the EMPC
    for s in ("l", "r"):
        for c in (f"contact_qp.wrench_des_{s}", f"empc.wrench_des_{s}"):
            if columns(t, c, 6) is not None:
                want[s] = columns(t, c, 6)
                break
    series = {f"signals/ft_{s}/{i + 1}": f"plant.ft_{s}[{i + 1}]" for s in ("l", "r")
              for i in range(6)}
    series.update({f"signals/slip_{s}": f"plant.slip_{s}" for s in ("l", "r")})
    series.update({f"signals/friction_reserve_{s}": f"plant.friction_reserve_{s}"
                   for s in ("l", "r")})
    series = {e: c for e, c in series.items() if c in t}
    frames = _thin(time, MAX_RATE)
    joints = {s: _joints(t, s) for s in ("l", "r")}
    for k in frames:
        rec.set_time("sim_time", duration=float(time[k]))
        shapes = plant.posed_shapes(joints["l"][k], joints["r"][k])
        pad_at = {}
        for name, kind, sz, T in shapes:
            if name.startswith(STATIC):
                continue
            side = {"left": "left", "right": "right"}[name.split("/")[0]]
            rec.log(f"world/arms/{side}/{name.split('/')[1]}", _shape(rr, kind, sz, T))
            if name.endswith("pad_link"):
                pad_at[side[0]] = T[:3, 3]
        p = cols["plant.box_pos"][k]
        w, x, y, z = cols["plant.box_quat"][k]
        rec.log("world/box", rr.Boxes3D(half_sizes=[(size / 2).tolist()], centers=[p.tolist()],
                                        quaternions=[rr.Quaternion(xyzw=[x, y, z, w])]))
        if ref is not None:
            rec.log("world/reference_now", rr.Points3D([ref[k].tolist()], radii=[0.006]))
        R = quat_to_matrix((w, x, y, z))
        for name, (c, frame) in fcols.items():
            if c is not None:
                f = c[k] if frame == "world" else R @ c[k]
                rec.log(f"world/forces/{name}", rr.Arrows3D(origins=[p.tolist()],
                                                            vectors=[(FORCE_SCALE * f).tolist()]))
        for s, c in pads.items():
            if c is not None and s in pad_at:
                rec.log(f"world/forces/pad_{s}_plant", rr.Arrows3D(
                    origins=[pad_at[s].tolist()], vectors=[(FORCE_SCALE * c[k]).tolist()]))
            # each pad's force as the controller measures it (its wrist sensor reads the
            # box's force on the tool: the pad applies the opposite) and as the contact QP
            # wants it, both from the sensor's frame
            R_s = plant.sensor_pose(s)[:3, :3]
            for what, col in (("measured", ft.get(s)), ("desired", want.get(s))):
                if col is not None and s in pad_at:
                    rec.log(f"world/forces/pad_{s}_{what}", rr.Arrows3D(
                        origins=[pad_at[s].tolist()],
                        vectors=[(-FORCE_SCALE * (R_s @ col[k, :3])).tolist()]))
        for entity, col in series.items():
            rec.log(entity, rr.Scalars(float(t[col][k])))
    rec.flush()
    del rec
    if animation:
        write_animation(run)
    return path


def _scene(run: Path):
    """The run's plant scene (its configured parameters, without the scenario)."""
    from plant_dart.plant import Plant

    if not (run / "config.toml").exists():
        raise RunFileError(f"{run / 'config.toml'}: missing; a replay needs the run's plant "
                           "scene")
    cfg = read_toml(run / "config.toml")
    params = dict(cfg.get("components", {}).get("plant", {}).get("parameters", {}))
    params.update(cfg.get("scene", {}))  # where the arms stand ([scene])
    params.pop("seed", None)
    params["events"] = []  # the scene, not the scenario
    return Plant({k: tuple(v) if isinstance(v, list) else v for k, v in params.items()})


def _thin(time: np.ndarray, rate: float) -> list[int]:
    """Indices of the recorded rows kept at ``rate`` frames per second at most."""
    frames, last = [], -np.inf
    for k, tk in enumerate(time):
        if tk - last >= 1.0 / rate - 1e-9:
            frames.append(k)
            last = tk
    return frames


def _joints(t: dict, s: str) -> np.ndarray:
    """One arm's recorded joints: the 7 of the arm, and the pad's 5 when recorded."""
    q = columns(t, f"plant.q_{s}", 7)
    slide, tilt = columns(t, f"plant.pad_slide_{s}", 3), columns(t, f"plant.pad_tilt_{s}", 2)
    if slide is None or tilt is None:
        return q
    return np.hstack([q, slide[:, :2], tilt, slide[:, 2:]])


GIF_FPS = 5.0  # frames per second of simulation time in the animation


def write_animation(run_dir: str | Path, out: str | Path | None = None,
                    fps: float = GIF_FPS) -> Path:
    """The same scene as a small animated GIF (matplotlib, no display): the arms' links as
    their axes, the pads and the box as outlines, the reference path, the external force
    (red) and the NESO's estimate (green), one frame per 1/fps s of simulation time."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.animation import FuncAnimation, PillowWriter

    run = Path(run_dir)
    t = read_signals(run)
    q_l, q_r = columns(t, "plant.q_l", 7), columns(t, "plant.q_r", 7)
    pos, quat = columns(t, "plant.box_pos", 3), columns(t, "plant.box_quat", 4)
    if q_l is None or q_r is None or pos is None or quat is None:
        raise ValueError(f"{run}: the recording lacks the joint positions or the box pose")
    plant = _scene(run)
    half = np.asarray(plant.p.box_size, float) / 2
    j_l, j_r = _joints(t, "l"), _joints(t, "r")
    time = t["time"]
    frames = _thin(time, fps)
    ref = columns(t, "reference.p_ref", 3)
    ext, est = columns(t, "plant.external_force", 3), columns(t, "observer.f_e_world", 3)
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
    edges = [(a, b) for a in range(8) for b in range(a + 1, 8)
             if np.sum(corners[a] != corners[b]) == 1]
    fig = plt.figure(figsize=(4.2, 3.6), dpi=72)
    ax = fig.add_subplot(projection="3d")

    def draw(i):
        k = frames[i]
        ax.cla()
        ax.set_xlim(-0.1, 0.9)
        ax.set_ylim(-0.5, 0.5)
        ax.set_zlim(0.0, 0.8)
        ax.set_xlabel("x [m]", fontsize=7)
        ax.set_ylabel("y [m]", fontsize=7)
        ax.set_zlabel("z [m]", fontsize=7)
        ax.tick_params(labelsize=6)
        ax.set_title(f"t = {time[k]:.1f} s", fontsize=8)
        if ref is not None:
            ax.plot(*ref.T, "k--", lw=0.7)
        for name, kind, size, T in plant.posed_shapes(j_l[k], j_r[k]):
            if not name.startswith(("left/", "right/")):
                continue
            if kind == "cylinder":
                a = T[:3, 3] - 0.5 * size[1] * T[:3, 2]
                b = T[:3, 3] + 0.5 * size[1] * T[:3, 2]
                ax.plot(*np.stack([a, b]).T, color="C0", lw=3)
            else:
                ax.scatter(*T[:3, 3], color="C1", s=12)
        w, x, y, z = quat[k]
        pts = pos[k] + (corners * half) @ quat_to_matrix((w, x, y, z)).T
        for a, b in edges:
            ax.plot(*pts[[a, b]].T, color="0.3", lw=1)
        for f, color in ((ext, "r"), (est, "g")):
            if f is not None:
                ax.quiver(*pos[k], *(FORCE_SCALE * f[k]), color=color, lw=1.5)
        return []

    anim = FuncAnimation(fig, draw, frames=len(frames), blit=False)
    path = Path(out) if out else run / "replay.gif"
    anim.save(str(path), writer=PillowWriter(fps=10))
    plt.close(fig)
    return path
