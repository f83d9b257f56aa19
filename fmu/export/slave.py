"""The generic slave: a component's declared variables as FMI scalars, FMI-version neutral.

Every FMU of Duet is this slave around one component of :data:`fmu.components.BUILTIN`;
the FMI 2 and FMI 3 adapters (:mod:`fmu.export.fmi2`, :mod:`fmu.export.fmi3`) only turn
:class:`Scalar` records into pythonfmu / pythonfmu3 variables and forward the FMI calls.

Variables. A component variable of size n becomes n scalars with structured names
(``ft_l[1]`` .. ``ft_l[6]``). Value references are the scalars' positions in :func:`scalars`.
Besides the declared parameters there is one string parameter, ``parameters``: a JSON object
with the parameters that have no FMI form (e.g. the plant's list of disturbance events, the
EMPC's nested tables). A declared parameter may not also appear there.

Lifecycle. The component is set up and initialized when the importer first needs its outputs
(``get`` in initialization mode, ``exitInitializationMode`` or the first ``doStep``) with the
parameters the importer set; a parameter it did not set takes its start value, which is the
component's own default. Inputs are handed to the component before every step, outputs read
after it. Tunable parameters (variability ``tunable``: the admittance's M, B, K, the contact
QP's friction and force bounds) may be set between steps; the component takes them at the
next step (:meth:`fmu.component.Component.tune`). Setting a fixed one after initialization
is an error.

Communication step. ``doStep`` hands h to the component, which takes h / period internal
steps or refuses an h that is not a whole multiple of its period (fmu.component).

Failures. A failing call returns a non-OK status at that call, with the message through the
FMI logger first. pythonfmu 0.7's prebuilt wrapper (src/pythonfmu/PySlaveInstance.cpp,
fmi2.cpp) has no way to return fmi2Error: it ignores what ``exit_initialization_mode``
returns, turns a False from ``do_step`` into fmi2Discard and any Python exception into
fmi2Fatal. So the FMI 2 slave raises (:class:`SlaveError`) on every failure
(``exitInitializationMode``, the ``get`` that initializes, a ``set`` of a fixed parameter
after initialization, ``doStep``): the host gets fmi2Fatal and makes no further call (the
wrapper has already released the instance). pythonfmu3's wrapper takes a status from
``do_step``: the FMI 3 slave's failed step returns fmi3Error (later steps return it again,
``terminate`` is quiet, a restored state revives the instance); its other failures raise
and give fmi3Fatal like FMI 2's.

State. ``getFMUstate`` / ``setFMUstate`` save and restore the slave's values and the
component's state (:meth:`fmu.component.Component.get_state`); a state serializes to JSON
text (numbers exactly, arrays tagged), so ``canGetAndSetFMUstate`` and
``canSerializeFMUstate`` are declared.
"""

from __future__ import annotations

import atexit
import copy
import json
import sys
import traceback
import weakref
from dataclasses import dataclass

import numpy as np

from ..component import EXPERIMENT_STOP, Variable, scalar_names, scalar_units
from ..component import JSON_PARAMETER as JSON
from ..components import BUILTIN
from .bundle import loaded_fingerprint
from .host import release_caches, settle
from .units import fmi_unit

JSON_PARAMETER = JSON.name
_MODULE_DICT_REFS: list = []
#: references that keep an instance alive after it raised into the wrapper (see _fatal)
_AFTER_FATAL: list = []
#: the instances of this FMU's package alive in the process (ids)
_LIVE: set[int] = set()
# and at exit, before the interpreter tears the modules down (an instance its host never freed)
atexit.register(release_caches, __name__.split(".")[0])


@dataclass(frozen=True)
class Scalar:
    """One FMI scalar variable of a component."""

    name: str
    type: str  # real, integer, boolean, string
    causality: str  # input, output, parameter
    variability: str  # continuous, discrete, fixed
    start: object  # None for outputs (initial="calculated")
    unit: str | None
    description: str
    variable: str  # the component variable it belongs to ("" for the JSON parameter)


