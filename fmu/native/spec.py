"""NativeLaw: what a native FMU is generated from (a casadi step Function and its wiring).

One call of ``step`` is one period P of the law::

    (state_next, outputs) = step(state, inputs, parameters)

``roles`` says what feeds each input of ``step`` (by the Function's input names):
``("state", s)`` the law's memory ``s``, ``("input", v)`` the FMI input variable ``v``,
``("parameter", v)`` the FMI parameter ``v``, ``("time", "time")`` the FMU's time at the
end of the evaluation (t + (k + 1) P for the k-th internal step of ``doStep(t, h)``; t + h
when the law has no period). ``outputs`` says where each output of ``step``
goes: ``("state", s)`` the next value of ``s``, ``("output", v)`` the FMI output ``v``,
``("guard", "guards")`` the input guards (below); an output of ``step`` not listed there is
computed and discarded. Every state is read by
exactly one input and written by exactly one output; every FMI output is written by one.

Shapes: each input and output of ``step`` is dense; a matrix is read column by column (the
nonzeros in casadi's order), and its number of entries is the size of what it maps to.
Integer and boolean parameters reach ``step`` as reals (0.0 / 1.0 for booleans); a string
parameter ``v`` reaches it as the real code ``k`` of its value ``choices[v][k]`` (0-based).

``period`` is either a number of seconds (the law's period baked into ``step``) or the name
of a real, fixed (non-tunable) parameter holding it, or None: a law without a period is a
function of the time and its inputs, evaluated once per ``doStep`` of any h > 0; one
without states also once at ``exitInitializationMode`` (at the start time), so its outputs
hold y(t) from the start on; one with states (the contact QP's last solved forces) keeps its
outputs' starts until its first step. Its default experiment step is ``default_step``
(the component's period, e.g. the contact QP's 100 ms; :data:`DEFAULT_STEP` when not given),
a law with a period's is that period. ``initial_state`` gives each state's
values at the start (its size defines the state's size). ``variables`` are the
:class:`fmu.component.Variable` declarations of the matching Python component: the FMI
names, units, descriptions, start values and tunability come from them.

``check`` (optional) is a casadi Function of parameters (its inputs are named after
parameter variables, reaching it as they reach ``step``) with one scalar output per rule:
nonzero when the rule holds. It runs at ``exitInitializationMode`` and before the first step
after a parameter changed; the first rule that fails refuses that call with its message
from ``check_messages`` (one per output), e.g. "B dt / M >= 2 makes the loop unstable";
``check_shows`` (optional, one per message) names the real parameter whose value the
message shows ("" none), so that it reads as the component's own, e.g. "reference: lift_start
must be in [0, t0), got 5" (a vector's values as ``got [v1, v2, ...]``).

Messages. Every message of the FMU starts with the law's name, once: ``NAME: MESSAGE``, or
MESSAGE as it is when it starts with the name already (the components' parameter messages
do: "contact_qp mu must be positive, got 0"). Numbers are printed as the shortest text that
reads back as the same double ("0.0005", not "0.00050000000000000001").

``guards`` (optional) are the component's checks of its inputs, as (message, variable)
pairs: the step then has one output with the role ``("guard", "guards")``, one entry per
guard, nonzero (or NaN) when that guard refuses the step's inputs (e.g. a box pose that is
no unit quaternion). Each evaluation checks them before anything else of its result; the
first that refuses fails the step (nothing changes) with the Error
``NAME: MESSAGE, got [v1, v2, ...]``: NAME is the law's name (so MESSAGE does not repeat
it), the values are those of the input ``variable`` (``%.10g``; a long input's list is cut
with "..."), and ``variable`` "" shows none. MESSAGE is the component's, e.g. "input
box_pose must be a position and a unit quaternion (w, x, y, z)"; the values are C's
formatting of the component's list.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from ..component import Variable

ROLES_IN = ("state", "input", "parameter", "time")
#: the default experiment step of a law without a period, s
DEFAULT_STEP = 1e-3
ROLES_OUT = ("state", "output", "guard")


@dataclass(frozen=True)
class NativeLaw:
    """A casadi step Function with the FMI wiring of its inputs and outputs (module doc)."""

    name: str
    step: ca.Function
    roles: Mapping[str, tuple[str, str]]
    outputs: Mapping[str, tuple[str, str]]
    period: float | str | None
    initial_state: Mapping[str, tuple[float, ...]]
    variables: tuple[Variable, ...]
    choices: Mapping[str, tuple[str, ...]] = field(default_factory=dict)
    description: str = ""
    check: ca.Function | None = None
    check_messages: tuple[str, ...] = ()
    guards: tuple[tuple[str, str], ...] = ()
    default_step: float | None = None
    check_shows: tuple[str, ...] = ()

    def __post_init__(self):
        check(self)

    def variable(self, name: str) -> Variable:
        """The declared variable ``name``."""
        for v in self.variables:
            if v.name == name:
                return v
        raise ValueError(f"native law {self.name}: no variable {name!r}")

    def state_sizes(self) -> dict[str, int]:
        """Size of each state, in the order of ``initial_state``."""
        return {s: int(np.asarray(v, float).size) for s, v in self.initial_state.items()}

    def period_value(self) -> float:
        """The period at the start (the number, the period parameter's start, or
        DEFAULT_STEP for a law without one)."""
        if self.period is None:
            return DEFAULT_STEP
        if isinstance(self.period, str):
            return float(self.variable(self.period).start_value()[0])
        return float(self.period)


def experiment_step(law: NativeLaw) -> float:
    """The default experiment's step: the period, else ``default_step`` (or DEFAULT_STEP)."""
    if law.period is None and law.default_step is not None:
        return float(law.default_step)
    return law.period_value()


