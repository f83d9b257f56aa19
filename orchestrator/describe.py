"""What can be configured: ``duet describe [KIND | MODE | CONFIG] [--json]``.

Everything here is read from the components' own declarations (``Component.variables``,
``default_period``, ``period_parameter``) and the mode files' text, never restated, so the
description cannot drift from what a run accepts:

- a kind: its period (s), its variables (name, causality, size, unit, meaning) and its
  parameters (name, size, default, unit, meaning, tunable); the EMPC's parameters are the
  tables ``mpc`` and ``contact``, listed as ``mpc.NAME`` and ``contact.NAME`` with the MPC's
  and the contact QP's declarations of those fields;
- a mode: the header comment of ``configs/modes/MODE.toml`` and its components (name,
  kind, period);
- a configuration: its components as the run sets them up (kind or FMU, period, and each
  parameter's value where the configuration gives one).

``--json`` prints ``{"kinds": {KIND: {...}}, "modes": {MODE: {...}}}`` (with a CONFIG:
``{"config": ..., "components": {NAME: {...}}}``).
"""

from __future__ import annotations

import json
import tomllib
from pathlib import Path

from fmu.component import Variable
from fmu.components import BUILTIN

from .config import MODES_DIR, known_modes


def _plain(v):
    """A declared value as JSON has it (tuples as lists)."""
    if isinstance(v, tuple):
        return [_plain(x) for x in v]
    return v


def variable_row(v: Variable) -> dict:
    return {"name": v.name, "causality": v.causality, "size": v.size, "unit": v.unit,
            "doc": v.description}


def parameter_row(v: Variable, name: str | None = None) -> dict:
    return {"name": name or v.name, "size": v.size, "type": v.type,
            "default": _plain(v.default()), "unit": v.unit, "range": v.bounds_text(),
            "doc": v.description, "tunable": v.tunable}


def _nested_parameters(kind: str) -> list[dict]:
    """The EMPC's ``mpc`` and ``contact`` tables, field by field, with the declarations of
    the components whose laws take the same fields."""
    if kind != "empc":
        return []
    cls = BUILTIN[kind]
    own = {"mpc": BUILTIN["mpc"], "contact": BUILTIN["contact_qp"]}
    rows = []
    for table, names in cls.tables().items():
        declared = {v.name: v for v in own[table].variables if v.causality == "parameter"}
        for n in sorted(names):
            if n in declared:
                rows.append(parameter_row(declared[n], f"{table}.{n}"))
            else:  # a field the component fixes from its inputs (the MPC's horizon)
                rows.append({"name": f"{table}.{n}", "size": None, "type": None,
                             "default": None, "unit": "", "tunable": False,
                             "doc": f"{own[table].kind}'s law field {n} (not a parameter of "
                                    f"the {own[table].kind} component)"})
    return rows


def describe_variables(variables, period: float | None, period_parameter=None) -> dict:
    """One kind's (or FMU's) description from its declared variables."""
    return {"period": period, "period_parameter": period_parameter,
            "variables": [variable_row(v) for v in variables if v.causality != "parameter"],
            "parameters": [parameter_row(v) for v in variables if v.causality == "parameter"]}


def describe_kind(kind: str) -> dict:
    cls = BUILTIN[kind]
    d = describe_variables(cls.variables, float(cls.default_period), cls.period_parameter)
    d["parameters"] += _nested_parameters(kind)
    d["doc"] = " ".join((cls.__doc__ or "").strip().split("\n\n")[0].split())
    return d


def mode_doc(path: Path) -> str:
    """A mode file's header comment (its leading ``#`` lines), as one paragraph."""
    lines = []
    for line in path.read_text(encoding="utf-8").splitlines():
        if not line.startswith("#"):
            break
        lines.append(line[1:].strip())
    return " ".join(x for x in lines if x)


def describe_mode(mode: str) -> dict:
    path = MODES_DIR / f"{mode}.toml"
    data = tomllib.loads(path.read_text(encoding="utf-8"))
    comps = [{"name": n, "kind": c.get("kind"), "period": c.get("period")}
             for n, c in data.get("components", {}).items()]
    return {"components": comps, "doc": mode_doc(path),
            "order": data.get("simulation", {}).get("order", [])}


def describe_all() -> dict:
    return {"kinds": {k: describe_kind(k) for k in BUILTIN},
            "modes": {m: describe_mode(m) for m in known_modes()}}


def describe_config(cfg) -> dict:
    """A loaded configuration's components as the run sets them up."""
    from .config import component_parameters, variables_of

    out = {}
    for name, comp in cfg.data["components"].items():
        variables = list(variables_of(comp).values())
        kind = comp.get("kind")
        d = (describe_kind(kind) if kind else
             describe_variables(variables, None))
        given = component_parameters(cfg, comp)
        for row in d["parameters"]:
            table, _, sub = row["name"].partition(".")
            value = given.get(table, {}).get(sub) if sub else given.get(row["name"])
            row["value"] = _plain(value) if value is not None else row["default"]
            row["given"] = value is not None
        d.update(kind=kind, fmu=comp.get("fmu"), period=comp["period"],
                 timing=comp.get("timing"))
        out[name] = d
    return {"config": cfg.source, "mode": cfg.sim.get("mode"), "components": out,
            "order": cfg.sim.get("order", []), "order_timing": cfg.sim.get("order_timing")}


