"""casadi Functions generated to C, compiled with the machine's C compiler and loaded back.

:func:`compiled` takes a casadi Function and returns one that computes the same outputs from
a shared library built from casadi's generated C: ``<cache>/<name>_<hash>.so``, where the
hash is taken over the Function's serialization, casadi's version and the compiler flags,
so a library is rebuilt exactly when what it computes changes, and reused otherwise (also
across processes: the build is written to a temporary name and renamed into place). The
compilation itself goes through the shared object cache (:mod:`controller.ccache`, keyed
also by the compiler), so a library linked anew from C compiled before costs no compiler
run; :func:`build_all` compiles several at once, one per core.

The cache folder is ``build/casadi`` beside the packages (the repository's ``build/`` in the
source tree; inside a Python FMU, the folder the FMU carries next to its bundled packages),
or ``$DUET_CODEGEN_DIR``. ``make run`` and ``make test`` fill it
(``python -m controller.build_laws``).

Fallback: when no C compiler is found (``$CC``, else ``cc``, ``gcc``), when the cache is not
writable and holds no library for the function, or when ``DUET_CODEGEN=interpreted`` is set,
the Function is returned as it is and casadi's virtual machine evaluates it. The compiler
runs without ``-ffast-math`` and with ``-ffp-contract=off``, so the generated code performs
the same IEEE operations in the same order as casadi's virtual machine: the two give the
same results (tests/controller/test_codegen.py checks this on every compiled law).
"""

from __future__ import annotations

import hashlib
import os
import shutil
import tempfile
from contextlib import contextmanager
from pathlib import Path

import casadi as ca

from . import ccache

#: compiler flags; part of each library's hash. -O2 by measurement (bench/compile_flags.py,
#: this 2-core machine): on the largest generated files -O1 and -Os compile no faster than
#: -O2 (0.8-1.2x of its 13-67 s), -O0 3-7x faster but the laws then run 2.5x slower
CFLAGS = ("-O2", "-fPIC", "-ffp-contract=off", "-fno-fast-math")

_ROOT = Path(__file__).resolve().parent.parent
_loaded: dict[str, ca.Function] = {}
#: libraries loaded by this process (name -> path): what a Python FMU must carry
used: dict[str, Path] = {}


def cache_dir() -> Path:
    """Where the compiled libraries live (module docstring)."""
    env = os.environ.get("DUET_CODEGEN_DIR")
    return Path(env) if env else _ROOT / "build" / "casadi"


def compiler() -> str | None:
    """The C compiler to use, or None when the machine has none (or it is switched off)."""
    if os.environ.get("DUET_CODEGEN", "").lower() == "interpreted":
        return None
    for cc in (os.environ.get("CC"), "cc", "gcc"):
        if cc and shutil.which(cc):
            return shutil.which(cc)
    return None


def library_name(f: ca.Function) -> str:
    """``<name>_<hash>``: the file stem of f's compiled library."""
    h = hashlib.sha256()
    h.update(f.serialize().encode())
    h.update(ca.__version__.encode())
    h.update(" ".join(CFLAGS).encode())
    return f"{f.name()}_{h.hexdigest()[:16]}"


def library_path(f: ca.Function) -> Path:
    """Where f's compiled library is (or would be) in the cache."""
    return cache_dir() / f"{library_name(f)}.so"


def generate_c(f: ca.Function, folder: Path) -> Path:
    """casadi's C code of f (with its memory handling) as ``folder/<library_name>.c``."""
    stem = library_name(f)
    cg = ca.CodeGenerator(f"{stem}.c", {"with_header": False, "verbose": False})
    cg.add(f)
    cg.generate(str(folder) + os.sep)
    return folder / f"{stem}.c"


def build(f: ca.Function, cc: str | None = None) -> Path | None:
    """Compile f into the cache if it is not there; the library's path (None: no compiler,
    or an unwritable cache). The object comes from the shared build cache
    (:mod:`controller.ccache`), so a library built elsewhere from the same C is linked, not
    compiled again."""
    return build_all([f], cc)[0]


def build_all(fs, cc: str | None = None) -> list[Path | None]:
    """:func:`build` of each Function, the compilations in parallel (one per core)."""
    sos = [library_path(f) for f in fs]
    todo = [(f, so) for f, so in zip(fs, sos, strict=True) if not so.exists()]
    if not todo:
        return sos
    cc = cc or compiler()
    if cc is None:
        return [so if so.exists() else None for so in sos]
    try:
        cache_dir().mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory(dir=cache_dir()) as tmp:
            srcs = [ccache.Source(generate_c(f, Path(tmp)), CFLAGS) for f, _ in todo]
            objs = ccache.objects(srcs, cc)
            for (_f, so), obj in zip(todo, objs, strict=True):
                if not so.exists():  # atomic: a concurrent build of the same one is harmless
                    ccache.link([obj], so, cc)
    except OSError:
        return [so if so.exists() else None for so in sos]
    return sos


#: while :func:`collecting`: the Functions compiled() was asked for
_collected: list[ca.Function] | None = None


@contextmanager
def collecting():
    """Within this block :func:`compiled` compiles nothing: it records each Function it is
    given (the yielded list) and returns it as it is, so that a set-up of several
    components can name what they need and :func:`build_all` compiles it all in parallel."""
    global _collected
    outer, _collected = _collected, []
    try:
        yield _collected
    finally:
        _collected = outer


def compiled(f: ca.Function) -> ca.Function:
    """f computed by its compiled library (built on first use), else f itself (module
    docstring)."""
    if _collected is not None:
        _collected.append(f)
        return f
    if compiler() is None and not library_path(f).exists():
        return f
    if os.environ.get("DUET_CODEGEN", "").lower() == "interpreted":
        return f
    stem = library_name(f)
    if stem in _loaded:
        return _loaded[stem]
    so = build(f)
    if so is None:
        return f
    g = ca.external(f.name(), str(so))
    _loaded[stem] = g
    used[stem] = so
    return g
