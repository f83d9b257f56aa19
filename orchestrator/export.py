"""``duet export CONFIG --format osp|ssp --out DIR [--allow-lossy]``: the system for another
master, computing what Duet computes.

Both formats carry FMI 2 FMUs (libcosim, the Open Simulation Platform's master, runs FMI 1
and 2; an FMI 3 FMU is refused with that reason), every simulator's step size, the
parameter values of the run configuration (the plant's seed and the scenario's events
included), the connections scalar by scalar, and the stop time.

Timing. libcosim's fixed-step algorithm is Duet's default (Jacobi) rule. What goes beyond
it, the Gauss-Seidel ``[simulation] order`` and a component's ``visible = "next_tick"`` or
``latency``, goes into a chain FMU built by Duet (:mod:`fmu.components.chain`): the
components of the order as one simulator (named by joining theirs with ``_``, variables
``KIND.NAME``), a component with such an option as one of its own (named as it is), stepped at
the base step and doing the master's rules inside, so that outputs are visible when Duet's
master shows them. What the system still cannot say (a connection delay, a foreign FMU in
such a group, a configuration key the export does not know) makes the export fail naming
it, unless ``allow_lossy`` (``--allow-lossy``), which drops it with a warning.

Native (``--native``): every component given by a kind with a native law
(:data:`fmu.native.catalog.LAWS`) is that native FMU, every chain a native chain
(:mod:`fmu.native.chain`, the same variables and timing as the Python chain); the plant stays
its Python FMU. A chain that cannot be native (a member without a native law, a latency) is
refused naming why, unless ``allow_lossy``, which keeps the Python chain with a warning.

* ``osp``: ``DIR/OspSystemStructure.xml`` (StartTime, EndTime = stop_time, fixed-step
  algorithm with base step = [simulation] base_step, each simulator's ``stepSize`` = its
  period, the base step for chains) next to ``DIR/NAME.fmu``.
* ``ssp``: ``DIR/NAME.ssp`` only: an SSP 1.0 archive with ``SystemStructure.ssd`` (connectors
  with their units and the SSD's unit definitions, from the FMUs' own), the FMUs in
  ``resources/NAME.fmu``, and for each simulator with parameters the parameter set
  ``resources/NAME.ssv``, bound from the SSD, followed by the same values inline (a later
  binding wins, SSP 1.0 Sec. ParameterBinding; tools that read only one of the forms get the
  same values). OSP annotations give libcosim its algorithm (the default experiment's
  ``osp:Algorithm``) and each component's ``osp:StepSizeHint``.
"""

from __future__ import annotations

import json
import shutil
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from xml.dom import minidom
from xml.etree.ElementTree import Element, SubElement, tostring

from fmu.component import scalar_names, scalar_units
from fmu.components import BUILTIN
from fmu.components.chain import chain_kind
from fmu.export.build import BUNDLE_INFO, DEFAULT_OUT, build_fmus
from fmu.importer.archive import JSON_PARAMETER, FMUError, model_description, split_parameters
from fmu.native import build_native_fmu
from fmu.native.catalog import DEFAULT_OUT as NATIVE_OUT
from fmu.native.catalog import LAWS, native_law
from fmu.native.chain import native_chain_law

from .config import ConfigError, RunConfig, component_parameters, master_events, variables_of

SSD = "http://ssp-standard.org/SSP1/SystemStructureDescription"
SSC = "http://ssp-standard.org/SSP1/SystemStructureCommon"
SSV = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"
OSP_ANNOTATION = "com.opensimulationplatform"
_FMI_TYPE = {"real": "Real", "integer": "Integer", "boolean": "Boolean", "string": "String"}


