"""A run configuration resolved once into typed records: the :class:`RunPlan`.

:func:`orchestrator.config.load` reads, merges and checks a configuration; :func:`resolve`
turns it into a plan, and everything that builds or judges a run reads the plan, never the
mapping: each component with its factory, its period, visibility and latency in base ticks
and its parameters as it is set up (the run's seed and the scenario's events for the plant,
``[scene]``'s placement, the configured period bound to the law's period parameter); each
connection with its delay in ticks; what is recorded and how often; the master's fault
events in ticks; the plant's and the controller's roles; each execution-time model (a
component's, and the Gauss-Seidel group's) as :class:`fmu.system.execution.Timing`, its trace
read. Every time in the plan is converted to ticks by :func:`fmu.system.ticks.ticks_of`,
once (an execution time is turned into ticks by the master, job by job).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from fmu.component import Component
from fmu.components import BUILTIN
from fmu.importer import DEFAULT_MAX_UNPACKED_MB, describe
from fmu.system.execution import Timing
from fmu.system.ticks import first_tick_at, ticks_of

from .config import (
    ConfigError,
    RunConfig,
    component_parameters,
    is_plant,
    master_events,
    period_binder,
    scenario_events,
)
from .execution_config import check_order_timing, timing_of


@dataclass(frozen=True)
class ComponentPlan:
    """One component as the master will run it."""

    name: str
    role: str | None  # a built-in kind, or the model name of an FMU
    kind: str | None  # the built-in kind (None for an FMU)
    fmu: str | None  # the FMU's path (None for a built-in)
    isolate: bool
    max_unpacked_mb: float
    period_s: float
    period: int  # ticks
    visible: str  # "period" or "next_tick"
    latency: int  # ticks
    parameters: dict  # as the component is set up
    is_plant: bool
    timing: Timing | None = None  # its execution-time model and overrun policy

    def build(self) -> Component:
        """The component, set up with its parameters (a ValueError naming what is wrong)."""
        if self.fmu is not None:
            comp = describe(self.fmu).instantiate(self.name, self.isolate, self.max_unpacked_mb)
        else:
            comp = BUILTIN[self.kind]()
        comp.setup(dict(self.parameters))
        return comp


@dataclass(frozen=True)
class ConnectionPlan:
    """``source.output`` feeds ``target.input``, ``delay`` ticks later."""

    source: str
    output: str
    target: str
    input: str
    delay: int  # ticks


@dataclass(frozen=True)
class FaultPlan:
    """The master makes ``component`` fail at its first step at or after ``tick``."""

    component: str
    tick: int
    why: str


@dataclass(frozen=True)
class RunPlan:
    """A run, resolved (module docstring)."""

    source: str
    config: dict  # the resolved mapping, as the run folder's config.toml keeps it
    base_step: float
    stop_time: float
    stop_ticks: int
    seed: int
    mode: str | None
    output: str | None
    order: tuple[str, ...]
    stop_after_drop: float | None
    components: dict[str, ComponentPlan]
    connections: tuple[ConnectionPlan, ...]
    record_every: int  # ticks between recorded samples
    record_signals: tuple[tuple[str, str], ...] | None  # None: every output
    faults: tuple[FaultPlan, ...]
    #: the scenario's events that start at or after the stop time (they never happen)
    never_happening: tuple[dict, ...] = field(default=())
    #: the Gauss-Seidel group's execution-time model ([simulation.order_timing])
    order_timing: Timing | None = None

    def ticks(self, seconds: float, where: str = "", least: int = 0) -> int:
        """``seconds`` in base ticks (a ConfigError naming ``where`` if not whole)."""
        return ticks_of(seconds, self.base_step, where, least, error=ConfigError)

    def with_role(self, role: str) -> ComponentPlan | None:
        """The component of ``role`` (a kind): the one of that name if there are several,
        None if there is none."""
        found = [c for c in self.components.values() if c.role == role]
        if len(found) > 1:
            found = [c for c in found if c.name == role]
        return found[0] if len(found) == 1 else None

    @property
    def plant(self) -> ComponentPlan | None:
        return next((c for c in self.components.values() if c.is_plant), None)


def _component(cfg: RunConfig, name: str, c: dict, base: float) -> ComponentPlan:
    where = f"{cfg.source}: [components.{name}]"
    params = component_parameters(cfg, c)
    binder = period_binder(c)
    if binder is not None:  # the configured period is the law's period parameter
        try:
            params = binder.bind_period(params, c["period"])
        except ValueError as exc:
            raise ConfigError(f"{where} {exc}") from None
    fmu = c.get("fmu")
    return ComponentPlan(
        name=name, role=describe(fmu).model_name if fmu else c["kind"], kind=c.get("kind"),
        fmu=fmu, isolate=bool(c.get("isolate", False)),
        max_unpacked_mb=float(c.get("max_unpacked_mb", DEFAULT_MAX_UNPACKED_MB)),
        period_s=float(c["period"]),
        period=ticks_of(c["period"], base, f"{where} period", 1, ConfigError),
        visible=c.get("visible", "period"),
        latency=ticks_of(c.get("latency", 0.0), base, f"{where} latency", 0, ConfigError),
        parameters=params, is_plant=is_plant(c),
        timing=timing_of(f"{where[:-1]}.timing]", c["timing"], int(cfg.sim.get("seed", 0)),
                         ConfigError) if "timing" in c else None)


def _connection(cfg: RunConfig, i: int, c: dict, base: float) -> ConnectionPlan:
    (s, o), (t, n) = c["from"].split("."), c["to"].split(".")
    return ConnectionPlan(s, o, t, n, ticks_of(c.get("delay", 0.0), base,
                                               f"{cfg.source}: [[connections]] #{i + 1} delay",
                                               0, ConfigError))


def _record(cfg: RunConfig, base: float) -> tuple[int, tuple | None]:
    rec = cfg.data.get("record", {})
    period = 1.0 / rec["rate"] if "rate" in rec else rec.get("period", base)
    every = ticks_of(period, base, f"{cfg.source}: [record] period", 1, ConfigError)
    signals = rec.get("signals")
    return every, (tuple(tuple(s.split(".")) for s in signals) if signals is not None
                   else None)


def _faults(cfg: RunConfig, base: float) -> tuple[FaultPlan, ...]:
    """The master's fault events, each at the first tick at or after its start."""
    return tuple(FaultPlan(ev["component"], first_tick_at(ev["start"], base),
                           f"injected fault (scenario event component_fault at "
                           f"{ev['start']:g} s)") for ev in master_events(cfg))


def resolve(cfg: RunConfig) -> RunPlan:
    """The plan of a loaded (checked) configuration."""
    sim = cfg.sim
    base = float(sim["base_step"])
    stop = float(sim["stop_time"])
    every, signals = _record(cfg, base)
    return RunPlan(
        source=cfg.source, config=cfg.data, base_step=base, stop_time=stop,
        stop_ticks=ticks_of(stop, base, f"{cfg.source}: [simulation] stop_time", 1,
                            ConfigError),
        seed=int(sim.get("seed", 0)), mode=sim.get("mode"), output=sim.get("output"),
        order=tuple(sim.get("order") or ()), stop_after_drop=sim.get("stop_after_drop"),
        components={n: _component(cfg, n, c, base)
                    for n, c in cfg.data["components"].items()},
        connections=tuple(_connection(cfg, i, c, base)
                          for i, c in enumerate(cfg.data.get("connections", []))),
        record_every=every, record_signals=signals, faults=_faults(cfg, base),
        never_happening=tuple(ev for ev in scenario_events(cfg)
                              if isinstance(ev, dict) and ev.get("start", 0.0) >= stop),
        order_timing=check_order_timing(f"{cfg.source}: [simulation", sim,
                                        cfg.data["components"], ConfigError))
