"""Plots, CSV export and real-time pacing of a run."""

import json
import time

import pyarrow.csv as pacsv
import pyarrow.parquet as pq

from orchestrator.cli import main
from orchestrator.config import load
from orchestrator.plots import PLOTTED, plot_run
from orchestrator.recorder import read_recording
from orchestrator.run import run

from .test_config import EXP_A


def test_plots_index_and_csv(tmp_path):
    cfg = load(EXP_A, overrides=["simulation.stop_time=0.3"])
    run(cfg, tmp_path, progress=False, csv=True)
    files = plot_run(tmp_path)
    names = {f.name for f in files}
    assert {"position.png", "external_force.png", "contact_forces.png", "ft_sensors.png",
            "slip.png", "timing.png", "index.html"} <= names
    for f in files:
        assert f.stat().st_size > 1000
    assert "held" in (tmp_path / "index.html").read_text()
    a = pq.read_table(tmp_path / "signals.parquet")
    b = pacsv.read_csv(tmp_path / "signals.csv")
    assert a.num_rows == b.num_rows
    assert [c.rsplit(" [", 1)[0] for c in b.column_names] == a.column_names  # "name [unit]"
    # duet plot reads only what it draws: the same values as in the whole table
    part = read_recording(tmp_path, ["plant.box_pos", "plant.slip_l"])
    assert part.column_names == ["time", "plant.box_pos[1]", "plant.box_pos[2]",
                                 "plant.box_pos[3]", "plant.slip_l"]
    for c in part.column_names:
        assert part[c].equals(a[c])
    assert set(PLOTTED) <= {n.split("[")[0] for n in a.column_names}


def test_realtime_paces_to_the_wall_clock(tmp_path):
    cfg = load(EXP_A, mode="ac", overrides=["simulation.stop_time=0.2"])
    t = time.perf_counter()
    s = run(cfg, tmp_path, progress=False, realtime=True)
    assert time.perf_counter() - t >= 0.2
    assert set(s["realtime"]) >= {"late_ticks", "jitter_us_p99", "jitter_us_max"}


def test_plot_of_a_folder_without_a_run_exits_2(tmp_path, capsys):
    assert main(["plot", str(tmp_path)]) == 2
    assert "no signals.parquet" in capsys.readouterr().err


def test_cli_run_writes_everything(tmp_path):
    out = tmp_path / "r"
    code = main(["run", str(EXP_A), "--mode", "ac", "--set", "simulation.stop_time=0.1",
                 "--out", str(out), "--no-progress"])
    assert code == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["components"]["plant"]["calls"] == 100
    assert (out / "index.html").exists()


def test_progress_off_a_terminal_is_a_line_at_most_every_5_s(monkeypatch):
    import io

    from orchestrator import progress

    clock = [0.0]
    monkeypatch.setattr(progress.time, "monotonic", lambda: clock[0])
    out = io.StringIO()
    p = progress.Progress(100, "duet run", "tick", stream=out)
    for k in range(100):
        clock[0] = k * 0.1  # 10 s of wall time in all
        p.postfix(t=f"{k}")
        p.update(1)
    p.close()
    lines = out.getvalue().splitlines()
    assert len(lines) == 2  # at 5.0 s, then none before 10 s: the closing line at the end
    assert lines[0].startswith("duet run: 51 % (51 of 100 ticks), t=50")
    assert lines[-1].startswith("duet run: 100 % (100 of 100 ticks)")


def test_every_argument_of_every_command_has_help():
    import argparse

    from orchestrator.cli import _parser

    missing = []
    for a in _parser()._actions:
        if isinstance(a, argparse._SubParsersAction):
            for name, sp in a.choices.items():
                missing += [(name, b.dest) for b in sp._actions
                            if not b.help and not isinstance(b, argparse._HelpAction)]
    assert not missing


def test_duet_version():
    import subprocess
    import sys

    p = subprocess.run([sys.executable, "-m", "orchestrator.cli", "--version"],
                       capture_output=True, text=True)
    assert p.returncode == 0 and p.stdout.startswith("duet ")


