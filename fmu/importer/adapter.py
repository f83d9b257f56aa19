"""FMUs as components: an FMI 2 or FMI 3 co-simulation FMU behind the Component interface.

``FMUComponent(path, name)`` takes the FMU's variables from its model description (vectors
from structured names, :mod:`fmu.importer.archive`) and runs it with fmpy's
``FMU2Slave`` / ``FMU3Slave``. A step calls the FMU's C functions directly (ctypes function
objects of its own, argument types declared, the status checked here as fmpy checks it,
without fmpy's Python wrapper per call): one set call for all inputs, one doStep, one get
call for all outputs, on ctypes arrays of value references and values allocated once, filled
and read through numpy views of their buffers. The outputs of a step are one new array
(each output a view of it) that the adapter never writes to afterwards, so a caller may
keep them.

Parameters of a run configuration go to the FMU's parameters of the same name; those it has
no variable for go, as JSON, into its string parameter ``parameters`` when it has one (Duet's
FMUs do). Every problem is an :class:`FMUError` naming the FMU and what is wrong; a failed
FMI call carries the FMU's own log.
"""

from __future__ import annotations

import ctypes
import json
from pathlib import Path

import numpy as np

from ..component import Component
from .archive import (
    JSON_PARAMETER,
    MAX_UNPACKED,
    FMUError,
    cleanup,
    extracted,
    group_variables,
    model_description,
    prepare_python_fmu,
    split_parameters,
)

_LOADED: list[str] = []  # FMUs instantiated in this process (see fmus_loaded)
_ABANDONED: list = []  # instances that returned Fatal: kept, as the FMI standard asks
FATAL = 4  # fmi2Fatal, fmi3Fatal


def fmus_loaded() -> bool:
    """Whether this process instantiated an FMU.

    pythonfmu's and pythonfmu3's native wrappers run a finalizer when the process exits
    that reads state their own static destructors have already freed (upstream: PythonFMU
    issue 228, "free(): corrupted unsorted chunks" after a simulation); it aborts the
    process now and then, after all work is done. Duet's own entry points (the CLI, the
    test session, the benchmark) therefore end such a process with ``os._exit`` once
    their output is flushed.
    """
    return bool(_LOADED)


def exit_now(code: int) -> None:
    """Flush, remove the FMUs' extraction folder (the last thing that needs doing: modules
    were loaded from it) and end the process without running native finalizers (see
    fmus_loaded)."""
    import os
    import sys

    sys.stdout.flush()
    sys.stderr.flush()
    cleanup()
    os._exit(code)


class _Buffer:
    """The real inputs or outputs of an FMU as one ctypes call takes them: value references
    ``refs``, the values ``values`` (a ctypes array), ``view`` (the same memory as numpy) and
    each variable's ``slices`` of it."""

    __slots__ = ("refs", "values", "view", "slices")

    def __init__(self, refs, values, view, slices):
        self.refs, self.values, self.view, self.slices = refs, values, view, slices


