"""Native FMI co-simulation FMUs (C, no Python) generated from a law's casadi step Function.

``build_native_fmu(NativeLaw(...), 2 | 3, out_dir)`` writes ``<name>.fmu`` with
``modelDescription.xml`` and ``binaries/linux64/<name>.so`` (FMI 2) or
``binaries/x86_64-linux/<name>.so`` (FMI 3); :mod:`.spec` says how a law is described.

Semantics of the FMU (``c/core.c``), as equations: with x the law's state, u the inputs, p
the parameters, y the outputs and P the period, ``doStep(t, h)`` takes n = h / P internal
steps when |h - n P| <= 1 ns and n >= 1 (any other h is an error; a law without a period,
``period=None``, takes any h > 0 as n = 1),

    (x_{k+1}, y_{k+1}) = step(x_k, u, p),   k = 0 .. n-1,   u and p held over the step,

and afterwards the outputs are y_n, the time t + h. A law may read the time (role
``("time", "time")``): t + (k + 1) P at its k-th step. A law without a period (a memoryless
function of time and inputs) takes any h > 0 as one evaluation at t + h, and is evaluated
at ``exitInitializationMode`` too, so its outputs hold y(t_start) from then on. x_0 is
``initial_state``; before the first step y holds the outputs' declared starts (zeros unless
declared). Fixed parameters are set before ``exitInitializationMode``, tunable ones (and
inputs) at any time before ``terminate``; a value takes effect at the next step. A step
that fails (an input refused by one of the law's guards, with the component's message, or
a non-finite result of the Function) changes nothing.

Errors. Every refused call (a value reference that names no variable of that type, a
non-finite real, a string not among its choices, a step that is no multiple of P, a call
in the wrong mode, an unsupported function) logs its message through the host's logger
with the Error status and returns fmi2Error / fmi3Error; the instance is then failed until
it is reset or given a saved FMU state: values may be read and the instance freed.

State. An FMU state is a copy of the instance's values (parameters, inputs, outputs, law
state, time, mode); serialized, it is a header (magic, token, size) and those bytes, so a
state is accepted only by the FMU that wrote it, on the same platform.
"""

from .build import build_native_fmu
from .spec import NativeLaw

__all__ = ["NativeLaw", "build_native_fmu"]
