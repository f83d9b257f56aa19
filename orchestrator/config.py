"""Run configurations: TOML files, the control mode's wiring merged in, command-line
overrides, and validation before anything runs.

An experiment file has ``[simulation]`` (stop_time, base_step, seed, output, mode, and
optionally order, order_timing (one execution-time model for the order's group), and
stop_after_drop: end the run that many seconds after the box dropped),
``[components.NAME]`` (kind or fmu, period, visible, latency, a ``parameters`` table and a
``timing`` table: the execution-time model and overrun policy,
:mod:`orchestrator.execution_config`; ``fmu`` is a path relative to the working directory,
as ``output``),
an FMU component also ``isolate`` (true: run it in a child process of its own, for an
FMU that crashes its host) and ``max_unpacked_mb`` (the most it may unpack to, default
1024 MiB); ``[[connections]]`` (from, to, delay), ``[scenario]`` (events for the
plant), ``[record]`` (signals, period) and ``[scene]`` (where the arms stand: base_offset,
base_x, base_z, base_pitch; fmu.components.placement). The scene is stated once: every
component that declares the four placement parameters (the plant and each controller
component with kinematics, in-process or as an FMU) gets them from ``[scene]``, the
controller's components unless their own parameters give them (a deliberately wrong model);
the plant's parameters may not give them. ``[simulation] mode`` names a file of
``configs/modes/`` whose components and connections are merged in (the experiment's own
tables win for parameters; connections are joined). Every failure is a :class:`ConfigError`
whose message names the file, the field and what was expected.
"""

from __future__ import annotations

import copy
import json
import math
import re
import tomllib
from dataclasses import dataclass
from pathlib import Path

from fmu.component import scalar_units
from fmu.components import BUILTIN
from fmu.components.placement import NAMES as PLACEMENT
from fmu.components.placement import check_placement
from fmu.importer import DEFAULT_MAX_UNPACKED_MB, FMUError, describe
from fmu.system.jobs import can_restore
from fmu.system.ticks import nearest_tick, ticks_of

from . import numbers
from .execution_config import check_order_timing, timing_of

SECTIONS = {"simulation", "components", "connections", "scenario", "record", "scene"}
SIMULATION_KEYS = {"stop_time", "base_step", "seed", "output", "mode", "order",
                   "order_timing", "stop_after_drop"}
COMPONENT_KEYS = {"kind", "fmu", "period", "visible", "latency", "parameters", "isolate",
                  "max_unpacked_mb", "timing"}
CONNECTION_KEYS = {"from", "to", "delay"}
RECORD_KEYS = {"signals", "period", "rate"}
SCENARIO_KEYS = {"events"}
MODES_DIR = Path(__file__).resolve().parent.parent / "configs" / "modes"


class ConfigError(ValueError):
    """A configuration problem, with a message that names the file and the field."""


@dataclass
class RunConfig:
    """A resolved configuration: the merged mapping and where it came from."""

    data: dict
    source: str

    @property
    def sim(self) -> dict:
        return self.data["simulation"]

    def ticks(self, seconds: float) -> int:
        """The tick nearest to ``seconds``."""
        return nearest_tick(seconds, self.sim["base_step"])


def _read(path: Path) -> dict:
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read the configuration ({exc.strerror})") from None
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{path}: not a UTF-8 text file (byte {exc.start}: "
                          f"{exc.reason})") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: TOML syntax error: {exc}") from None


def _merge(base: dict, over: dict) -> dict:
    out = copy.deepcopy(base)
    for k, v in over.items():
        if k == "connections":
            # joined; a connection the base already has is not repeated (a run folder's
            # config.toml is resolved and names its mode: loading it merges the mode again)
            out[k] = list(out.get(k, [])) + [c for c in v if c not in out.get(k, [])]
        elif isinstance(v, dict) and isinstance(out.get(k), dict):
            base = out[k]
            for a, b in (("fmu", "kind"), ("kind", "fmu")):
                if a in v and b in base and b not in v:  # a component given as the other
                    base = {kk: vv for kk, vv in base.items() if kk != b}
            out[k] = _merge(base, v)
        else:
            out[k] = copy.deepcopy(v)
    return out