def _timing(t: dict) -> str:
    """An execution-time table as TOML writes it (``[components.NAME.timing]``)."""
    from .config import toml_value

    return ", ".join(f"{k} = {toml_value(v)}" for k, v in t.items())


# -- the terminal ---------------------------------------------------------------------------


def _table(rows: list[list[str]], head: list[str]) -> list[str]:
    """Columns as wide as their widest cell; the last column is not padded."""
    cells = [head] + rows
    widths = [max(len(r[i]) for r in cells) for i in range(len(head) - 1)]
    out = []
    for r in cells:
        out.append("  ".join([c.ljust(w) for c, w in zip(r, widths, strict=False)] + [r[-1]])
                   .rstrip())
    return out


def _value(v) -> str:
    if v is None:
        return "-"
    if isinstance(v, list):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return json.dumps(v)
    return f"{v:g}" if isinstance(v, float) else str(v)


def _period(p) -> str:
    return "-" if p is None else f"{p * 1e3:g} ms"


def kind_lines(kind: str, d: dict, value_column: bool = False) -> list[str]:
    lines = [f"{kind}: {d.get('doc') or ''}".rstrip(": "),
             f"  period {_period(d['period'])}" + (
                 f" (its parameter {d['period_parameter']})" if d.get("period_parameter")
                 else ""), ""]
    lines += ["  " + x for x in _table(
        [[v["name"], v["causality"], str(v["size"]), v["unit"], v["doc"]]
         for v in d["variables"]], ["variable", "causality", "size", "unit", "meaning"])]
    if d["parameters"]:
        lines.append("")
        head = ["parameter", "value" if value_column else "default", "unit", "range",
                "meaning"]
        lines += ["  " + x for x in _table(
            [[p["name"], _value(p["value"] if value_column else p["default"])
              + (" *" if value_column and p.get("given") else ""), p["unit"],
              p.get("range") or "-", p["doc"] + (" (tunable)" if p.get("tunable") else "")]
             for p in d["parameters"]], head)]
        if value_column:
            lines.append("  (* given by the configuration or [scene]; the others are the "
                         "defaults)")
    return lines


def overview_lines(d: dict) -> list[str]:
    lines = ["Component kinds (duet describe KIND for its variables and parameters):", ""]
    rows = []
    for k, info in d["kinds"].items():
        n = {c: sum(v["causality"] == c for v in info["variables"]) for c in ("input", "output")}
        rows.append([k, _period(info["period"]), str(n["input"]), str(n["output"]),
                     str(len(info["parameters"])), info["doc"]])
    lines += ["  " + x for x in _table(rows, ["kind", "period", "inputs", "outputs",
                                               "parameters", "what it is"])]
    lines += ["", "Modes ([simulation] mode or --mode; duet describe MODE):", ""]
    for m, info in d["modes"].items():
        comps = ", ".join(f"{c['name']} ({c['kind']})" for c in info["components"])
        lines += [f"  {m}: {comps}", f"    {info['doc']}"]
    return lines


def mode_lines(mode: str, d: dict) -> list[str]:
    lines = [f"mode {mode}: {d['doc']}", ""]
    lines += ["  " + x for x in _table(
        [[c["name"], c["kind"] or "-", _period(c["period"])] for c in d["components"]],
        ["component", "kind", "period"])]
    if d["order"]:
        lines += ["", f"  stepped in the order {', '.join(d['order'])} (Gauss-Seidel)"]
    return lines


def config_lines(d: dict) -> list[str]:
    lines = [f"{d['config']} (mode {d['mode']}):"]
    for name, c in d["components"].items():
        what = c["kind"] or f"FMU {c['fmu']}"
        lines += ["", f"[components.{name}] {what}, period {_period(c['period'])}"]
        if c.get("timing"):
            lines += [f"  execution time: {_timing(c['timing'])}"]
        lines += kind_lines(c["kind"] or name, c, value_column=True)[2:]
    if d.get("order_timing"):
        lines += ["", f"[simulation.order_timing] of {', '.join(d['order'])}: "
                      f"{_timing(d['order_timing'])}"]
    return lines


def main(target: str | None, as_json: bool, load_config) -> tuple[int, str]:
    """The text ``duet describe`` prints and its exit code (2: not a kind, mode or file).
    ``load_config(path)`` loads a configuration (ConfigError on a bad one)."""
    if target is None:
        d = describe_all()
        return 0, json.dumps(d, indent=1) if as_json else "\n".join(overview_lines(d))
    if target in BUILTIN:
        d = describe_kind(target)
        return 0, (json.dumps({"kinds": {target: d}}, indent=1) if as_json
                   else "\n".join(kind_lines(target, d)))
    if target in known_modes():
        d = describe_mode(target)
        return 0, (json.dumps({"modes": {target: d}}, indent=1) if as_json
                   else "\n".join(mode_lines(target, d)))
    if Path(target).is_file():
        d = describe_config(load_config(target))
        return 0, json.dumps(d, indent=1) if as_json else "\n".join(config_lines(d))
    return 2, (f"duet: describe: {target!r} is not a component kind ({', '.join(BUILTIN)}), "
               f"a mode ({', '.join(known_modes())}) or a configuration file")