def scalars(kind: str, cls=None) -> list[Scalar]:
    """The FMI scalars of component ``kind`` (of class ``cls``, default the built-in
    kind's), in value-reference order."""
    cls = cls or BUILTIN[kind]
    out = []
    for var in cls.variables:
        if not var.description:
            raise ValueError(f"{kind}.{var.name}: every exported variable needs a description")
        units = scalar_units(var)
        if var.type == "real":
            starts = list(var.start_value()) if var.causality != "output" else [None] * var.size
        else:
            starts = [var.default()]
        variability = {"parameter": "tunable" if var.tunable else "fixed"}.get(
            var.causality, "continuous" if var.type == "real" else "discrete")
        for i, sname in enumerate(scalar_names(var)):
            start = starts[i] if starts[i] is None or var.type != "real" else float(starts[i])
            out.append(Scalar(sname, var.type, var.causality, variability, start,
                              fmi_unit(units[i], f"{kind}.{sname}") if var.type == "real"
                              else None,
                              var.description + (f" [{i + 1}]" if var.size > 1 else ""),
                              var.name))
    out.append(Scalar(JSON.name, JSON.type, JSON.causality, "fixed", JSON.default(), None,
                      JSON.description, ""))
    return out


def hold_namespace(namespace: dict) -> None:
    """Keep a reference to an FMU script's module namespace, for good.

    pythonfmu 0.7's C++ wrapper releases, at every instantiation and before the slave's
    ``__init__`` runs, one reference to the script module's ``__dict__`` that it never took:
    the namespace is freed, and the next instance of that FMU in the process finds a dead
    module (or crashes the interpreter). The generated script holds one reference at import
    and every instance one more, which keeps the count above zero.
    """
    _MODULE_DICT_REFS.append(namespace)


class SlaveError(RuntimeError):
    """A problem inside the slave; the adapter logs its text as the FMU's error."""


