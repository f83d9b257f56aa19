"""What a Duet FMU leaves of itself in the Python process that loads it: only its own
``duet_<hash>`` package (see :mod:`fmu.export.bundle`).

pythonfmu's and pythonfmu3's native wrappers insert the FMU's resources folder at
``sys.path[0]`` and import the FMU's script by name each time they create a slave. The
slave's constructor (:func:`settle`) takes that folder out of ``sys.path`` again and drops
the script module from ``sys.modules``, so the next instantiation imports the script of
its own (maybe newly extracted) folder, and the script reloads the bundled package when the
one in ``sys.modules`` came from another folder (one its host may have deleted since).

Exit. The wrappers' library keeps a static ``std::shared_ptr`` to its interpreter state and
a library destructor that resets it; at process exit the C++ static destructor frees the
state first and the library destructor then resets the freed pointer again (PythonFMU
issue 228: glibc aborts now and then). When the host is a Python program (the wrapper did
not start the interpreter), that state holds nothing (its thread has ended already), and
resetting it early is harmless: :func:`settle` registers an ``atexit`` handler that calls
the wrapper's exported ``finalizePythonInterpreter`` before the interpreter ends, so the
pointer is empty when the destructors run and both do nothing. In a host that is not a
Python program (the wrapper owns the interpreter, e.g. libcosim) nothing is changed.
"""

from __future__ import annotations

import atexit
import ctypes
import os
import sys
from pathlib import Path

#: set while duet build-fmus runs pythonfmu's builder (which puts the path in itself)
BUILDING = "DUET_FMU_BUILD"
_LIBRARIES: dict[str, object] = {}


def settle(slave) -> None:
    """Undo what the wrapper did to the import state for this slave (see the module)."""
    if os.environ.get(BUILDING):
        return
    res = getattr(slave, "resources", None)
    if not res:
        return
    res = os.path.normpath(str(res))
    for i, p in enumerate(sys.path):
        if p and os.path.normpath(p) == res:
            del sys.path[i]
            break
    mod = sys.modules.get(type(slave).__module__)
    file = getattr(mod, "__file__", None) or ""
    if file and os.path.normpath(os.path.dirname(file)) == res:
        del sys.modules[type(slave).__module__]
    _guard_exit(Path(res))


def release_caches(package: str) -> None:
    """Empty the module-level caches of ``package``'s modules that hold casadi objects: the
    functools caches (lru_cache, cache) and the dicts whose values are casadi Functions.

    The laws keep their compiled Functions for the rest of a process. When the FMU's
    wrapper owns the interpreter (a C host), it ends it at exit with Py_FinalizeEx, which
    frees those modules after casadi's own, and casadi's SXFunction destructor then calls
    into freed memory (SIGSEGV at exit, 18 runs out of 20). Emptied while the interpreter
    is whole (the slave does it when its last instance goes, and at exit before the modules
    are torn down), they are freed in order; the next instance builds them again."""
    import casadi

    for name, module in list(sys.modules.items()):
        if module is None or (name != package and not name.startswith(package + ".")):
            continue
        for value in list(vars(module).values()):
            if callable(getattr(value, "cache_clear", None)):
                value.cache_clear()
            elif isinstance(value, dict) and any(isinstance(v, casadi.Function | casadi.SX
                                                            | casadi.MX)
                                                 for v in list(value.values())):
                value.clear()


def _guard_exit(resources: Path) -> None:
    if not getattr(sys, "orig_argv", None):
        return  # the interpreter was not started as a Python program: leave it alone
    binaries = resources.parent / "binaries"
    for lib in sorted(binaries.glob("*/*.so")):
        key = str(lib)
        if key in _LIBRARIES:
            continue
        try:
            fn = ctypes.CDLL(key).finalizePythonInterpreter  # the wrapper is loaded already
        except (OSError, AttributeError):
            continue
        fn.restype = None
        fn.argtypes = []
        if not _LIBRARIES:
            atexit.register(_reset_all)
        _LIBRARIES[key] = fn


def _reset_all() -> None:
    for fn in _LIBRARIES.values():
        fn()