def toml_value(v) -> str:
    """A value as inline TOML, the form ``--set KEY=VALUE`` parses (tables inline too)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k} = {toml_value(x)}" for k, x in v.items()) + "}"
    if isinstance(v, list | tuple):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, int | float):
        return repr(v) if math.isfinite(v) else ("nan" if v != v else
                                                  ("inf" if v > 0 else "-inf"))
    raise ConfigError(f"toml_value: {v!r} has no TOML form")


def parse_override(item: str) -> tuple[list[str], object]:
    """``a.b.c=VALUE`` with VALUE parsed as a TOML value."""
    if "=" not in item:
        raise ConfigError(f"--set {item!r}: expected KEY=VALUE, e.g. simulation.stop_time=10")
    key, value = item.split("=", 1)
    try:
        parsed = tomllib.loads(f"v = {value}")["v"]
    except tomllib.TOMLDecodeError:
        raise ConfigError(f"--set {item!r}: {value!r} is not a TOML value (strings need "
                          "quotes)") from None
    return key.strip().split("."), parsed


def load(path: str | Path, mode: str | None = None, overrides: list[str] = (),
         fmu_dir: str | Path | None = None) -> RunConfig:
    """Read, merge the mode, apply overrides and validate; raises ConfigError.

    ``fmu_dir``: run every component whose kind has ``fmu_dir/KIND.fmu`` as that FMU
    (``duet run --fmus build/fmus/fmi2``).
    """
    path = Path(path)
    data = _read(path)
    written = data.get("simulation") if isinstance(data.get("simulation"), dict) else {}
    written = {k: written.get(k) for k in ("mode", "output")}  # as the file gives them
    for item in overrides:
        keys, value = parse_override(item)
        node = data
        for k in keys[:-1]:
            node = node.setdefault(k, {})
            if not isinstance(node, dict):
                raise ConfigError(f"--set {item!r}: {k!r} is not a table")
        node[keys[-1]] = value
    _check_tables(data, str(path))
    sim = data.get("simulation", {})
    if mode is None:  # (an empty name is refused by mode_path, not taken for none)
        mode = sim.get("mode")
    if mode is not None:
        mpath = mode_path(mode, str(path))
        mdata = _read(mpath)
        _check_mode(mdata, mpath, sim)
        data = _merge(mdata, data)
        data.setdefault("simulation", {})["mode"] = mode
        _mode_in_output(data["simulation"], written)
    if fmu_dir is not None:
        use_fmus(data, Path(fmu_dir), str(path))
    cfg = RunConfig(data, str(path))
    validate(cfg)
    return cfg


def _mode_in_output(sim: dict, written: dict) -> None:
    """A mode other than the file's own (``--mode``, ``--set simulation.mode``) goes into the
    default output folder, ``runs/experiment_a`` becoming ``runs/experiment_a-mpc_ac``, so
    that one configuration's runs in several modes do not meet in one folder. An output
    that an override gave (``--set simulation.output``) is kept as given, as ``--out`` is."""
    if sim.get("mode") == written["mode"] or sim.get("output") != written["output"]:
        return
    if written["output"] is None or isinstance(written["output"], str):
        sim["output"] = f"{written['output'] or 'runs/latest'}-{sim['mode']}"


def known_modes() -> list[str]:
    return sorted(p.stem for p in MODES_DIR.glob("*.toml"))


def mode_path(mode, src: str) -> Path:
    """The file of a mode given by its name: one of configs/modes/ (never a path)."""
    if not isinstance(mode, str) or mode not in known_modes():
        raise ConfigError(f"{src}: [simulation] mode {mode!r} is not one of "
                          f"{', '.join(known_modes())} (modes are names, not paths)")
    return MODES_DIR / f"{mode}.toml"


def _check_tables(data: dict, src: str) -> None:
    """The sections that must be tables (or an array of tables) are, before any merging."""
    for k in ("simulation", "components", "scenario", "record", "scene"):
        if k in data and not isinstance(data[k], dict):
            raise ConfigError(f"{src}: [{k}] must be a table, got {data[k]!r}")
    if "connections" in data and not (isinstance(data["connections"], list)
                                      and all(isinstance(c, dict)
                                              for c in data["connections"])):
        raise ConfigError(f"{src}: connections must be an array of tables "
                          "([[connections]] with from and to), got "
                          f"{data['connections']!r}")


def _check_mode(mdata: dict, mpath: Path, sim: dict) -> None:
    """A mode file checked on its own, so that its errors name it (not the experiment)."""
    _check_tables(mdata, str(mpath))
    for k in mdata:
        if k not in ("simulation", "components", "connections"):
            raise ConfigError(f"{mpath}: unknown section [{k}] in a mode file; expected "
                              "simulation, components, connections")
    base = sim.get("base_step", 1e-3)
    own = {"stop_time": 1.0, "base_step": base if _is_time(base) else 1e-3,
           **mdata.get("simulation", {})}
    validate(RunConfig({**mdata, "simulation": own}, str(mpath)), inputs_connected=False)


def _is_time(v) -> bool:
    """A base step the master can take (checked with its name by :func:`validate`)."""
    try:
        _multiple("", numbers.positive_time("", v), numbers.MIN_STEP_S)
    except ValueError:
        return False
    return True


def use_fmus(data: dict, fmu_dir: Path, src: str) -> None:
    """Replace ``kind = K`` by ``fmu = fmu_dir/K.fmu`` wherever that file exists."""
    if not fmu_dir.is_dir():
        raise ConfigError(f"--fmus {fmu_dir}: not a folder (build the FMUs with duet "
                          "build-fmus)")
    swapped = 0
    for c in data.get("components", {}).values():
        if isinstance(c, dict) and "kind" in c and (fmu_dir / f"{c['kind']}.fmu").exists():
            c["fmu"] = str(fmu_dir / f"{c.pop('kind')}.fmu")
            swapped += 1
    if not swapped:
        raise ConfigError(f"{src}: --fmus {fmu_dir}: no component has an FMU there")


def _positive_time(where: str, v) -> float:
    return numbers.positive_time(where, v, error=ConfigError)


def _nonnegative_time(where: str, v) -> float:
    return numbers.nonnegative_time(where, v, error=ConfigError)


def _names(where: str, v) -> list[str]:
    if not isinstance(v, list) or not all(isinstance(x, str) for x in v):
        raise ConfigError(f"{where}: expected a list of names, e.g. [\"a\", \"b\"], "
                          f"got {v!r}")
    return v


def _multiple(where: str, seconds: float, base: float, allow_zero: bool = False) -> int:
    return ticks_of(seconds, base, where, 0 if allow_zero else 1, error=ConfigError)


def variables_of(comp: dict) -> dict:
    """Declared variables of a component table (a built-in kind, or an FMU's own)."""
    if "fmu" in comp:
        return {v.name: v for v in describe(comp["fmu"]).variables}
    return {v.name: v for v in BUILTIN[comp["kind"]].variables}


#: scenario events the master carries out itself; all others go to the plant
MASTER_EVENTS = ("component_fault",)


def scenario_events(cfg: RunConfig) -> list:
    events = cfg.data.get("scenario", {}).get("events", [])
    return events if isinstance(events, list) else []


def master_events(cfg: RunConfig) -> list[dict]:
    """``{type = "component_fault", component = NAME, start}``: the master makes that
    component fail at its first step at or after ``start`` (the run ends as failed)."""
    return [e for e in scenario_events(cfg)
            if isinstance(e, dict) and e.get("type") in MASTER_EVENTS]


def scene(cfg: RunConfig) -> dict:
    """The run's placement of the arms: ``[scene]`` with the defaults filled in (checked by
    :func:`validate`)."""
    return check_placement(f"{cfg.source}: [scene]", cfg.data.get("scene", {}))


def takes_placement(comp: dict) -> bool:
    """True when a component table's component declares the four placement parameters."""
    declared = {n for n, v in variables_of(comp).items() if v.causality == "parameter"}
    return declared.issuperset(PLACEMENT)


def component_parameters(cfg: RunConfig, comp: dict) -> dict:
    """A component's parameters as it is set up: the plant also gets the run's seed and the
    scenario's events (but the master's own) unless its table gives them; a component that
    declares the placement parameters gets ``[scene]``'s unless its table gives them."""
    params = dict(comp.get("parameters", {}))
    if takes_placement(comp):
        for k, v in scene(cfg).items():
            params.setdefault(k, v)
    if is_plant(comp):
        params.setdefault("seed", int(cfg.sim.get("seed", 0)))
        events = cfg.data.get("scenario", {}).get("events", [])
        if isinstance(events, list):
            events = [e for e in events
                      if not (isinstance(e, dict) and e.get("type") in MASTER_EVENTS)]
        params.setdefault("events", events)
    return params


def period_binder(comp: dict):
    """The component whose ``bind_period`` makes a configured period its law's period
    parameter (fmu.component): the builtin of ``kind``, or for one of Duet's FMUs (model name a
    builtin kind, the period parameter declared) that builtin, so that an FMU run gets the
    law an in-process run gets; None when there is nothing to bind (the plant, other FMUs)."""
    if "fmu" in comp:
        fmu = describe(comp["fmu"])
        if fmu.model_name not in BUILTIN or fmu.model_name == "plant":
            return None
        cls = BUILTIN[fmu.model_name]
        names = fmu.names()
        wanted = cls.period_parameter or "parameters"  # (the EMPC's goes in the JSON text)
        return cls() if wanted in names else None
    if comp.get("kind") in (None, "plant") or comp["kind"] not in BUILTIN:
        return None  # (the plant has no period parameter)
    return BUILTIN[comp["kind"]]()


def is_plant(comp: dict) -> bool:
    """The component that takes the scenario's events and the run's seed: kind plant, or
    Duet's plant FMU."""
    if "fmu" in comp:
        return describe(comp["fmu"]).model_name == "plant"
    return comp.get("kind") == "plant"


def _known_keys(where: str, table: dict, allowed: set) -> None:
    for k in table:
        if k not in allowed:
            raise ConfigError(f"{where}: unknown key {k!r}; expected "
                              f"{', '.join(sorted(allowed))}")


def validate(cfg: RunConfig, inputs_connected: bool = True) -> None:
    """All the checks that must pass before anything runs (see the module docstring)."""
    d, src = cfg.data, cfg.source
    _check_tables(d, src)
    for k in d:
        if k not in SECTIONS:
            raise ConfigError(f"{src}: unknown section [{k}]; expected one of "
                              f"{', '.join(sorted(SECTIONS))}")
    sim = d.get("simulation")
    if not isinstance(sim, dict):
        raise ConfigError(f"{src}: missing [simulation]")
    _known_keys(f"{src}: [simulation]", sim, SIMULATION_KEYS)
    for k in ("stop_time", "base_step"):
        if k not in sim:
            raise ConfigError(f"{src}: [simulation] {k} is missing")
    base = _positive_time(f"{src}: [simulation] base_step", sim["base_step"])
    if not _is_time(base):
        raise ConfigError(f"{src}: [simulation] base_step: {base!r} s is not a whole number "
                          "of nanoseconds (the master's clock counts them)")
    stop = _positive_time(f"{src}: [simulation] stop_time", sim["stop_time"])
    _multiple(f"{src}: [simulation] stop_time", stop, base)
    numbers.seed(f"{src}: [simulation] seed", sim.get("seed", 0), error=ConfigError)
    if "stop_after_drop" in sim:
        numbers.nonnegative_time(f"{src}: [simulation] stop_after_drop",
                                 sim["stop_after_drop"], error=ConfigError)
    if "output" in sim and not isinstance(sim["output"], str):
        raise ConfigError(f"{src}: [simulation] output must be a path string, got "
                          f"{sim['output']!r}")
    comps = d.get("components")
    if not isinstance(comps, dict) or not comps:
        raise ConfigError(f"{src}: no [components.NAME] tables")
    _check_scene(cfg)
    for name, c in comps.items():
        where = f"{src}: [components.{name}]"
        if not NAME.fullmatch(name):
            raise ConfigError(f"{where}: a component name is letters, digits and _ (not "
                              "starting with a digit), so that NAME.signal can be wired")
        if not isinstance(c, dict):
            raise ConfigError(f"{where}: must be a table")
        _known_keys(where, c, COMPONENT_KEYS)
        if ("kind" in c) == ("fmu" in c):
            raise ConfigError(f"{where}: give exactly one of kind or fmu")
        if "fmu" in c:
            if not isinstance(c["fmu"], str):
                raise ConfigError(f"{where} fmu: expected a path string, got {c['fmu']!r}")
            try:
                describe(c["fmu"])
            except FMUError as exc:
                raise ConfigError(f"{where} fmu: {exc}") from None
            if not isinstance(c.get("isolate", False), bool):
                raise ConfigError(f"{where} isolate: expected true or false, got "
                                  f"{c['isolate']!r}")
            numbers.number(f"{where} max_unpacked_mb",
                           c.get("max_unpacked_mb", DEFAULT_MAX_UNPACKED_MB), 0.0,
                           2**20, lo_open=True, what="a size in MiB", error=ConfigError)
        elif c["kind"] not in BUILTIN:
            raise ConfigError(f"{where} kind: {c['kind']!r} is not one of "
                              f"{', '.join(sorted(BUILTIN))}")
        if "kind" in c:
            for k in ("isolate", "max_unpacked_mb"):
                if k in c:
                    raise ConfigError(f"{where} {k}: only an FMU component (fmu = ...) has it")
        if "period" not in c:
            raise ConfigError(f"{where}: period is missing")
        _multiple(f"{where} period", _positive_time(f"{where} period", c["period"]), base)
        if "latency" in c:
            lat = _nonnegative_time(f"{where} latency", c["latency"])
            _multiple(f"{where} latency", lat, base, allow_zero=True)
        if c.get("visible", "period") not in ("period", "next_tick"):
            raise ConfigError(f"{where} visible: expected 'period' or 'next_tick'")
        if not isinstance(c.get("parameters", {}), dict):
            raise ConfigError(f"{where} parameters: must be a table")
        if is_plant(c):
            for k in PLACEMENT:
                if k in c.get("parameters", {}):
                    raise ConfigError(f"{where} parameters.{k}: the arms' placement is stated "
                                      f"once, in [scene] (scene.{k}), not in the plant's "
                                      "parameters")
        _check_parameter_types(where, c)
        if "timing" in c:
            _check_timed(where, c, timing_of(f"{where[:-1]}.timing]", c["timing"],
                                             int(sim.get("seed", 0)), ConfigError))
        if is_plant(c):
            _check_plant_step(where, c)
        binder = period_binder(c)
        params = component_parameters(cfg, c)
        if binder is not None:
            try:  # the period is the law's own period parameter: one value
                params = binder.bind_period(params, c["period"])
            except ValueError as exc:
                raise ConfigError(f"{where}: {exc}") from None
        if "kind" in c:
            try:  # the component's own checks of names and values (no world, no solver)
                BUILTIN[c["kind"]].check_parameters(params)
            except ValueError as exc:
                if is_plant(c) and str(exc).startswith("plant event") and \
                        "events" not in c.get("parameters", {}):  # they are the scenario's
                    raise ConfigError(f"{src}: [scenario] events: {exc}") from None
                raise ConfigError(f"{where} parameters: {exc}") from None
    _validate_connections(cfg, base, inputs_connected)
    order = _names(f"{src}: [simulation] order", sim.get("order", []))
    for n in order:
        if n not in comps:
            raise ConfigError(f"{src}: [simulation] order names unknown component {n!r}")
    _no_repeats(f"{src}: [simulation] order", order)
    group = check_order_timing(f"{src}: [simulation", sim, comps, ConfigError)
    for n in order if group is not None else ():
        _check_timed(f"{src}: [simulation.order_timing] ({n})", comps[n], group)
    for k in d.get("scenario", {}):
        if k not in SCENARIO_KEYS:
            raise ConfigError(f"{src}: [scenario] unknown key {k!r}; expected events")
    for i, ev in enumerate(scenario_events(cfg)):
        if isinstance(ev, dict) and ev.get("type") in MASTER_EVENTS:
            where = f"{src}: [scenario] events #{i + 1} ({ev['type']})"
            _known_keys(where, ev, {"type", "component", "start"})
            if ev.get("component") not in comps:
                raise ConfigError(f"{where}: component {ev.get('component')!r} is not one of "
                                  f"{', '.join(comps)}")
            if "start" not in ev:
                raise ConfigError(f"{where}: start is missing")
            _nonnegative_time(f"{where} start", ev["start"])
    rec = d.get("record", {})
    for k in rec:
        if k not in RECORD_KEYS:
            raise ConfigError(f"{src}: [record] unknown key {k!r}; expected signals, period "
                              "or rate")
    if "period" in rec and "rate" in rec:
        raise ConfigError(f"{src}: [record] give period (s) or rate (Hz), not both")
    if "rate" in rec:
        hz = numbers.number(f"{src}: [record] rate", rec["rate"], 1.0 / numbers.MAX_TIME_S,
                            1.0 / numbers.MIN_STEP_S, what="a rate in Hz", error=ConfigError)
        _multiple(f"{src}: [record] rate ({hz:g} Hz)", 1.0 / hz, base)
    if "period" in rec:
        _multiple(f"{src}: [record] period", _positive_time(f"{src}: [record] period",
                                                             rec["period"]), base)
    recorded = _names(f"{src}: [record] signals", rec.get("signals", []))
    for sig in recorded:
        _endpoint(cfg, sig, f"{src}: [record] signals", "output")
    _no_repeats(f"{src}: [record] signals", recorded)


#: a component's name: what ``NAME.signal`` in a connection can name
NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")


def _no_repeats(where: str, names: list[str]) -> None:
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise ConfigError(f"{where}: {', '.join(map(repr, twice))} listed more than once")


def _check_parameter_types(where: str, comp: dict) -> None:
    """A parameter given for a declared real or integer variable is a number (or a list of
    numbers), never a boolean (TOML's ``true`` would pass as 1); the ranges are the
    component's own checks."""
    declared = {n: v for n, v in variables_of(comp).items() if v.causality == "parameter"}
    for k, v in comp.get("parameters", {}).items():
        var = declared.get(k)
        if var is None or var.type not in ("real", "integer"):
            continue
        for x in v if isinstance(v, list) else [v]:
            if isinstance(x, bool):
                raise ConfigError(f"{where} parameters.{k}: expected a number, got {v!r}")


def _check_timed(where: str, comp: dict, timing) -> None:
    """A component with an execution-time model is not the plant (the physics takes no
    computation time) and, for overrun = "abort", can restore its state (fmu.system.master
    rule (A)): a built-in that can, not an FMU (Duet's import saves no FMU state)."""
    if is_plant(comp):
        raise ConfigError(f"{where} timing: the plant is the physics, which takes no "
                          "computation time; an execution-time model is a controller's")
    if timing.overrun != "abort":
        return
    if "fmu" in comp or not can_restore(BUILTIN[comp["kind"]]()):
        what = "an FMU component" if "fmu" in comp else f"kind {comp['kind']!r}"
        raise ConfigError(f"{where} timing: overrun = \"abort\" restores an abandoned job's "
                          f"state, which {what} cannot (Duet saves no FMU state); use skip "
                          "or queue")


def _check_plant_step(where: str, comp: dict) -> None:
    """The plant steps its world in steps of ``time_step``: its period must be a whole
    number of them (else it fails at its first step)."""
    h = comp.get("parameters", {}).get("time_step")
    if h is None or isinstance(h, bool) or not isinstance(h, int | float) or not h > 0:
        return  # absent, or refused with its name by the plant's own checks
    n = comp["period"] / h
    if round(n) < 1 or abs(n - round(n)) > 1e-9 * max(1.0, n):
        raise ConfigError(f"{where} parameters.time_step: {h!r} s does not divide the plant's "
                          f"period {comp['period']!r} s (the world steps a whole number of "
                          "time steps per plant step)")


def _check_scene(cfg: RunConfig) -> None:
    """``[scene]`` has only the placement's keys, each a finite number, base_offset > 0."""
    where = f"{cfg.source}: [scene]"
    _known_keys(where, cfg.data.get("scene", {}), set(PLACEMENT))
    try:
        scene(cfg)
    except ValueError as exc:
        raise ConfigError(str(exc)) from None


def _endpoint(cfg: RunConfig, text, where: str, causality: str):
    comps = cfg.data["components"]
    if not isinstance(text, str) or text.count(".") != 1:
        raise ConfigError(f"{where}: {text!r} must be 'component.signal'")
    comp, sig = text.split(".")
    if comp not in comps:
        raise ConfigError(f"{where}: unknown component {comp!r} in {text!r}")
    var = variables_of(comps[comp]).get(sig)
    if var is None or var.causality != causality:
        have = sorted(n for n, v in variables_of(comps[comp]).items()
                      if v.causality == causality)
        what = f"{comp} (FMU {comps[comp]['fmu']})" if "fmu" in comps[comp] else comp
        raise ConfigError(f"{where}: {what} has no {causality} {sig!r}; its {causality}s are "
                          f"{', '.join(have)}")
    return comp, sig, var


def _validate_connections(cfg: RunConfig, base: float, inputs_connected: bool = True) -> None:
    src = cfg.source
    seen = {}
    for i, c in enumerate(cfg.data.get("connections", [])):
        where = f"{src}: [[connections]] #{i + 1}"
        if not isinstance(c, dict):
            raise ConfigError(f"{where}: must be a table with from and to")
        for k in c:
            if k not in CONNECTION_KEYS:
                raise ConfigError(f"{where}: unknown key {k!r}; expected from, to, delay")
        for k in ("from", "to"):
            if k not in c:
                raise ConfigError(f"{where}: {k} is missing")
        _, _, vo = _endpoint(cfg, c["from"], f"{where} from", "output")
        _, _, vi = _endpoint(cfg, c["to"], f"{where} to", "input")
        if vo.size != vi.size:
            raise ConfigError(f"{where}: size mismatch, {c['from']} has {vo.size} values, "
                              f"{c['to']} takes {vi.size}")
        if scalar_units(vo) != scalar_units(vi):
            raise ConfigError(f"{where}: unit mismatch, {c['from']} is in "
                              f"{'|'.join(dict.fromkeys(scalar_units(vo)))!r}, {c['to']} "
                              f"expects {'|'.join(dict.fromkeys(scalar_units(vi)))!r}")
        if "delay" in c:
            dly = _nonnegative_time(f"{where} delay", c["delay"])
            _multiple(f"{where} delay", dly, base, allow_zero=True)
        if c["to"] in seen:
            raise ConfigError(f"{where}: {c['to']} already has a source "
                              f"({seen[c['to']]}, connection #{seen[c['to'] + '#']})")
        seen[c["to"]] = c["from"]
        seen[c["to"] + "#"] = i + 1
    for name, comp in cfg.data["components"].items() if inputs_connected else ():
        for vname, v in variables_of(comp).items():
            if v.causality == "input" and f"{name}.{vname}" not in seen:
                raise ConfigError(f"{src}: input {name}.{vname} is not connected (inputs have "
                                  "no silent defaults)")
