"""``controller.fmu``: Duet's whole controller of a mode as one native law (C, no Python).

The members of the mode (:mod:`.controller_system`; by default mode ``mpc_neso_ac``:
reference, observer and admittance at 1 ms, the MPC and the contact QP at 100 ms) form one
native chain (:mod:`.chain`) stepped at the base step h0 = 1 ms, in the order Duet's master
steps them: the Jacobi members first (declaration order), published after the tick, then the
Gauss-Seidel ``[simulation] order``, each published at once. So at tick n, with y_m(n) the
outputs of member m visible at n, exactly as :mod:`fmu.system.master` computes them:

* a due Jacobi member reads y(n) of every member: what the others showed before the tick
  (their steps at n publish after it); the Gauss-Seidel members have not stepped yet;
* a due Gauss-Seidel member reads the outputs of the order's members before it of this tick
  (the contact QP the MPC's f_body of n) and y(n) of the others;
* every member's outputs of its step at n are seen from n + 1 by the members (Jacobi, and
  Gauss-Seidel ones by the Jacobi members) and by the outside: the plant, through the host's
  master, which steps the plant and this FMU at h0 and passes values after each step
  (libcosim's fixed-step algorithm), as Duet's master shows the plant a 1 ms member's outputs.

Duet's master gives the plant at tick n the admittance's commands of its step at n - 1, and
the members at n the plant's outputs of its step at n - 1: the host does the same with this
FMU's outputs and inputs. Due slots are rule (D) of :mod:`fmu.system.schedule` on the
chain's tick counter, so a run started at t = 0 steps the MPC at the ticks Duet does.

Variables (what replaces the chain's ``KIND.NAME`` at the outside):

* inputs: each output of the outside the members read, named as the outside names it
  (``box_pose_cam``, ``q_l``, ``q_r``, ``ft_l``, ``ft_r``), fanned out to every member input
  it feeds; its start is the one those inputs declare (they must agree where they declare
  one: the contact QP's home pose for ``q_l``); a member input fed by no one stays
  ``KIND.NAME``, and one fed by another member is no variable (the chain feeds it);
* outputs: a member output feeding the outside is named as the outside's input
  (``qd_l``, ``qd_r``); the members' other outputs stay ``KIND.NAME`` (to watch them);
* parameters: the arm placement (``base_offset``, ``base_x``, ``base_z``, ``base_pitch``,
  :mod:`fmu.components.placement`, a run's ``[scene]``) once, shared by every member with
  kinematics; every other member parameter as ``KIND.NAME``, with the member's start.
"""

from __future__ import annotations

import re
from pathlib import Path

import casadi as ca

from fmu.component import Variable
from fmu.components.placement import NAMES as PLACEMENT
from fmu.components.placement import placement_variables

from .build import build_native_fmus_of
from .catalog import DEFAULT_OUT, native_law
from .chain import native_chain_law
from .controller_system import MODE, System, mode_tables, stepping, system_of
from .spec import NativeLaw

NAME = "controller"
#: each whole-controller FMU and the mode whose controller it holds
MODES = {NAME: "mpc_neso_ac", "controller_empc": "empc_neso_ac"}


def _c(text: str) -> str:
    """A casadi-side name for ``text`` (a C identifier)."""
    return re.sub(r"\W", "_", text)


def parameter_name(kind: str, name: str) -> str:
    """The controller's parameter for member parameter ``kind.name`` (module docstring)."""
    return name if name in PLACEMENT else f"{kind}.{name}"


