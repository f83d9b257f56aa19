"""Experiment A as two simulators for another master: the plant's Python FMU and
``controller.fmu`` (the whole controller, native), connected plant output to controller input
and command to plant input, with the run configuration's parameter values, in an OSP system
that libcosim runs (tests/orchestrator/libcosim_run.py)."""

from __future__ import annotations

from pathlib import Path

from orchestrator import export_whole as whole
from orchestrator.config import RunConfig
from orchestrator.export import Simulator, write_osp

PLANT = "plant"


def controller_parameters(cfg: RunConfig) -> dict:
    """The configured parameters of every controller component, as the controller's
    (``KIND.NAME``, the placement once): the export's own rule."""
    return whole.controller_parameters(cfg, PLANT)


def write_system(cfg: RunConfig, plant_fmu: Path, controller_fmu: Path, out: Path) -> Path:
    """``out/OspSystemStructure.xml`` with both FMUs copied beside it."""
    out.mkdir(parents=True, exist_ok=True)
    comps, base = cfg.data["components"], float(cfg.sim["base_step"])
    plant = {**{k: v for k, v in comps[PLANT].items() if k != "kind"},
             "fmu": str(plant_fmu)}
    ctrl = {"fmu": str(controller_fmu), "parameters": controller_parameters(cfg)}
    conns = whole.connections(cfg, PLANT, plant, ctrl)
    sims = []
    for name, table, step in ((PLANT, plant, float(comps[PLANT]["period"])),
                              ("controller", ctrl, base)):
        target = out / f"{name}.fmu"
        target.write_bytes(Path(table["fmu"]).read_bytes())
        sims.append(Simulator(name, target, step, {**table, "fmu": str(target)}))
    return write_osp(cfg, out, sims, conns)
