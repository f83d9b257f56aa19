"""controller.fmu under libcosim: experiment A with the plant's Python FMU and the whole
controller as one native FMU gives Duet's in-process run (2 s: squeeze, lift, the first
second of transport).

Two references, both Duet's master: the in-process run of the Python components (the native
laws differ from them at 1e-15, which the stiff contact turns into 1e-10 N: a tolerance), and
the run of the five native member FMUs one by one (the same laws, so any difference would
be the controller's stepping: none is allowed)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from fmu.native.catalog import build_native_fmus
from orchestrator.config import load
from orchestrator.run import run

from ..fmu.native.controller_fmus import controller_fmu as built
from .controller_system import PLANT, write_system
from .libcosim_run import run_osp

EXPERIMENT_A = Path(__file__).resolve().parents[2] / "configs" / "experiment_a.toml"
STOP = 2.0
MEMBERS = ("reference", "observer", "admittance", "mpc", "contact_qp")
#: every plant signal within this fraction of the largest magnitude its vector reaches
RELATIVE = 1e-9  # observed: 5.7e-11 (the cone margins), 12 s the same (README)


@pytest.fixture(scope="session")
def controller_fmu(tmp_path_factory):
    """controller.fmu (FMI 2), built once per session for all workers."""
    return built(tmp_path_factory, 2)


def _signals(folder) -> tuple[list[str], np.ndarray]:
    t = pq.read_table(folder / "signals.parquet")
    return t.column_names, np.column_stack([t[c].to_numpy() for c in t.column_names])


@pytest.fixture(scope="module")
def duet(tmp_path_factory):
    """Experiment A's in-process run, 2 s: (signal names, values)."""
    out = tmp_path_factory.mktemp("duet")
    run(load(EXPERIMENT_A, overrides=[f"simulation.stop_time={STOP}"]), out, progress=False)
    return _signals(out)


def _watched(names: list[str]) -> dict[str, str]:
    """libcosim's ``simulator.scalar`` -> Duet's signal: every plant signal and every
    controller output (``qd_*`` named as the plant's inputs, the others ``KIND.NAME``)."""
    out = {n: n for n in names if n.startswith(f"{PLANT}.")}
    for n in names:
        kind, _, rest = n.partition(".")
        if kind == "admittance" and rest.startswith("qd_"):
            out[f"controller.{rest}"] = n
        elif kind in MEMBERS:
            out[f"controller.{n}"] = n
    return out


@pytest.fixture(scope="module")
def libcosim(fmus, controller_fmu, duet, tmp_path_factory):
    """The two-FMU system under libcosim, every 10 ms to 2 s: {Duet's name: values}."""
    cfg = load(EXPERIMENT_A, overrides=[f"simulation.stop_time={STOP}"])
    folder = tmp_path_factory.mktemp("osp")
    write_system(cfg, fmus[2] / "plant.fmu", controller_fmu, folder)
    watched = _watched(duet[0])
    got = run_osp(folder, None, 0.001, list(watched), record_every=10)
    assert got["time"][-1] == STOP
    return {"time": got["time"], **{d: got[s] for s, d in watched.items()}}


def _rows(values: np.ndarray, times: np.ndarray) -> np.ndarray:
    rows = np.searchsorted(values[:, 0], times)
    np.testing.assert_array_equal(values[rows, 0], times)
    return rows


def worst_relative(names, values, got) -> tuple[float, str | None, int]:
    """The largest difference of a plant signal between Duet's run (names, values) and
    another master's (``got``: name -> values at got["time"]), over the largest magnitude
    its vector reaches (a scalar's own peak would make a signal near zero, a pad's tilt,
    judge 1e-13 N); and which signal, and how many were compared."""
    rows = _rows(values, got["time"])
    plant = [n for n in names if n.startswith(f"{PLANT}.")]
    scale: dict[str, float] = {}
    for n in plant:
        vec = n.split("[")[0]
        scale[vec] = max(scale.get(vec, 0.0), float(np.max(np.abs(values[rows, names.index(n)]))))
    worst, where = 0.0, None
    for n in plant:
        d = float(np.max(np.abs(values[rows, names.index(n)] - got[n])))
        s = scale[n.split("[")[0]]
        if s and d / s > worst:
            worst, where = d / s, n
    return worst, where, len(plant)


def test_the_plant_under_libcosim_follows_duets_in_process_run(duet, libcosim):
    """Every plant signal within 1e-9 of the largest magnitude of its vector over the run;
    the box held and lifted as in Duet's run."""
    worst, where, n = worst_relative(*duet, libcosim)
    assert n >= 70 and 0 < worst <= RELATIVE, (where, worst)
    assert libcosim["plant.dropped"][-1] == 0 and libcosim["plant.box_pos[3]"][-1] > 0.31


def test_it_steps_its_members_as_duets_master_steps_their_native_fmus(fmus, controller_fmu,
                                                                      libcosim, tmp_path):
    """Duet's master stepping the five native member FMUs (the same laws) gives every plant
    signal and every controller output bit for bit: the controller's inside timing (the
    Jacobi members, the MPC then the contact QP, 1 ms and 100 ms, the reference's time and
    start value) is the master's."""
    nat = tmp_path / "native"
    build_native_fmus(2, nat, kinds=MEMBERS, log=lambda *_: None)
    cfg = load(EXPERIMENT_A, overrides=[f"simulation.stop_time={STOP}"], fmu_dir=nat)
    assert all(c.get("fmu", "").startswith(str(nat)) for n, c in
               cfg.data["components"].items() if n != PLANT)
    run(cfg, tmp_path / "run", progress=False)
    names, values = _signals(tmp_path / "run")
    rows = _rows(values, libcosim["time"])
    watched = [n for n in libcosim if n != "time"]
    assert len(watched) > 150
    for n in watched:
        np.testing.assert_array_equal(libcosim[n], values[rows, names.index(n)], err_msg=n)


def test_duet_export_whole_controller_gives_the_same_system(fmus, libcosim, tmp_path, capsys):
    """``duet export --native --whole-controller``: two simulators, plant and controller,
    that libcosim runs to the signals of the system the test assembles itself (bit for bit:
    the same FMUs, parameters and connections); without --native it is refused in a line."""
    import shutil
    import xml.etree.ElementTree as ET

    from orchestrator.cli import main

    build = tmp_path / "build"
    build.mkdir()
    shutil.copy2(fmus[2] / "plant.fmu", build / "plant.fmu")  # (kept: up to date)
    out = tmp_path / "osp"
    cfg = load(EXPERIMENT_A, overrides=[f"simulation.stop_time={STOP}"])
    from orchestrator.export import export

    export(cfg, "osp", out, native=True, whole_controller=True, build_dir=build,
           warn=lambda *_: None)
    root = ET.parse(out / "OspSystemStructure.xml").getroot()
    names = sorted(s.get("name") for s in root.iter() if s.tag.endswith("Simulator"))
    assert names == ["controller", PLANT]
    watched = [n for n in libcosim if n.startswith(f"{PLANT}.")]
    got = run_osp(out, None, 0.001, watched, record_every=10)
    for n in watched:
        np.testing.assert_array_equal(got[n], libcosim[n], err_msg=n)
    assert main(["export", str(EXPERIMENT_A), "--format", "osp", "--whole-controller",
                 "--out", str(tmp_path / "refused")]) == 2
    assert "--whole-controller is a native FMU: give --native too" in capsys.readouterr().err
