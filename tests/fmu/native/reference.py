"""A native law stepped in Python by casadi itself: what the FMU's outputs must equal."""

from __future__ import annotations

import numpy as np

from fmu.native import NativeLaw


def parameter_values(law: NativeLaw, given: dict | None = None) -> dict[str, np.ndarray]:
    """Each parameter as the real vector ``step`` takes (string: its code)."""
    given = given or {}
    out = {}
    for v in law.variables:
        if v.causality != "parameter":
            continue
        val = given.get(v.name, v.default())
        if v.type == "string":
            val = law.choices[v.name].index(val)
        out[v.name] = np.atleast_1d(np.asarray(val, float))
    return out


def run(law: NativeLaw, inputs: list[dict], substeps: int = 1, params: dict | None = None,
        tuned: dict | None = None) -> list[np.ndarray]:
    """Outputs (the FMU's output scalars, in order) after each of the communication steps,
    each ``substeps`` calls of ``step`` with that step's inputs; ``tuned`` maps a step's
    index to the parameters that change from that step on."""
    f = law.step
    state = {s: np.asarray(x, float).reshape(-1) for s, x in law.initial_state.items()}
    prm = parameter_values(law, params)
    outputs = [v.name for v in law.variables if v.causality == "output"]
    rows = []
    for k, u in enumerate(inputs):
        if tuned and k in tuned:
            params = {**(params or {}), **tuned[k]}
            prm = parameter_values(law, params)
        for _ in range(substeps):
            args = []
            for n in f.name_in():
                kind, target = law.roles[n]
                src = state if kind == "state" else (u if kind == "input" else prm)
                args.append(np.asarray(src[target], float).reshape(-1))
            res = f.call(dict(zip(f.name_in(), args, strict=True)))
            out = {}
            for n, (kind, target) in law.outputs.items():
                val = np.asarray(res[n]).reshape(-1, order="F")
                (state if kind == "state" else out)[target] = val
        rows.append(np.concatenate([out[n] for n in outputs]))
    return rows