def _fail(law: NativeLaw, text: str):
    raise ValueError(f"native law {law.name}: {text}")


def _numel(sp: ca.Sparsity) -> int:
    return sp.size1() * sp.size2()


def _size_of(law: NativeLaw, kind: str, name: str, causality: str | None) -> int:
    if kind == "guard":
        if name != "guards":
            _fail(law, f"the guard role is ('guard', 'guards'), got ('guard', {name!r})")
        return len(law.guards)
    if kind == "time":
        if name != "time":
            _fail(law, f"the time role is ('time', 'time'), got ('time', {name!r})")
        return 1
    if kind == "state":
        sizes = law.state_sizes()
        if name not in sizes:
            _fail(law, f"state {name!r} has no initial_state")
        return sizes[name]
    var = law.variable(name)
    if var.causality != causality:
        _fail(law, f"{name!r} has causality {var.causality!r}, used as {causality!r}")
    return var.size


def _check_io(law: NativeLaw, f: ca.Function) -> None:
    in_names, out_names = f.name_in(), f.name_out()
    for i, n in enumerate(in_names):
        if not f.sparsity_in(i).is_dense():
            _fail(law, f"step input {n!r} is sparse (build step with dense inputs)")
        if n not in law.roles:
            _fail(law, f"step input {n!r} has no role")
        kind, target = law.roles[n]
        if kind not in ROLES_IN:
            _fail(law, f"role of {n!r} must be one of {ROLES_IN}, got {kind!r}")
        size = _size_of(law, kind, target, None if kind in ("state", "time") else kind)
        if _numel(f.sparsity_in(i)) != size:
            _fail(law, f"step input {n!r} has {_numel(f.sparsity_in(i))} entries, "
                       f"{kind} {target!r} has {size}")
    for n in law.roles:
        if n not in in_names:
            _fail(law, f"roles name {n!r}, which is not an input of step ({in_names})")
    for n, (kind, target) in law.outputs.items():
        if n not in out_names:
            _fail(law, f"outputs name {n!r}, which is not an output of step ({out_names})")
        i = out_names.index(n)
        if not f.sparsity_out(i).is_dense():
            _fail(law, f"step output {n!r} is sparse (controller.casadi_call.dense_function)")
        if kind not in ROLES_OUT:
            _fail(law, f"output {n!r} must go to one of {ROLES_OUT}, got {kind!r}")
        size = _size_of(law, kind, target, None if kind == "state" else kind)
        if _numel(f.sparsity_out(i)) != size:
            _fail(law, f"step output {n!r} has {_numel(f.sparsity_out(i))} entries, "
                       f"{kind} {target!r} has {size}")