@dataclass
class Builds:
    """Where an export builds the FMUs it needs: ``python`` and ``native`` (None: no native
    FMUs) folders; ``seeds`` maps one of them to a folder whose FMU of the same name is
    copied in first (only read: an up-to-date one is then kept, not rebuilt); ``note`` gets
    a line of progress before and after each build (what is built, how long it took)."""

    python: Path
    native: Path | None = None
    seeds: dict = field(default_factory=dict)
    note: object = None

    def seeded(self, folder: Path, filename: str) -> Path:
        seed = self.seeds.get(folder)
        if seed is not None and (seed / filename).is_file() and not (folder / filename).exists():
            folder.mkdir(parents=True, exist_ok=True)
            shutil.copy2(seed / filename, folder / filename)
        return folder

    def build(self, what: str, fn):
        from .progress import heartbeat

        with heartbeat(self.note, f"export: {what}"):
            return fn()


def _fmu_of(name: str, comp: dict, builds: Builds) -> Path:
    if "fmu" in comp:
        return Path(comp["fmu"])
    kind = comp["kind"]
    if builds.native is not None and kind in LAWS:
        folder = builds.seeded(builds.native, f"{kind}.fmu")
        return builds.build(f"the native FMU of {name} ({kind}: generated C, compiled once "
                            "per machine in build/cache)",
                            lambda: build_native_fmu(native_law(kind), 2, folder, force=False))
    folder = builds.seeded(builds.python, f"{kind}.fmu")
    return builds.build(f"the Python FMU of {name} ({kind})", lambda: build_fmus(
        2, folder, kinds=(kind,), log=lambda *_: None)[0])


def native_refusal(ch: Chain) -> str | None:
    """Why chain ``ch`` cannot be a native chain FMU (None: it can)."""
    missing = [k for k in ch.kinds if k not in LAWS]
    if missing:
        return (f"chain {ch.name}: {', '.join(missing)} has no native law (native laws: "
                f"{', '.join(LAWS)})")
    if any(v != 1 for v in ch.visible_after):
        late = [m for m, v in zip(ch.members, ch.visible_after, strict=True) if v != 1]
        return f"chain {ch.name}: the native chain has no latency ({', '.join(late)})"
    return None


def native_chains(cfg: RunConfig, chains: list[Chain], warn, allow_lossy: bool) -> set[str]:
    """The chains that can be native chain FMUs; one that cannot is a ConfigError naming
    why, unless ``allow_lossy`` (then a warning: it stays the Python chain FMU)."""
    out = set()
    for ch in chains:
        reason = native_refusal(ch)
        if reason is None:
            out.add(ch.name)
        elif not allow_lossy:
            raise ConfigError(f"{cfg.source}: --native: {reason} (--allow-lossy exports the "
                              "Python chain FMU instead)")
        else:
            warn(f"duet export: --native: {reason}; the Python chain FMU is used")
    return out


def _chain_fmu(cfg: RunConfig, ch: Chain, builds: Builds, native: bool) -> Path:
    """The FMU of chain ``ch``: native (into ``builds.native``) or the Python one."""
    if not native:
        folder = builds.seeded(builds.python, f"{ch.kind}.fmu")
        return builds.build(f"the Python chain FMU {ch.name}", lambda: build_fmus(
            2, folder, kinds=(ch.kind,), log=lambda *_: None)[0])
    comps, base = cfg.data["components"], float(cfg.sim["base_step"])
    kind_of = dict(zip(ch.members, ch.kinds, strict=True))
    try:
        law = native_chain_law(ch.kinds, [float(comps[m]["period"]) for m in ch.members],
                               base, [(kind_of[s], o, kind_of[t], i)
                                      for s, o, t, i in ch.internal],
                               [v * base for v in ch.visible_after])
    except ValueError as exc:
        raise ConfigError(f"{cfg.source}: --native: chain {ch.name}: {exc}") from None
    folder = builds.seeded(builds.native, f"{law.name}.fmu")
    return builds.build(f"the native chain FMU {ch.name} (generated C, compiled once per "
                        "machine in build/cache)",
                        lambda: build_native_fmu(law, 2, folder, force=False))