class SlaveCore:
    """FMI-version-neutral behaviour; the adapters subclass it with pythonfmu's classes."""

    #: set by the generated FMU script
    component_kind: str = ""
    #: the component's class when it is not a built-in kind (a user's, fmu.export.user)
    component_class: type | None = None
    bundle_fingerprint: str = ""
    #: the model description's author, version, copyright and license (the generated script
    #: sets them from fmu.export.about; pythonfmu3 reads them from the instance)
    about: dict = {}

    def _component_type(self) -> type:
        return self.component_class or BUILTIN[self.component_kind]

    def _core_init(self, default_experiment) -> None:
        """Set up the slave (``default_experiment``: the FMI library's DefaultExperiment)."""
        # One reference per instance to the script's namespace (see hold_namespace).
        module = sys.modules.get(type(self).__module__)
        if module is not None:
            hold_namespace(vars(module))
        settle(self)  # the host's sys.path and sys.modules as they were (fmu.export.host)
        _LIVE.add(id(self))
        for name, value in self.about.items():
            setattr(self, name, value)
        #: the error that makes this instance unusable (logged when it happens, then raised
        #: or returned as the module docstring says)
        self.error: str | None = None
        if self.bundle_fingerprint and self.bundle_fingerprint != loaded_fingerprint():
            self.error = (
                f"{self.component_kind}: this FMU's bundled Duet sources and libraries "
                f"(fingerprint "
                f"{loaded_fingerprint()}) are not the ones it was built from "
                f"({self.bundle_fingerprint}); rebuild it (duet build-fmus)")
        self.scalars = scalars(self.component_kind, self.component_class)
        self.values: list = [s.start for s in self.scalars]
        self._given: set[str] = set()
        self._json_vr = len(self.scalars) - 1
        cls = self._component_type()
        self._vars: dict[str, Variable] = {v.name: v for v in cls.variables}
        first: dict[str, int] = {}
        for vr, s in enumerate(self.scalars):
            first.setdefault(s.variable, vr)
        self._slices = {n: slice(first[n], first[n] + v.size) for n, v in self._vars.items()}
        self._pack("input")
        self._pack("output")
        self._param_vr = {vr for vr, s in enumerate(self.scalars) if s.causality == "parameter"}
        self.component = cls()
        self._ready = False
        self._exited = False  # initialization mode ended
        self._tuned: set[str] = set()  # tunable parameters set since the last step
        self.default_experiment = default_experiment(start_time=0.0, stop_time=EXPERIMENT_STOP,
                                                     step_size=cls.default_period)
        if self.error is not None:
            self.report(self.error)

    def __del__(self):
        """The last instance of this FMU in the process is gone: its casadi Functions go
        now, while the interpreter is whole (fmu.export.host.release_caches)."""
        _LIVE.discard(id(self))
        if not _LIVE:
            release_caches(__name__.split(".")[0])

    # -- what both adapters share --------------------------------------------------------
    def register_scalars(self, types: dict, causality, variability, calculated,
                         extra: dict | None = None):
        """Register every scalar with the FMI version's variable classes and enums
        (``extra``: more keyword arguments per scalar)."""
        extra = extra or {}
        cls = self._component_type()
        self.description = (cls.__doc__ or self.component_kind).strip().split("\n\n")[0]
        me = weakref.ref(self)  # no cycle through the variables: freed when the host frees it
        for vr, s in enumerate(self.scalars):
            kw = dict(causality=getattr(causality, s.causality),
                      variability=getattr(variability, s.variability),
                      description=s.description,
                      getter=lambda vr=vr: me()._value_at(vr),
                      setter=lambda x, vr=vr: me().core_set((vr,), (x,)), **extra.get(s, {}))
            if s.causality == "output":
                kw["initial"] = calculated
            else:
                kw["start"] = s.start
            self.register_variable(types[s.type](s.name, **kw))

    def describe_tool(self, root) -> None:
        """The model description's generationTool: Duet's version (set by the generated
        script, fmu.export.about) and the wrapper's name pythonfmu wrote there."""
        if getattr(self, "version", None):
            root.set("generationTool", f"Duet {self.version} (fmu.export, on "
                                       f"{root.get('generationTool')})")

    # FMI calls (a failure is logged, then raised or returned: see the module docstring)
    def exit_initialization_mode(self):
        try:
            self.guarded(self.core_exit_initialization)
        except SlaveError as exc:
            raise self._fatal(exc) from None

    def do_step(self, current_time: float, step_size: float):
        try:
            self.guarded(self.core_do_step, current_time, step_size)
        except SlaveError as exc:
            return self.step_failed(exc)
        self.after_step(current_time + step_size)
        return True

    def step_failed(self, exc: SlaveError):
        """What ``do_step`` gives the wrapper for a failed step (FMI 2: raise, Fatal)."""
        raise self._fatal(exc) from None

    def _fatal(self, exc: SlaveError) -> SlaveError:
        """``exc``, to be raised into pythonfmu's wrapper (which answers Fatal).

        The wrapper then releases its references to the instance, its class and its log
        queue (cleanPyObject in PySlaveInstance.cpp), and releases them once more when the
        host frees the instance, which then reads freed memory (a crash, now and then, of a
        host that calls fmi2FreeInstance after the Fatal). One reference to each per raise,
        and one for the free, keeps them alive: a dead instance is kept, not freed twice.
        """
        refs = (self, type(self), self.log_queue)
        if not getattr(self, "_raised", False):
            self._raised = True
            _AFTER_FATAL.extend(refs)
        _AFTER_FATAL.extend(refs)
        return exc

    # -- state -----------------------------------------------------------------------------
    def _get_fmu_state(self) -> dict:
        """The slave's values and the component's state (module docstring)."""
        return copy.deepcopy({
            "duet_fmu_state": 1, "kind": self.component_kind, "values": self._all_values(),
            "given": sorted(self._given), "exited": self._exited,
            "tuned": sorted(self._tuned), "error": self.error,
            "component": self.component.get_state() if self._ready else None})

    def _set_fmu_state(self, state) -> None:
        try:
            self.core_set_state(state)
        except Exception as exc:
            self.error = self.describe(exc)
            self.report(self.error)
            raise self._fatal(SlaveError(self.error)) from None

    def core_set_state(self, state) -> None:
        if not (isinstance(state, dict) and state.get("duet_fmu_state") == 1
                and state.get("kind") == self.component_kind
                and len(state.get("values", ())) == len(self.values)):
            raise SlaveError(f"{self.component_kind}: setFMUstate was given a state that is "
                             "not one of this FMU's")
        state = copy.deepcopy(state)
        saved = state["values"]
        self._load_values(saved)
        self._given, self._tuned = set(state["given"]), set(state["tuned"])
        self._exited, self.error = state["exited"], state["error"]
        if state["component"] is None:
            self._ready = False
            return
        if not self._ready:
            self._initialize_component()  # with the restored parameters (writes outputs)
        self.component.set_state(state["component"])
        self._load_values(saved)  # the outputs as they were saved
        self._ready = True

    @staticmethod
    def _fmu_state_to_bytes(state) -> bytes:
        return json.dumps(_to_json(state), allow_nan=True).encode("utf-8")

    @staticmethod
    def _fmu_state_from_bytes(data: bytes):
        return _from_json(json.loads(bytes(data).decode("utf-8")))

    def after_step(self, t_end: float) -> None:
        """Hook for the adapter (FMI 3 keeps its time variable)."""

    def terminate(self):
        if self.error is None:  # after a failure there is nothing left to end
            try:
                self.guarded(self.core_terminate)
            except SlaveError as exc:
                raise self._fatal(exc) from None

    # -- values ----------------------------------------------------------------------------
    # Inputs and outputs live in two packed lists in value-reference order (``_in_list``,
    # ``_out_list``), parameters in ``values``. The importer's one set of all inputs and one
    # get of all outputs per step (the order of the model description) take or give a whole
    # list at once; any other selection goes scalar by scalar.
    def _pack(self, causality: str) -> None:
        """The packed store of the inputs or the outputs: value references, positions,
        each variable's slice of the store, the list itself (the scalars' starts)."""
        vrs = [vr for vr, s in enumerate(self.scalars) if s.causality == causality]
        names = [n for n, v in self._vars.items() if v.causality == causality]
        slices, k = [], 0
        for n in names:
            slices.append((n, slice(k, k + self._vars[n].size)))
            k += self._vars[n].size
        pos = {vr: i for i, vr in enumerate(vrs)}
        starts = [self.scalars[vr].start for vr in vrs]
        if causality == "input":
            self._in_vrs, self._in_pos, self._in, self._in_list = vrs, pos, slices, starts
        else:
            self._out_vrs, self._out_pos, self._out, self._out_list = vrs, pos, slices, starts

    def _value_at(self, vr: int):
        """One scalar's value, wherever it is kept."""
        i = self._out_pos.get(vr)
        if i is not None:
            return self._out_list[i]
        i = self._in_pos.get(vr)
        return self._in_list[i] if i is not None else self.values[vr]

    def _store_at(self, vr: int, x) -> None:
        """Set one scalar's value, wherever it is kept."""
        i = self._in_pos.get(vr)
        if i is not None:
            self._in_list[i] = x
            return
        i = self._out_pos.get(vr)
        if i is not None:
            self._out_list[i] = x
        else:
            self.values[vr] = x

    def _all_values(self) -> list:
        """Every scalar's value in value-reference order (for a state)."""
        v = list(self.values)
        for vr, x in zip(self._in_vrs, self._in_list, strict=True):
            v[vr] = x
        for vr, x in zip(self._out_vrs, self._out_list, strict=True):
            v[vr] = x
        return v

    def _load_values(self, values: list) -> None:
        """Put every scalar's value back (the inverse of :meth:`_all_values`)."""
        self.values = list(values)
        self._in_list = [values[vr] for vr in self._in_vrs]
        self._out_list = [values[vr] for vr in self._out_vrs]

    def core_get(self, vrs) -> list:
        # After a failure the values as they were (the failure was reported when it came),
        # unless the outputs were never computed: their None would leave a Python error
        # behind in the wrapper's conversion (fmpy: SystemError), so that get fails.
        if not self._ready:
            try:
                self.guarded(self._initialize_component)
            except SlaveError as exc:
                raise self._fatal(exc) from None
        if vrs == self._out_vrs:  # all outputs: the list a step made (never changed after)
            return self._out_list
        return [self._value_at(r) for r in vrs]

    def core_set(self, vrs, values) -> None:
        if vrs == self._in_vrs:  # all inputs, the importer's call before each step
            # the wrapper's new list, kept as it is (it drops its reference after the call)
            self._in_list = values if type(values) is list else list(values)
            return
        if not self._param_vr.isdisjoint(vrs):
            if self._exited:
                hit = self._param_vr.intersection(vrs)
                fixed = sorted({self.scalars[r].name for r in hit
                                if self.scalars[r].variability != "tunable"})
                if fixed:
                    self.error = (f"{self.component_kind}: parameter(s) {', '.join(fixed)} "
                                  "are fixed; set them before initialization ends")
                    self.report(self.error)
                    raise self._fatal(SlaveError(self.error))
                for r, x in zip(vrs, values, strict=False):
                    self._store_at(r, x)
                self._tuned.update(self.scalars[r].variable for r in hit)
                return
            for r in self._param_vr.intersection(vrs):
                self._given.add(self.scalars[r].variable or JSON_PARAMETER)
            self._ready = False  # a parameter changed: set the component up again
        for r, x in zip(vrs, values, strict=False):
            self._store_at(r, x)

    # -- lifecycle -------------------------------------------------------------------------
    def _parameters(self) -> dict:
        text = self.values[self._json_vr]
        try:
            extra = json.loads(text or "{}")
        except json.JSONDecodeError as exc:
            raise SlaveError(f"{self.component_kind}: parameter {JSON_PARAMETER!r} is not "
                             f"JSON ({exc})") from None
        if not isinstance(extra, dict):
            raise SlaveError(f"{self.component_kind}: parameter {JSON_PARAMETER!r} must be a "
                             "JSON object")
        for name in extra:
            if name in self._vars and name in self._given:
                raise SlaveError(f"{self.component_kind}: parameter {name!r} is given both as "
                                 f"an FMI variable and in {JSON_PARAMETER!r}")
            if name in self._vars:
                raise SlaveError(f"{self.component_kind}: {name!r} has an FMI variable; set "
                                 f"it there, not in {JSON_PARAMETER!r}")
        params = {name: self._value_of(name) for name in sorted(self._given - {JSON_PARAMETER})}
        params.update(extra)
        return params

    def _value_of(self, name: str):
        """A parameter's current value as the component takes it."""
        var = self._vars[name]
        vals = self.values[self._slices[name]]
        c = var.coerce(vals if var.type == "real" else vals[0])
        return c if var.size > 1 else c[0]

    def _initialize_component(self) -> None:
        self.component.setup(self._parameters())
        self.component.initialize()
        self._read_outputs()
        self._ready = True

    def _read_outputs(self) -> None:
        """The component's outputs as a new packed list: one ``tolist`` per output into one
        list (for a handful of small float arrays about twice as fast as concatenating them
        first); outputs that are not arrays or not of the declared total size go through
        :meth:`_checked`, which converts them or names the wrong one."""
        out = self.component.get_outputs()
        flat: list = []
        try:
            for name, _ in self._out:
                flat += out[name].tolist()
        except (AttributeError, TypeError):  # not an array, or a 0-d one
            flat = []
        if len(flat) != len(self._out_vrs):
            flat = self._checked(out)
        self._out_list = flat

    def _checked(self, out: dict) -> list:
        """The outputs as floats, each checked against its declared size."""
        flat: list = []
        for name, sl in self._out:
            a = np.asarray(out[name], dtype=float).reshape(-1)
            if a.size != sl.stop - sl.start:
                raise SlaveError(f"{self.component_kind}: output {name!r} has {a.size} "
                                 f"values, its variable declares {sl.stop - sl.start}")
            flat += a.tolist()
        return flat

    def core_exit_initialization(self) -> None:
        self._exited = True
        if not self._ready:
            self._initialize_component()

    def guarded(self, fn, *args) -> None:
        """Run ``fn``; on an exception remember it, log it and raise :class:`SlaveError`
        (an instance that failed before raises its first error again)."""
        if self.error is not None:
            raise SlaveError(self.error)  # logged when it happened
        try:
            fn(*args)
        except Exception as exc:
            self.error = self.describe(exc)
            self.report(self.error)
            raise SlaveError(self.error) from None

    def report(self, text: str) -> None:
        """Log ``text`` with error status (the adapter knows its FMI version's enum)."""
        raise NotImplementedError

    def core_do_step(self, t: float, h: float) -> None:
        if not self._ready:
            self._initialize_component()
        if self._tuned:
            changes = {n: self._value_of(n) for n in sorted(self._tuned)}
            self._tuned.clear()
            self.component.tune(changes)
        # One new array of all inputs per step; each input a view of it (never written to
        # afterwards). Sizes hold by construction: set_inputs' checks are skipped.
        buf = np.array(self._in_list, dtype=float)
        inputs = self.component.inputs
        for name, sl in self._in:
            inputs[name] = buf[sl]
        self.component.do_step(t, h)
        self._read_outputs()

    def core_terminate(self) -> None:
        self.component.terminate()

    @staticmethod
    def describe(exc: BaseException) -> str:
        """The text an FMU logs for an exception: message and the Python traceback."""
        if isinstance(exc, SlaveError | ValueError):
            return str(exc)
        return "".join(traceback.format_exception(exc)).rstrip()


def _to_json(obj):
    """A state as JSON values: arrays and tuples tagged, numpy scalars as Python numbers."""
    if isinstance(obj, np.ndarray):
        return {"__ndarray__": _to_json(obj.tolist()), "dtype": obj.dtype.str,
                "shape": list(obj.shape)}
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, tuple):
        return {"__tuple__": [_to_json(x) for x in obj]}
    if isinstance(obj, list):
        return [_to_json(x) for x in obj]
    if isinstance(obj, dict):
        if not all(isinstance(k, str) for k in obj):
            raise SlaveError(f"state keys must be text, got {sorted(map(repr, obj))}")
        return {k: _to_json(v) for k, v in obj.items()}
    if obj is None or isinstance(obj, bool | int | float | str):
        return obj
    raise SlaveError(f"a state cannot hold a {type(obj).__name__}")


def _from_json(obj):
    if isinstance(obj, dict):
        if "__ndarray__" in obj:
            return np.array(obj["__ndarray__"], dtype=np.dtype(obj["dtype"])).reshape(
                obj["shape"])
        if "__tuple__" in obj:
            return tuple(_from_json(x) for x in obj["__tuple__"])
        return {k: _from_json(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_from_json(x) for x in obj]
    return obj
