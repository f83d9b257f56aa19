"""Compile every law's step functions into build/casadi ahead of a run or the tests.

``python -m controller.build_laws`` (the Makefile's set-up for ``make run`` and
``make test``) builds each function of controller.laws that is not in the cache yet, in
parallel (one compiler per core), and prints what it built and how long it took; a library
whose sources did not change is kept.
"""

from __future__ import annotations

import sys
import time

from . import codegen, laws


def build(functions: dict, label: str = "functions") -> int:
    """Build ``functions`` (name -> casadi Function) and print one line each, then a total."""
    t_all = time.perf_counter()
    cc = codegen.compiler()
    if cc is None:
        print("build_laws: no C compiler (or DUET_CODEGEN=interpreted): the laws run on "
              "casadi's interpreter")
        return 0
    names = list(functions)
    fresh = [not codegen.library_path(functions[n]).exists() for n in names]
    sos = codegen.build_all([functions[n] for n in names], cc)
    for name, so, new in zip(names, sos, fresh, strict=True):
        if so is None:
            print(f"build_laws: cannot write {codegen.cache_dir()}: {name} stays interpreted")
        elif new:
            print(f"build_laws: {name:<24} built  {so.name}")
    n_new = sum(fresh)
    print(f"build_laws: {len(names)} {label} ({n_new} built, {len(names) - n_new} up to date) "
          f"in {time.perf_counter() - t_all:.1f} s ({cc})")
    return 0


def main() -> int:
    return build({name: laws.symbolic(name) for name in laws.FUNCTIONS}, "law functions")


if __name__ == "__main__":
    sys.exit(main())