def _check_once(law: NativeLaw) -> None:
    for s in law.initial_state:
        reads = [n for n, r in law.roles.items() if r == ("state", s)]
        writes = [n for n, r in law.outputs.items() if r == ("state", s)]
        if len(reads) != 1 or len(writes) != 1:
            _fail(law, f"state {s!r} must be read by one input and written by one output of "
                       f"step (read by {reads}, written by {writes})")
    for v in law.variables:
        if v.causality == "output":
            writes = [n for n, r in law.outputs.items() if r == ("output", v.name)]
            if len(writes) != 1:
                _fail(law, f"output {v.name!r} must be written by one output of step "
                           f"(written by {writes})")


def _check_guards(law: NativeLaw) -> None:
    """One guard output when there are guards (none without), each shown variable an
    input."""
    writes = [n for n, r in law.outputs.items() if r[0] == "guard"]
    if law.guards and len(writes) != 1:
        _fail(law, f"guards need one step output with the role ('guard', 'guards'), got "
                   f"{writes}")
    if writes and not law.guards:
        _fail(law, f"step output {writes[0]!r} is a guard, but the law has no guards")
    for message, name in law.guards:
        if not message:
            _fail(law, "a guard needs a message")
        if name and law.variable(name).causality != "input":
            _fail(law, f"guard {message!r} shows {name!r}, which is not an input")


def _check_variables(law: NativeLaw) -> None:
    names = [v.name for v in law.variables]
    if len(set(names)) != len(names) or "time" in names:
        _fail(law, "variable names must be unique and not 'time'")
    for v in law.variables:
        if not v.description:
            _fail(law, f"variable {v.name!r} needs a description")
        if v.type == "string":
            opts = law.choices.get(v.name)
            if v.causality != "parameter" or not opts:
                _fail(law, f"string variable {v.name!r} must be a parameter with choices")
            if v.start not in opts:
                _fail(law, f"start {v.start!r} of {v.name!r} is not one of {opts}")
        elif v.type != "real" and v.causality != "parameter":
            _fail(law, f"{v.type} variable {v.name!r} must be a parameter")
    for n in law.choices:
        if law.variable(n).type != "string":
            _fail(law, f"choices given for {n!r}, which is not a string parameter")


def _check_period(law: NativeLaw) -> None:
    if law.period is None:
        return
    if isinstance(law.period, str):
        v = law.variable(law.period)
        if v.causality != "parameter" or v.type != "real" or v.size != 1 or v.tunable:
            _fail(law, f"period parameter {law.period!r} must be a fixed real scalar parameter")
    p = law.period_value()
    if not (np.isfinite(p) and p > 0):
        _fail(law, f"period must be positive, got {p}")


def _check_check(law: NativeLaw) -> None:
    g = law.check
    if g is None:
        if law.check_messages or law.check_shows:
            _fail(law, "check_messages or check_shows given without a check")
        return
    if not isinstance(g, ca.Function) or g.has_free():
        _fail(law, "check must be a casadi.Function without free symbols")
    if g.name() == law.step.name():
        _fail(law, "check and step must have different Function names")
    for i, n in enumerate(g.name_in()):
        size = _size_of(law, "parameter", n, "parameter")
        if not g.sparsity_in(i).is_dense() or _numel(g.sparsity_in(i)) != size:
            _fail(law, f"check input {n!r} must be dense with {size} entries")
    for i in range(g.n_out()):
        if g.sparsity_out(i).nnz() != 1 or _numel(g.sparsity_out(i)) != 1:
            _fail(law, f"check output {g.name_out(i)!r} must be one dense scalar")
    if len(law.check_messages) != g.n_out():
        _fail(law, f"check has {g.n_out()} outputs, check_messages {len(law.check_messages)}")
    if law.check_shows and len(law.check_shows) != g.n_out():
        _fail(law, f"check has {g.n_out()} outputs, check_shows {len(law.check_shows)}")
    for name in law.check_shows:
        if name and (law.variable(name).causality != "parameter"
                     or law.variable(name).type != "real"):
            _fail(law, f"check_shows names {name!r}, which is not a real parameter")


def check(law: NativeLaw) -> None:
    """ValueError naming the first inconsistency of ``law`` (module docstring's rules)."""
    if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", law.name):
        _fail(law, "name must be a C identifier")
    f = law.step
    if not isinstance(f, ca.Function):
        _fail(law, "step must be a casadi.Function")
    if f.has_free():
        _fail(law, "step has free symbols")
    _check_variables(law)
    _check_io(law, f)
    _check_once(law)
    _check_period(law)
    _check_check(law)
    _check_guards(law)