def parameter_values(cfg: RunConfig, comp: dict) -> list[tuple[str, str, object]]:
    """(scalar name, FMI type, value) of a component's configured parameters; those without
    an FMI variable go into the FMU's JSON parameter."""
    fmu = comp["fmu"]
    try:
        assigned, extra = split_parameters(list(variables_of(comp).values()),
                                           component_parameters(cfg, comp), f"FMU {fmu}")
    except FMUError as exc:
        raise ConfigError(f"{cfg.source}: {exc}") from None
    if extra and JSON_PARAMETER not in variables_of(comp):
        raise ConfigError(f"{cfg.source}: FMU {fmu} has no parameter {', '.join(extra)}")
    if extra:
        assigned.append((variables_of(comp)[JSON_PARAMETER], [json.dumps(extra)]))
    return [(s, _FMI_TYPE[var.type], v) for var, values in assigned
            for s, v in zip(scalar_names(var), values, strict=True)]


#: component keys the exported system says (the others are refused, see plan_chains)
EXPRESSED_KEYS = {"kind", "fmu", "period", "visible", "latency", "parameters",
                  "isolate"}  # isolate: how Duet runs an FMU, not what it computes
EXPRESSED_SIMULATION = {"stop_time", "base_step", "seed", "output", "mode", "order"}


@dataclass
class Chain:
    """Components that go into the export as one chain FMU (fmu.components.chain)."""

    name: str  # the simulator's name
    members: list[str]  # component names, in stepping order
    kinds: list[str]
    visible_after: list[int]  # ticks
    internal: list[tuple[str, str, str, str]] = field(default_factory=list)

    @property
    def kind(self) -> str:
        return chain_kind(self.kinds)


def duet_kind(comp: dict) -> str | None:
    """The Duet component kind of a component table (its kind, or the component a Duet FMU
    was built from); None for a foreign FMU."""
    if "kind" in comp:
        return comp["kind"]
    try:
        with zipfile.ZipFile(comp["fmu"]) as z:
            kind = json.loads(z.read(f"resources/{BUNDLE_INFO}"))["component"]
    except (OSError, KeyError, ValueError, zipfile.BadZipFile):
        return None
    return kind if kind in BUILTIN else None


def plan_chains(cfg: RunConfig) -> tuple[list[Chain], list[str]]:
    """The chains the export needs, and what of the configuration it still cannot say.

    Duet's master steps the components of ``[simulation] order`` one after the other, each
    seeing the outputs of those before it at once, and shows their outputs to the others
    from the next tick (or after a member's latency); a component outside the order with
    ``visible = "next_tick"`` or a ``latency`` shows them 1 or L ticks after its step. The
    exported system's master (Jacobi, each simulator visible after its own step) says neither,
    so each such group becomes one chain stepped at the base step that does it inside. A
    member given as a Duet FMU goes into the chain as its component kind, built from the
    current sources with the configured parameters.
    """
    comps, ticks = cfg.data["components"], cfg.ticks
    groups = []
    order = list(cfg.sim.get("order") or [])
    if order:
        groups.append(order)
    for name, c in comps.items():
        if name not in order and (c.get("visible", "period") != "period" or c.get("latency")):
            groups.append([name])
    chains, notes = [], []
    for members in groups:
        kinds = [duet_kind(comps[m]) for m in members]
        what = (f"[simulation] order {members}" if members is order else
                f"[components.{members[0]}] visible/latency")
        if None in kinds:
            foreign = [m for m, k in zip(members, kinds, strict=True) if k is None]
            notes.append(f"{what}: {', '.join(foreign)} is not a Duet component (a foreign "
                         "FMU cannot go into a chain FMU); its timing would be Jacobi")
            continue
        if len(set(kinds)) != len(kinds):
            notes.append(f"{what}: a chain holds each component kind once, got {kinds}")
            continue
        name = members[0] if len(members) == 1 else "_".join(members)
        if name in comps and len(members) > 1:
            name = f"chain_{name}"
        chains.append(Chain(name, list(members), kinds,
                            [ticks(comps[m].get("latency", 0)) or 1 for m in members]))
    in_chain = {m: ch for ch in chains for m in ch.members}
    for c in cfg.data.get("connections", []):
        (s, o), (t, i) = c["from"].split("."), c["to"].split(".")
        if c.get("delay"):
            notes.append(f"connection {c['from']} -> {c['to']} delay = {c['delay']} s (an "
                         "exported connection has none)")
        if s in in_chain and in_chain.get(t) is in_chain[s]:
            in_chain[s].internal.append((s, o, t, i))
    notes += timing_notes(cfg)
    for name, c in comps.items():
        for k in sorted(set(c) - EXPRESSED_KEYS - {"timing"}):
            notes.append(f"[components.{name}] {k} (not said by the exported system)")
    for k in sorted(set(cfg.sim) - EXPRESSED_SIMULATION - {"order_timing"}):
        notes.append(f"[simulation] {k} (not said by the exported system)")
    for ev in master_events(cfg):
        notes.append(f"[scenario] event {ev['type']} of {ev.get('component')!r} at "
                     f"{ev.get('start')} s (Duet's master injects it; the exported system "
                     "has no such event)")
    return chains, notes