class _Wiring:
    """The chain's variables as the controller's: which outer variable each one becomes."""

    def __init__(self, system: System, chain: NativeLaw):
        self.system, self.chain = system, chain
        self.fed_inside: set[str] = set()
        self.from_outside: dict[str, str] = {}  # chain input KIND.NAME -> outside output
        self.to_outside: dict[str, str] = {}  # chain output KIND.NAME -> outside input
        out = system.outside
        for s, o, t, i in system.connections:
            src, dst = system.kind_of(s), system.kind_of(t)
            if s != out and t != out:
                self.fed_inside.add(f"{dst}.{i}")
            elif s == out and t != out:
                self.from_outside[f"{dst}.{i}"] = o
            elif t == out and s != out:
                if f"{src}.{o}" in self.to_outside:
                    raise ValueError(f"{system.source}: {s}.{o} feeds two inputs of {out}")
                self.to_outside[f"{src}.{o}"] = i

    def outer(self, v: Variable) -> str | None:
        """The controller's variable a chain variable becomes (None: fed inside)."""
        if v.causality == "input":
            if v.name in self.fed_inside:
                return None
            return self.from_outside.get(v.name, v.name)
        if v.causality == "output":
            return self.to_outside.get(v.name, v.name)
        kind, _, name = v.name.partition(".")
        return parameter_name(kind, name)

    def variables(self) -> tuple[Variable, ...]:
        """The controller's variables: inputs, outputs, parameters (module docstring)."""
        groups: dict[str, list[Variable]] = {}
        for v in self.chain.variables:
            name = self.outer(v)
            if name is not None:
                groups.setdefault(name, []).append(v)
        made = {n: self._merged(n, vs) for n, vs in groups.items()}
        rank = {"input": 0, "output": 1, "parameter": 2}
        return tuple(sorted(made.values(), key=lambda v: rank[v.causality]))

    def _merged(self, name: str, vs: list[Variable]) -> Variable:
        """One outer variable for the chain variables ``vs`` it stands for."""
        first = vs[0]
        if first.causality == "parameter" and name in PLACEMENT:
            return next(p for p in placement_variables() if p.name == name)
        if len(vs) == 1 and name == first.name:
            return first
        where = f"{self.system.source}: {name}"
        if len({(v.size, v.unit, v.units) for v in vs}) != 1:
            raise ValueError(f"{where} feeds inputs of different sizes or units "
                             f"({', '.join(v.name for v in vs)})")
        starts = {tuple(v.start_value()) for v in vs if v.start != ()}
        if len(starts) > 1:
            raise ValueError(f"{where} feeds inputs with different starts "
                             f"({', '.join(v.name for v in vs)})")
        start = starts.pop() if starts else ()
        if first.causality == "input":
            text = (f"{self.system.outside}.{name}, read by "
                    f"{', '.join(v.name for v in vs)}")
        else:
            text = f"{first.description} (to {self.system.outside}.{name})"
        return Variable(name, first.causality, first.size, first.unit, text, start=start,
                        type=first.type, units=first.units, tunable=first.tunable)


def _step(w: _Wiring, variables) -> tuple[ca.Function, dict, dict]:
    """The controller's step: the chain's, its inputs and parameters fed from the outer
    variables (zeros where the chain feeds the input itself); (step, roles, outputs)."""
    chain = w.chain
    syms = {}  # casadi name -> symbol
    roles, sym_of = {}, {}
    for v in variables:
        if v.causality != "output":
            key = _c(v.name)
            syms[key] = sym_of[v.name] = ca.MX.sym(key, v.size)
            roles[key] = (v.causality, v.name)
    of_chain = {v.name: w.outer(v) for v in chain.variables}
    args = {}
    for n, (role, target) in chain.roles.items():
        size = chain.step.sparsity_in(n)
        if role == "state":
            if n in syms:
                raise ValueError(f"controller: a variable and a state are both named {n!r}")
            syms[n] = args[n] = ca.MX.sym(n, size)
            roles[n] = (role, target)
        elif of_chain[target] is None:  # fed inside the chain: never read
            args[n] = ca.MX(ca.DM.zeros(size))
        else:
            args[n] = ca.reshape(sym_of[of_chain[target]], size.size1(), size.size2())
    res = chain.step.call(args)
    outputs, results = {}, []
    for n, (role, target) in chain.outputs.items():
        key = n
        if role == "output":
            target = of_chain[target]
            key = _c(target) + "_next"
        if key in outputs:
            raise ValueError(f"controller: two outputs of its step are named {key!r}")
        outputs[key] = (role, target)
        results.append(res[n])
    step = ca.Function(NAME + "_native", list(syms.values()), results, list(syms),
                       list(outputs))
    return step, roles, outputs