def test_results_carry_their_units_in_parquet_csv_and_mat(tmp_path):
    import csv as csvmod

    from scipy.io import loadmat

    cfg = load(EXP_A, None,
               ["simulation.stop_time=0.05", "scenario.events=[]", "record.rate=100.0"])
    run(cfg, tmp_path / "r", progress=False, csv=True, mat=True)
    table = pq.read_table(tmp_path / "r" / "signals.parquet")
    unit = {f.name: f.metadata[b"unit"].decode() for f in table.schema}
    assert unit["time"] == "s" and unit["plant.ft_l[1]"] == "N" and unit["plant.ft_l[4]"] == "N.m"
    assert unit["plant.box_pose_cam[1]"] == "m" and unit["plant.box_pose_cam[4]"] == "1"
    with (tmp_path / "r" / "signals.csv").open() as f:
        header = next(csvmod.reader(f))
    assert header[0] == "time [s]" and "plant.ft_l[4] [N.m]" in header
    m = loadmat(tmp_path / "r" / "signals.mat")
    names = [str(x[0][0]) for x in m["duet_names"]]
    mats = [str(x[0][0]) for x in m["mat_names"]]
    k = names.index("plant.ft_l[1]")
    assert mats[k] == "plant_ft_l_1"
    assert (m["plant_ft_l_1"][:, 0] == table.column("plant.ft_l[1]").to_numpy()).all()
    assert str(m["units"][k][0][0]) == "N"


def test_after_a_drop_the_axes_show_the_held_phase():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from orchestrator.plots import _held_view

    t = np.linspace(0, 12, 1201)
    z = np.where(t < 4.34, 0.35 + 0.001 * np.sin(t), 0.35 - 5.0 * (t - 4.34) ** 2)  # a fall
    fig, ax = plt.subplots()
    ax.plot(t, z)
    _held_view(ax, 4.34)
    lo, hi = ax.get_ylim()
    assert lo > 0.34 and hi < 0.36  # millimetres, not the fall's metres
    assert ax.get_xlim() == (0.0, 4.34 + 0.3)
    plt.close(fig)


def test_a_run_page_has_status_links_and_alt_text(tmp_path):
    import re

    cfg = load(EXP_A, None, ["simulation.stop_time=0.05", "scenario.events=[]"])
    run(cfg, tmp_path / "r", progress=False)
    plot_run(tmp_path / "r")
    page = (tmp_path / "r" / "index.html").read_text()
    assert "<b>Status: completed</b>" in page.split("<h2>")[0]
    for f in ("config.toml", "summary.json", "signals.parquet"):
        assert f'href="{f}"' in page
    imgs = re.findall(r"<img [^>]*>", page)
    assert imgs and all(re.search(r'alt="[^"]{10,}"', i) for i in imgs)
    assert not re.search(r"\d\.\d{6,}", page)  # no 16-digit numbers
    assert "<td>mode</td><td>mpc_neso_ac</td>" in page  # without quotes


def test_a_replay_holds_the_scene_and_a_frame_per_sample(tmp_path):
    """Read back with the Rerun SDK's own reader: the arms' links, the box, the forces and
    the signals, each with one row per frame (100 Hz recorded, thinned to 50 Hz)."""
    import re

    import rerun.chunk as chunk

    cfg = load(EXP_A, None, ["simulation.stop_time=0.5", "record.rate=100.0"])
    run(cfg, tmp_path / "r", progress=False)
    assert main(["replay", str(tmp_path / "r")]) == 0
    summary = str(chunk.RrdReader(tmp_path / "r" / "replay.rrd").store().summary())
    rows = {}
    for line in summary.splitlines():
        m = re.match(r"(\S+) rows=(\d+) static=(\w+)", line)
        if m:
            rows[m[1]] = rows.get(m[1], 0) + int(m[2])
    frames = 26  # t = 0, 0.02, .., 0.5 s
    for e in ("/world/box", "/world/arms/left/forearm_link", "/world/arms/right/pad_link",
              "/world/forces/external", "/world/forces/estimate", "/world/forces/measured",
              "/world/forces/desired", "/world/forces/pad_l_plant", "/signals/slip_l",
              "/world/forces/pad_r_measured", "/world/forces/pad_l_desired",
              "/signals/friction_reserve_r", "/signals/ft_l/3", "/world/reference_now"):
        assert rows.get(e) == frames, (e, rows.get(e))
    assert rows.get("/world/reference") == 1 and rows.get("/world/table") == 1
    assert len([e for e in rows if e.startswith("/world/arms/left/")]) == 11
    from PIL import Image

    gif = Image.open(tmp_path / "r" / "replay.gif")
    assert gif.n_frames == 3  # t = 0, 0.2, 0.4 s (5 frames a second of simulated time)
    assert (tmp_path / "r" / "replay.gif").stat().st_size < 500_000
    assert 'src="replay.gif"' in (tmp_path / "r" / "index.html").read_text()