def timing_notes(cfg: RunConfig) -> list[str]:
    """The execution-time models, which the exported system cannot say: its master shows a
    simulator's outputs after its step, whatever the computation would have taken, and has
    no overrun policy (skip, queue, abort are Duet's master's, fmu.system.master)."""
    why = ("an execution-time model: Duet's master shows the outputs when the computation "
           "would have finished and applies the overrun policy; the exported system's master "
           "has neither (it would show them as without the model)")
    tables = [f"[components.{n}.timing]" for n, c in cfg.data["components"].items()
              if "timing" in c]
    tables += ["[simulation.order_timing]"] if "order_timing" in cfg.sim else []
    return [f"{t} ({why})" for t in tables]


def dropped_features(cfg: RunConfig) -> list[str]:
    """What of the configuration the exported system cannot express (empty: all of it)."""
    return plan_chains(cfg)[1]


def _pretty(root: Element) -> bytes:
    return minidom.parseString(tostring(root, "utf-8")).toprettyxml(indent="  ",
                                                                     encoding="utf-8")


@dataclass
class Simulator:
    """One FMU of the exported system."""

    name: str
    fmu: Path  # the FMU file the system carries
    step: float  # its communication step, s
    table: dict  # a component table of it ({"fmu": ..., "parameters": ...}) for its values


def write_osp(cfg: RunConfig, out: Path, sims: list[Simulator],
              conns: list[tuple[str, str, str, str]]) -> Path:
    """OspSystemStructure.xml for the FMUs copied into ``out``."""
    root = Element("OspSystemStructure", xmlns="http://opensimulationplatform.com/MSMI/OSPSystemStructure",
                   version="0.1")
    SubElement(root, "StartTime").text = "0.0"
    SubElement(root, "EndTime").text = repr(float(cfg.sim["stop_time"]))
    SubElement(root, "BaseStepSize").text = repr(float(cfg.sim["base_step"]))
    SubElement(root, "Algorithm").text = "fixedStep"
    xsims = SubElement(root, "Simulators")
    for sim in sims:
        x = SubElement(xsims, "Simulator", name=sim.name, source=sim.fmu.name,
                       stepSize=repr(sim.step))
        values = parameter_values(cfg, sim.table)
        if values:
            iv = SubElement(x, "InitialValues")
            for scalar, typ, v in values:
                e = SubElement(iv, "InitialValue", variable=scalar)
                SubElement(e, typ, value=_text(v))
    xconns = SubElement(root, "Connections")
    for s, a, t, b in conns:
        vc = SubElement(xconns, "VariableConnection")
        SubElement(vc, "Variable", simulator=s, name=a)
        SubElement(vc, "Variable", simulator=t, name=b)
    path = out / "OspSystemStructure.xml"
    path.write_bytes(_pretty(root))
    return path


