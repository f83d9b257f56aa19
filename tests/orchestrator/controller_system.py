"""Experiment A as two simulators for another master: the plant's Python FMU and
``controller.fmu`` (the whole controller, native), connected plant output to controller input
and command to plant input, with the run configuration's parameter values, in an OSP system
that libcosim runs (tests/orchestrator/libcosim_run.py)."""

from __future__ import annotations

from pathlib import Path

from fmu.component import scalar_names
from fmu.native.controller import parameter_name
from orchestrator.config import RunConfig, component_parameters, variables_of
from orchestrator.export import Simulator, write_osp

PLANT = "plant"


def controller_parameters(cfg: RunConfig) -> dict:
    """The configured parameters of every controller component, as the controller's
    (``KIND.NAME``, the placement once)."""
    out = {}
    for name, comp in cfg.data["components"].items():
        if name != PLANT:
            for k, v in component_parameters(cfg, comp).items():
                out[parameter_name(comp["kind"], k)] = v
    return out


def _scalar_pairs(out_table: dict, out_name: str, in_table: dict, in_name: str):
    a, b = variables_of(out_table)[out_name], variables_of(in_table)[in_name]
    return list(zip(scalar_names(a), scalar_names(b), strict=True))


def write_system(cfg: RunConfig, plant_fmu: Path, controller_fmu: Path, out: Path) -> Path:
    """``out/OspSystemStructure.xml`` with both FMUs copied beside it."""
    out.mkdir(parents=True, exist_ok=True)
    comps, base = cfg.data["components"], float(cfg.sim["base_step"])
    plant = {**{k: v for k, v in comps[PLANT].items() if k != "kind"},
             "fmu": str(plant_fmu)}
    ctrl = {"fmu": str(controller_fmu), "parameters": controller_parameters(cfg)}
    conns = set()
    for c in cfg.data["connections"]:
        (s, o), (t, i) = c["from"].split("."), c["to"].split(".")
        if s == PLANT and t != PLANT:
            conns |= {(PLANT, a, "controller", b) for a, b in _scalar_pairs(plant, o, ctrl, o)}
        elif t == PLANT and s != PLANT:
            conns |= {("controller", a, PLANT, b) for a, b in _scalar_pairs(ctrl, i, plant, i)}
    sims = []
    for name, table, step in ((PLANT, plant, float(comps[PLANT]["period"])),
                              ("controller", ctrl, base)):
        target = out / f"{name}.fmu"
        target.write_bytes(Path(table["fmu"]).read_bytes())
        sims.append(Simulator(name, target, step, {**table, "fmu": str(target)}))
    return write_osp(cfg, out, sims, sorted(conns))
