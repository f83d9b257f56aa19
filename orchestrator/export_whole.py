"""``duet export CONFIG --native --whole-controller``: the system as two simulators, the
plant's Python FMU and the whole controller as one native FMU (:mod:`fmu.native.controller`:
controller.fmu for mode mpc_neso_ac, controller_empc.fmu for empc_neso_ac, or the law of
the configuration's own controller tables), connected plant output to controller input and
command to plant input, scalar by scalar.

The controller FMU steps its members by Duet's master's rules inside (Jacobi members, the
Gauss-Seidel order, their periods), so the export's master need only step both every base
step; what the system still cannot say (a connection delay, an execution-time model, a
master's fault event, an unknown key) is refused as in :func:`orchestrator.export.export`.
Parameters: each controller component's configured ones, named as the controller FMU names
them (``KIND.NAME``, the arm placement once), and the plant's.
"""

from __future__ import annotations

from pathlib import Path

from fmu.component import scalar_names
from fmu.native import build_native_fmu

from .config import ConfigError, RunConfig, component_parameters, is_plant, variables_of
from .export import Builds, Simulator, _fmu_of, plan_chains, refuse_or_warn, write_system


def controller_parameters(cfg: RunConfig, plant: str) -> dict:
    """The configured parameters of every controller component, as the controller FMU's."""
    from fmu.native.controller import parameter_name

    out = {}
    for name, comp in cfg.data["components"].items():
        if name != plant:
            for k, v in component_parameters(cfg, comp).items():
                out[parameter_name(comp["kind"], k)] = v
    return out


def _pairs(out_table: dict, out_name: str, in_table: dict, in_name: str):
    a, b = variables_of(out_table)[out_name], variables_of(in_table)[in_name]
    return list(zip(scalar_names(a), scalar_names(b), strict=True))


def connections(cfg: RunConfig, plant: str, plant_table: dict, ctrl_table: dict) -> list:
    """(simulator, scalar, simulator, scalar) of every plant output the controller reads
    (once, fanned out inside) and every command the plant takes."""
    conns = set()
    for c in cfg.data["connections"]:
        (s, o), (t, i) = c["from"].split("."), c["to"].split(".")
        if s == plant and t != plant:
            conns |= {(plant, a, "controller", b)
                      for a, b in _pairs(plant_table, o, ctrl_table, o)}
        elif t == plant and s != plant:
            conns |= {("controller", a, plant, b)
                      for a, b in _pairs(ctrl_table, i, plant_table, i)}
    return sorted(conns)


def _law(cfg: RunConfig):
    from fmu.native.controller import MODES, controller_law

    name = {mode: n for n, mode in MODES.items()}.get(cfg.sim.get("mode"), "controller")
    try:
        return controller_law(cfg.data, name=name, source=cfg.source)
    except ValueError as exc:
        raise ConfigError(f"{cfg.source}: --whole-controller: {exc}") from None


def export_whole_controller(cfg: RunConfig, fmt: str, out: str | Path, builds: Builds,
                            warn=print, allow_lossy: bool = False) -> Path:
    """Write the two-simulator system in ``fmt`` into ``out`` (module docstring); the FMUs
    are built into ``builds``' folders."""
    refuse_or_warn(cfg, fmt, plan_chains(cfg)[1], warn, allow_lossy)
    comps = cfg.data["components"]
    plant = next(n for n, c in comps.items() if is_plant(c))
    law = _law(cfg)
    ctrl_fmu = builds.build(f"the whole controller {law.name}.fmu (generated C)",
                            lambda: build_native_fmu(law, 2, builds.native, force=False))
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    plant_table = {**{k: v for k, v in comps[plant].items() if k != "kind"},
                   "fmu": str(_fmu_of(plant, comps[plant], builds))}
    ctrl_table = {"fmu": str(ctrl_fmu), "parameters": controller_parameters(cfg, plant)}
    sims = [Simulator(plant, Path(plant_table["fmu"]), float(comps[plant]["period"]),
                      plant_table),
            Simulator("controller", ctrl_fmu, float(cfg.sim["base_step"]), ctrl_table)]
    return write_system(cfg, fmt, out, sims, connections(cfg, plant, plant_table, ctrl_table))