class FMUComponent(Component):
    """An FMU run through fmpy, stepping like an in-process component."""

    def __init__(self, path: str | Path, name: str, max_unpacked: int = MAX_UNPACKED):
        self.path = Path(path)
        self.name = name
        self.max_unpacked = int(max_unpacked)
        self.md = model_description(self.path)
        self.variables, self._scalars = group_variables(self.md)
        for v in self.variables:
            if v.causality in ("input", "output") and v.type != "real":
                raise FMUError(f"FMU {self.path}: {v.causality} {v.name!r} is a {v.type}; "
                               "connections carry reals only")
        self.version = int(self.md.fmiVersion[0])
        self._fmu = None
        self.log: list[str] = []
        super().__init__()

    def accepts_any_parameter(self) -> bool:
        return any(v.name == JSON_PARAMETER for v in self.variables)

    def setup(self, parameters: dict | None = None) -> None:
        params = dict(parameters or {})
        split_parameters(self.variables, params, f"FMU {self.path}")  # checks, early
        self.parameters = params

    # -- FMI plumbing ------------------------------------------------------------------------
    def _fail(self, what: str, exc: BaseException | None = None) -> FMUError:
        self._failed = True
        if getattr(exc, "status", None) == FATAL:
            # FMI 2 and 3: after Fatal no further call, not even freeInstance (pythonfmu's
            # wrapper has already released the slave's objects: freeing it again crashes)
            self._fatal = True
        detail = f" ({exc})" if exc is not None and str(exc) else ""
        # The FMU's own error message: its last ERROR, else its last FATAL (pythonfmu's
        # wrapper follows the slave's logged error with a FATAL "unknown error").
        errors = [m for m in self.log if m.startswith("[ERROR]")] or \
            [m for m in self.log if m.startswith("[FATAL]")]
        said = errors[-1] if errors else (self.log[-1] if self.log else "")
        said = said.strip().splitlines()[-1] if said.strip() else "the FMU logged nothing"
        # One line: what failed and the FMU's last word (a Python FMU's last line of its
        # traceback); the whole log goes with the error (a run writes it to fmu.log).
        err = FMUError(f"FMU {self.path} ({self.name}): {what} failed{detail}: {said}")
        err.log = list(self.log)
        return err

    def _logged_error(self) -> bool:
        return any(m.startswith(("[ERROR]", "[FATAL]")) for m in self.log)

    def _logger2(self, env, instance, status, category, message):
        self.log.append(f"[{_status(status)}] {_text(message)}")

    def _logger3(self, env, status, category, message):
        self.log.append(f"[{_status(status)}] {_text(message)}")

    def _arrays(self, causality: str):
        names = [v.name for v in self.variables
                 if v.causality == causality and v.type == "real"]
        vrs = [sv.valueReference for n in names for sv in self._scalars[n]]
        vr_arr = (ctypes.c_uint32 * len(vrs))(*vrs)
        val_arr = (ctypes.c_double * len(vrs))()
        view = np.frombuffer(val_arr, dtype=np.float64) if vrs else np.zeros(0)
        slices, k = {}, 0
        for n in names:
            size = len(self._scalars[n])
            slices[n] = slice(k, k + size)
            k += size
        return _Buffer(vr_arr, val_arr, view, slices)

    def _set_parameters(self, params: dict) -> None:
        f = self._fmu
        where = f"FMU {self.path} ({self.name})"
        assigned, extra = split_parameters(self.variables, params, where)
        setters = {"real": f.setReal if self.version == 2 else f.setFloat64,
                   "integer": f.setInteger if self.version == 2 else f.setInt32,
                   "boolean": f.setBoolean, "string": f.setString}
        if extra:
            assigned.append((self.variable(JSON_PARAMETER), [json.dumps(extra)]))
        for var, values in assigned:
            try:
                setters[var.type]([sv.valueReference for sv in self._scalars[var.name]],
                                  values)
            except Exception as exc:
                raise self._fail(f"setting parameter {var.name!r}", exc) from None

    def initialize(self) -> None:
        from fmpy import fmi2, fmi3

        unzip = extracted(self.path, self.max_unpacked)
        prepare_python_fmu(unzip, f"FMU {self.path} ({self.name})")
        md = self.md
        kw = dict(guid=md.guid, unzipDirectory=str(unzip),
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName=self.name)
        try:
            if self.version == 2:
                self._fmu = fmi2.FMU2Slave(**kw)
                self._cb = fmi2.fmi2CallbackFunctions()
                self._cb.logger = fmi2.fmi2CallbackLoggerTYPE(self._logger2)
                self._cb.allocateMemory = fmi2.fmi2CallbackAllocateMemoryTYPE(fmi2.calloc)
                self._cb.freeMemory = fmi2.fmi2CallbackFreeMemoryTYPE(fmi2.free)
                self._fmu.instantiate(callbacks=self._cb, loggingOn=True)
            else:
                self._fmu = fmi3.FMU3Slave(**kw)
                self._fmu.instantiate(loggingOn=True, logMessage=self._logger3)
        except FMUError:
            raise
        except Exception as exc:
            raise self._fail("instantiation", exc) from None
        _LOADED.append(str(self.path))
        if self._logged_error():
            raise self._fail("instantiation")
        self._set_parameters(self.parameters)
        f = self._fmu
        try:
            if self.version == 2:
                f.setupExperiment(startTime=0.0)
                f.enterInitializationMode()
                f.exitInitializationMode()
            else:
                f.enterInitializationMode(startTime=0.0)
                f.exitInitializationMode()
        except Exception as exc:
            raise self._fail("initialization", exc) from None
        if self._logged_error():  # Duet's FMUs report a failed initialization in their log
            raise self._fail("initialization")
        self._in = self._arrays("input")
        self._out_arr = self._arrays("output")
        self._bind_calls()
        for v in self.of("input"):
            self._in.view[self._in.slices[v.name]] = v.start_value()
        self._fetch()

    def _bind_calls(self) -> None:
        """The C functions of a step with their arguments made once (module docstring)."""
        f, v = self._fmu, self.version
        inst = ctypes.c_void_p(f.component)
        real = ctypes.POINTER(ctypes.c_double)
        vals = [ctypes.c_void_p, ctypes.POINTER(ctypes.c_uint32), ctypes.c_size_t, real]
        if v == 3:
            vals.append(ctypes.c_size_t)
        self._set_fn = _c_function(f, ("fmi2SetReal", "fmi3SetFloat64")[v - 2], vals)
        self._get_fn = _c_function(f, ("fmi2GetReal", "fmi3GetFloat64")[v - 2], vals)
        vr, val = self._in.refs, self._in.values
        ovr, oval = self._out_arr.refs, self._out_arr.values
        n, m = ctypes.c_size_t(len(vr)), ctypes.c_size_t(len(ovr))
        self._set_args = (inst, vr, n, val) + ((n,) if v == 3 else ())
        self._get_args = (inst, ovr, m, oval) + ((m,) if v == 3 else ())
        if v == 2:
            self._step_fn = _c_function(f, "fmi2DoStep", [ctypes.c_void_p, ctypes.c_double,
                                                          ctypes.c_double, ctypes.c_int])
            self._step_tail = (ctypes.c_int(1),)
        else:
            flag = ctypes.POINTER(ctypes.c_bool)
            self._step_fn = _c_function(f, "fmi3DoStep", [
                ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_bool, flag, flag,
                flag, real])
            self._flags = [ctypes.c_bool() for _ in range(3)]
            self._last = ctypes.c_double()
            self._step_tail = (ctypes.c_bool(True), *map(ctypes.byref, self._flags),
                               ctypes.byref(self._last))
        self._inst = inst
        self._names = (("fmi2SetReal", "fmi2DoStep", "fmi2GetReal") if v == 2 else
                       ("fmi3SetFloat64", "fmi3DoStep", "fmi3GetFloat64"))

    def _fetch(self) -> None:
        vr, view, slices = self._out_arr.refs, self._out_arr.view, self._out_arr.slices
        if len(vr):
            status = self._get_fn(*self._get_args)
            if status > _WARNING:
                exc = CallFailed(self._names[2], status)
                raise self._fail("getting the outputs", exc)
        snap = view.copy()  # the step's outputs: a new array, never written to after
        self._outputs = {name: snap[sl] for name, sl in slices.items()}

    def tune(self, changes: dict) -> None:
        """Set tunable parameters of the running FMU (they take effect at its next step)."""
        for name in changes:
            var = self.variable(name)
            if var.causality != "parameter":
                raise FMUError(f"FMU {self.path} ({self.name}): {name!r} is not a parameter")
        before = len(self.log)
        self._set_parameters(changes)
        self.parameters = {**self.parameters, **changes}
        if any(m.startswith(("[ERROR]", "[FATAL]")) for m in self.log[before:]):
            raise self._fail(f"tuning {', '.join(changes)}")

    def set_inputs(self, values: dict) -> None:
        view, slices = self._in.view, self._in.slices
        for name, v in values.items():
            sl = slices.get(name)
            if sl is None:
                raise FMUError(f"FMU {self.path} ({self.name}): no input {name!r}")
            view[sl] = v

    def do_step(self, t: float, h: float) -> None:
        status = self._set_fn(*self._set_args) if len(self._in.refs) else 0
        if status > _WARNING:
            exc = CallFailed(self._names[0], status)
            raise self._fail(f"doStep at t = {t:.6g} s", exc)
        status = self._step_fn(self._inst, t, h, *self._step_tail)
        if status > _WARNING:
            exc = CallFailed(self._names[1], status)
            raise self._fail(f"doStep at t = {t:.6g} s", exc)
        self._fetch()

    def get_outputs(self) -> dict:
        return self._outputs

    def terminate(self) -> None:
        f, self._fmu = self._fmu, None
        if f is not None and getattr(self, "_fatal", False):
            _ABANDONED.append(f)  # never called again, never freed (see _fail)
            return
        if f is not None and getattr(f, "component", None):
            try:
                if not getattr(self, "_failed", False):
                    f.terminate()
            finally:
                try:
                    f.freeInstance()
                except Exception:  # an FMU in error may refuse to be freed
                    pass


class CallFailed(Exception):
    """An FMI function returned a status above warning (as fmpy's FMICallException)."""

    def __init__(self, function: str, status: int):
        super().__init__(f"{function} failed with status {status} ({_status(status).lower()})")
        self.status = status


_WARNING = 1  # fmi2Warning, fmi3Warning: a higher status fails the call (as fmpy has it)


def _c_function(fmu, name: str, argtypes: list):
    """A ctypes function object of the FMU's C function ``name``, of its own (fmpy's, which
    ``fmu`` uses, keeps its settings), with ``argtypes`` and an int status."""
    fn = fmu.dll[name]
    fn.argtypes = argtypes
    fn.restype = ctypes.c_int
    return fn


def _status(code) -> str:
    names = ["OK", "WARNING", "DISCARD", "ERROR", "FATAL", "PENDING"]
    return names[code] if 0 <= code < len(names) else str(code)


def _text(message) -> str:
    if isinstance(message, bytes):
        return message.decode("utf-8", "replace")
    return str(message)