def _check(w: _Wiring) -> ca.Function | None:
    """The chain's check rules on the controller's parameters."""
    g = w.chain.check
    if g is None:
        return None
    params = {}
    args = {}
    for n in g.name_in():
        outer = w.outer(w.chain.variable(n))
        if outer not in params:
            params[outer] = ca.MX.sym(_c(outer), g.sparsity_in(n))
        args[n] = params[outer]
    res = g.call(args)
    return ca.Function(NAME + "_check", list(params.values()),
                       [res[n] for n in g.name_out()], list(params), list(g.name_out()))


def controller_law(tables: dict | None = None, name: str = NAME,
                   source: str = "") -> NativeLaw:
    """The native law of the controller of a mode's (or run configuration's) ``tables``
    (default: mode mpc_neso_ac, :data:`.controller_system.MODE`), named ``name``; ``source``
    names the tables in messages (module docstring)."""
    if tables is None:
        mode = MODE.with_name(f"{MODES.get(name, MODE.stem)}.toml")
        tables, source = mode_tables(mode), source or f"mode {mode.stem}"
    system = system_of(tables, source=source or name)
    members = stepping(system)
    kinds = [m.kind for m in members]
    gs = set(system.order)
    inside = [(system.kind_of(s), o, system.kind_of(t), i)
              for s, o, t, i in system.connections
              if system.outside not in (s, t)]
    chain = native_chain_law(kinds, [m.period for m in members], system.base_step, inside,
                             laws=[native_law(k) for k in kinds],
                             jacobi=[m.kind for m in members if m.name not in gs])
    w = _Wiring(system, chain)
    variables = w.variables()
    step, roles, outputs = _step(w, variables)
    guards = tuple((message, w.outer(chain.variable(shown)) if shown else "")
                   for message, shown in chain.guards)
    jac = ", ".join(m.kind for m in members if m.name not in gs)
    gauss = (f" and {', '.join(system.order)} (Gauss-Seidel, in this order)" if system.order
             else "")
    return NativeLaw(
        name=name, step=step, roles=roles, outputs=outputs, period=system.base_step,
        initial_state=chain.initial_state, variables=variables, choices=chain.choices,
        description=(f"Duet's controller ({system.source}): {jac} (Jacobi){gauss} at their "
                     f"own periods, stepped at {system.base_step!r} s; inputs: the "
                     f"{system.outside}'s outputs, outputs: its commands"),
        check=_check(w), check_messages=chain.check_messages, guards=guards)


def build_controller_fmus(versions=(2, 3), out: Path | None = None, force: bool = False,
                          log=print, names=(NAME,)) -> list[Path]:
    """The whole-controller FMUs ``names`` (of :data:`MODES`: controller.fmu,
    controller_empc.fmu) for each FMI version in ``versions``, into ``out`` (default: the
    native FMUs' folder of that version), by version then name; one already there with the
    same model description is kept (``force``: rebuilt). ``log`` gets a line per FMU."""
    versions = [versions] if isinstance(versions, int) else list(versions)
    if out is not None and len(versions) > 1:
        raise ValueError("one output folder needs exactly one FMI version")
    laws = [controller_law(name=n) for n in names]
    todo = [(law, v, Path(out or DEFAULT_OUT[v])) for v in versions for law in laws]
    paths = build_native_fmus_of(todo, force=force)
    for (law, _, _), p in zip(todo, paths, strict=True):
        log(f"up to date: {p} (the whole controller, {law.description.split(':')[0]})")
    return paths
