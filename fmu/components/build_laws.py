"""Compile every law a component calls, ahead of a run or the tests (the Makefile's set-up).

``python -m fmu.components.build_laws`` runs ``controller.build_laws`` (the functions of
controller.laws) and then sets each built-in law component up with its default parameters,
which compiles the functions whose structure the component chooses (the MPC's QP data for
its horizon and model, the contact QP's grasp rows) into build/casadi. A library whose
sources did not change is kept, so this takes a fraction of a second when nothing changed.
"""

from __future__ import annotations

import sys
import time

from controller import build_laws, codegen

from . import BUILTIN

#: kinds without compiled laws of their own (the plant is DART)
SKIP = ("plant",)


def main() -> int:
    rc = build_laws.main()
    if rc or codegen.compiler() is None:
        return rc
    t_all = time.perf_counter()
    before = set(codegen.used)
    for kind, cls in BUILTIN.items():
        if kind in SKIP:
            continue
        t = time.perf_counter()
        c = cls()
        c.setup({})
        c.initialize()
        c.terminate()
        new = sorted(set(codegen.used) - before)
        before |= set(new)
        if new:
            print(f"build_laws: {kind:<20} {time.perf_counter() - t:6.1f} s  loads "
                  f"{', '.join(new)}")
    print(f"build_laws: the components' laws in {time.perf_counter() - t_all:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