def _unit_definitions(fmu: Path) -> dict:
    """unit name -> its base unit's attributes, from an FMU's UnitDefinitions."""
    out = {}
    for u in model_description(fmu).unitDefinitions or []:
        b = u.baseUnit
        if b is None:
            continue
        attrs = {k: str(getattr(b, k)) for k in ("kg", "m", "s", "A", "K", "mol", "cd", "rad")
                 if getattr(b, k)}
        if b.factor != 1.0:
            attrs["factor"] = repr(float(b.factor))
        if b.offset != 0.0:
            attrs["offset"] = repr(float(b.offset))
        out[u.name] = attrs
    return out


def _parameter_set(parent: Element, name: str, values, prefix: str = "ssv:") -> Element:
    attrs = {"version": "1.0", "name": name}
    pset = SubElement(parent, f"{prefix}ParameterSet", attrs) if parent is not None else \
        Element(f"{prefix}ParameterSet", {"xmlns:ssv": SSV, **attrs})
    plist = SubElement(pset, f"{prefix}Parameters")
    for scalar, typ, v in values:
        SubElement(SubElement(plist, f"{prefix}Parameter", name=scalar), f"{prefix}{typ}",
                   value=_text(v))
    return pset


def write_ssp(cfg: RunConfig, out: Path, sims: list[Simulator],
              conns: list[tuple[str, str, str, str]]) -> Path:
    """An SSP 1.0 archive: SystemStructure.ssd, resources/NAME.fmu and, for each component
    with parameters, resources/NAME.ssv (bound from the SSD, and inline as well)."""
    name = Path(cfg.source).stem
    root = Element("ssd:SystemStructureDescription", {
        "xmlns:ssd": SSD, "xmlns:ssc": SSC, "xmlns:ssv": SSV,
        "xmlns:osp": "http://opensimulationplatform.com/SSP/OSPAnnotations",
        "version": "1.0", "name": name, "generationTool": "duet export"})
    system = SubElement(root, "ssd:System", name=name)
    elements = SubElement(system, "ssd:Elements")
    units: dict[str, dict] = {}
    ssv_files: dict[str, bytes] = {}
    for sim in sims:
        comp = SubElement(elements, "ssd:Component", name=sim.name,
                          source=f"resources/{sim.name}.fmu",
                          type="application/x-fmu-sharedlibrary")
        defined = _unit_definitions(sim.fmu)
        connectors = SubElement(comp, "ssd:Connectors")
        for v in variables_of(sim.table).values():
            if v.causality not in ("input", "output") or v.type != "real":
                continue
            for s, unit in zip(scalar_names(v), scalar_units(v), strict=True):
                real = SubElement(SubElement(connectors, "ssd:Connector", name=s,
                                             kind=v.causality), "ssc:Real")
                if unit in defined:
                    real.set("unit", unit)
                    units.setdefault(unit, defined[unit])
        values = parameter_values(cfg, sim.table)
        if values:
            bindings = SubElement(comp, "ssd:ParameterBindings")
            ssv = f"resources/{sim.name}.ssv"
            ssv_files[ssv] = _pretty(_parameter_set(None, f"{sim.name}_parameters", values))
            SubElement(bindings, "ssd:ParameterBinding", source=ssv)
            inline = SubElement(SubElement(bindings, "ssd:ParameterBinding"),
                                "ssd:ParameterValues")
            _parameter_set(inline, f"{sim.name}_parameters", values)
        ann = SubElement(SubElement(comp, "ssd:Annotations"), "ssc:Annotation",
                         type=OSP_ANNOTATION)
        SubElement(ann, "osp:StepSizeHint", value=repr(sim.step))
    xconns = SubElement(system, "ssd:Connections")
    for s, a, t, b in conns:
        SubElement(xconns, "ssd:Connection", startElement=s, startConnector=a, endElement=t,
                   endConnector=b)
    if units:
        xunits = SubElement(root, "ssd:Units")
        for u in sorted(units):
            SubElement(SubElement(xunits, "ssc:Unit", name=u), "ssc:BaseUnit", units[u])
    experiment = SubElement(root, "ssd:DefaultExperiment", startTime="0.0",
                            stopTime=repr(float(cfg.sim["stop_time"])))
    ann = SubElement(SubElement(experiment, "ssd:Annotations"), "ssc:Annotation",
                     type=OSP_ANNOTATION)  # where libcosim looks for its algorithm
    SubElement(SubElement(ann, "osp:Algorithm"), "osp:FixedStepAlgorithm",
               baseStepSize=repr(float(cfg.sim["base_step"])))
    path = out / f"{name}.ssp"
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("SystemStructure.ssd", _pretty(root))
        for sim in sims:
            z.write(sim.fmu, f"resources/{sim.name}.fmu")
        for arcname, data in sorted(ssv_files.items()):
            z.writestr(arcname, data)
    return path


