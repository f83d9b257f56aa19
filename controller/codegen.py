"""casadi Functions generated to C, compiled with the machine's C compiler and loaded back.

:func:`compiled` takes a casadi Function and returns one that computes the same outputs from
a shared library built from casadi's generated C: ``<cache>/<name>_<hash>.so``, where the
hash is taken over the Function's serialization, casadi's version and the compiler command,
so a library is rebuilt exactly when what it computes changes, and reused otherwise (also
across processes: the build is written to a temporary name and renamed into place).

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
import subprocess
import tempfile
from pathlib import Path

import casadi as ca

#: compiler flags; part of each library's hash
CFLAGS = ("-O2", "-fPIC", "-shared", "-ffp-contract=off", "-fno-fast-math")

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


def generate_c(f: ca.Function, folder: Path) -> Path:
    """casadi's C code of f (with its memory handling) as ``folder/<library_name>.c``."""
    stem = library_name(f)
    cg = ca.CodeGenerator(f"{stem}.c", {"with_header": False, "verbose": False})
    cg.add(f)
    cg.generate(str(folder) + os.sep)
    return folder / f"{stem}.c"


def build(f: ca.Function, cc: str | None = None) -> Path | None:
    """Compile f into the cache if it is not there; the library's path (None: no compiler,
    or an unwritable cache)."""
    so = cache_dir() / f"{library_name(f)}.so"
    if so.exists():
        return so
    cc = cc or compiler()
    if cc is None:
        return None
    try:
        so.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory(dir=so.parent) as tmp:
            src = generate_c(f, Path(tmp))
            out = Path(tmp) / so.name
            run = subprocess.run([cc, *CFLAGS, "-o", str(out), str(src), "-lm"],
                                 capture_output=True, text=True)
            if run.returncode != 0:
                raise RuntimeError(f"compiling {f.name()} with {cc} failed:\n{run.stderr}")
            os.replace(out, so)  # atomic: a concurrent build of the same library is harmless
    except OSError:
        return None
    return so


def compiled(f: ca.Function) -> ca.Function:
    """f computed by its compiled library (built on first use), else f itself (module
    docstring)."""
    if compiler() is None and not (cache_dir() / f"{library_name(f)}.so").exists():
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
