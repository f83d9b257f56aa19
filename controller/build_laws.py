"""Compile every law's step functions into build/casadi ahead of a run or the tests.

``python -m controller.build_laws`` (the Makefile's set-up for ``make run`` and
``make test``) builds each function of controller.laws that is not in the cache yet and
prints what it built and how long it took; a library whose sources did not change is kept.
"""

from __future__ import annotations

import sys
import time

from . import codegen, laws


def main() -> int:
    t_all = time.perf_counter()
    cc = codegen.compiler()
    if cc is None:
        print("build_laws: no C compiler (or DUET_CODEGEN=interpreted): the laws run on "
              "casadi's interpreter")
        return 0
    for name in laws.FUNCTIONS:
        t = time.perf_counter()
        f = laws.symbolic(name)
        so = codegen.cache_dir() / f"{codegen.library_name(f)}.so"
        fresh = not so.exists()
        if codegen.build(f, cc) is None:
            print(f"build_laws: cannot write {so.parent}: {name} stays interpreted")
            continue
        what = "built" if fresh else "up to date"
        print(f"build_laws: {name:<20} {what:<11} {time.perf_counter() - t:6.1f} s  {so}")
    print(f"build_laws: {len(laws.FUNCTIONS)} functions in {time.perf_counter() - t_all:.1f} s "
          f"({cc})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
