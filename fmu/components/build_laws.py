"""Compile every law a component calls, ahead of a run or the tests (the Makefile's set-up).

``python -m fmu.components.build_laws`` sets each built-in law component up with its default
parameters while :func:`controller.codegen.collecting` records the Functions it asks to be
compiled (the laws of controller.laws, the MPC's QP data for its horizon and model, the
contact QP's grasp rows), then compiles them all into build/casadi at once, one compiler per
core (:func:`controller.build_laws.build`). A library whose sources did not change is kept,
so this takes a fraction of a second when nothing changed.
"""

from __future__ import annotations

import sys

from controller import build_laws, codegen

from . import BUILTIN

#: kinds without compiled laws of their own (the plant is DART)
SKIP = ("plant",)


def functions() -> dict:
    """name -> Function of every library the built-in components load with their defaults."""
    found = {}
    with codegen.collecting() as fs:
        for kind, cls in BUILTIN.items():
            if kind in SKIP:
                continue
            c = cls()
            c.setup({})
            c.initialize()
            c.terminate()
    for f in fs:
        found.setdefault(codegen.library_name(f), f)
    return {f.name(): f for f in found.values()}


def main() -> int:
    return build_laws.build(functions(), "compiled functions of the components")


if __name__ == "__main__":
    sys.exit(main())