def _text(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    return repr(v) if isinstance(v, float) else str(v)


def export(cfg: RunConfig, fmt: str, out: str | Path, warn=print, allow_lossy: bool = False,
           build_dir: str | Path | None = None, native: bool = False, progress=None,
           whole_controller: bool = False) -> Path:
    """Write the system in ``fmt`` ("osp" or "ssp") into ``out``; returns the main file.

    What the system cannot say (see :func:`plan_chains`) is a ConfigError naming it, unless
    ``allow_lossy`` (then a warning each). FMUs Duet builds for it (the components given by
    kind, and the chains) go to ``build_dir`` (default build/fmus/fmi2), up to date ones kept.
    ``native``: each component given by a kind with a native law is that native FMU and each
    chain a native chain (fmu.native.chain), built into ``build_dir/native``; a chain that
    cannot be native is refused unless ``allow_lossy`` (then it is the Python chain, with a
    warning). The plant stays its Python FMU. A native
    export without ``build_dir`` writes nothing but ``out`` (and the compile cache
    build/cache): its FMUs are built in a temporary folder, starting from copies of the
    default folders' FMUs (kept when up to date). ``progress``: gets a line before and
    after each FMU built, and every 15 s while one takes long. ``whole_controller`` (with
    ``native``): the plant and the whole controller as one native FMU
    (:mod:`orchestrator.export_whole`).
    """
    if fmt not in ("osp", "ssp"):
        raise ConfigError(f"--format must be osp or ssp, got {fmt!r}")
    if whole_controller:
        if not native:
            raise ConfigError(f"{cfg.source}: --whole-controller is a native FMU: give "
                              "--native too")
        from .export_whole import export_whole_controller

        return _with_builds(build_dir, True, progress, lambda builds: export_whole_controller(
            cfg, fmt, out, builds, warn, allow_lossy))
    chains, notes = plan_chains(cfg)
    refuse_or_warn(cfg, fmt, notes, warn, allow_lossy)
    natives = native_chains(cfg, chains, warn, allow_lossy) if native else set()
    return _with_builds(build_dir, native, progress, lambda builds: _export(
        cfg, fmt, Path(out), chains, natives, builds))


def refuse_or_warn(cfg: RunConfig, fmt: str, notes: list[str], warn, allow_lossy: bool):
    """What the system cannot say: a ConfigError naming it all, or with ``allow_lossy`` a
    warning each."""
    if notes and not allow_lossy:
        raise ConfigError(f"{cfg.source}: the {fmt} system would not compute what Duet does; "
                          f"it cannot say: {'; '.join(notes)} (--allow-lossy exports it "
                          "without them)")
    for note in notes:
        warn(f"duet export: not expressible in {fmt}, dropped: {note}")


def _with_builds(build_dir, native: bool, progress, fn):
    """``fn(builds)`` with the export's build folders: ``build_dir`` (default
    build/fmus/fmi2, native ones in its ``native``), or for a native export without one a
    temporary folder seeded from the default folders' FMUs (export's docstring)."""
    if not native or build_dir is not None:
        build_dir = Path(build_dir or DEFAULT_OUT[2])
        return fn(Builds(build_dir, build_dir / "native" if native else None, note=progress))
    import tempfile

    with tempfile.TemporaryDirectory(prefix="duet_export_") as tmp:
        builds = Builds(Path(tmp) / "fmi2", Path(tmp) / "native", note=progress)
        builds.seeds = {builds.python: DEFAULT_OUT[2], builds.native: NATIVE_OUT[2]}
        return fn(builds)


def _export(cfg: RunConfig, fmt: str, out: Path, chains: list[Chain], natives: set,
            builds: Builds) -> Path:
    out.mkdir(parents=True, exist_ok=True)
    comps = cfg.data["components"]
    base = float(cfg.sim["base_step"])
    in_chain = {m: ch for ch in chains for m in ch.members}
    sims: list[Simulator] = []
    where: dict[str, tuple[str, str]] = {}  # component -> (simulator, variable prefix)
    for name, c in comps.items():
        if name in in_chain:
            continue
        src = _fmu_of(name, c, builds)
        if model_description(src).fmiVersion != "2.0":
            raise ConfigError(f"{cfg.source}: [components.{name}] fmu {src}: {fmt.upper()}'s "
                              "master (libcosim) runs FMI 1.0 and 2.0 FMUs; give the FMI 2 "
                              "build (build/fmus/fmi2)")
        table = {k: v for k, v in c.items() if k != "kind"}
        sims.append(Simulator(name, src, float(c["period"]), {**table, "fmu": str(src)}))
        where[name] = (name, "")
    for ch in chains:
        is_native = ch.name in natives
        src = _chain_fmu(cfg, ch, builds, is_native)
        kind_of = dict(zip(ch.members, ch.kinds, strict=True))
        params = {} if is_native else {
            "base_step": base, "periods": [float(comps[m]["period"]) for m in ch.members],
            "visible_after": [v * base for v in ch.visible_after],
            "connections": ";".join(f"{kind_of[s]}.{o}>{kind_of[t]}.{i}"
                                    for s, o, t, i in ch.internal)}
        for m in ch.members:
            for k, v in component_parameters(cfg, comps[m]).items():
                params[f"{kind_of[m]}.{k}"] = v
        sims.append(Simulator(ch.name, src, base, {"fmu": str(src), "parameters": params}))
        where.update({m: (ch.name, f"{kind_of[m]}.") for m in ch.members})
    tables = {s.name: s.table for s in sims}
    conns = []
    for c in cfg.data.get("connections", []):
        (s, o), (t, i) = c["from"].split("."), c["to"].split(".")
        if s in in_chain and in_chain.get(t) is in_chain[s]:
            continue  # inside the chain
        (ss, ps), (ts, pt) = where[s], where[t]
        vo, vi = variables_of(tables[ss])[ps + o], variables_of(tables[ts])[pt + i]
        conns += [(ss, a, ts, b)
                  for a, b in zip(scalar_names(vo), scalar_names(vi), strict=True)]
    return write_system(cfg, fmt, out, sims, conns)


def write_system(cfg: RunConfig, fmt: str, out: Path, sims: list[Simulator], conns) -> Path:
    """The system file of ``fmt``: an SSP archive carrying the FMUs (nothing loose beside
    it), or OspSystemStructure.xml with the FMUs copied next to it."""
    if fmt == "ssp":
        return write_ssp(cfg, out, sims, conns)
    for sim in sims:
        target = out / f"{sim.name}.fmu"
        if sim.fmu.resolve() != target.resolve():
            shutil.copy2(sim.fmu, target)
        sim.fmu = target
        sim.table = {**sim.table, "fmu": str(target)}
    return write_osp(cfg, out, sims, conns)
