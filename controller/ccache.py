"""One content-addressed cache of compiled C objects, shared by every build in Duet.

The laws' compiled step functions (:mod:`controller.codegen`), the libraries the Python FMUs
carry and the native FMUs (``fmu.native.build``) all compile casadi's generated C. Each
translation unit is compiled once per machine: :func:`objects` turns sources into object
files under ``<cache>/obj/<key>.o`` and the builds link those. The key is a SHA-256 over

- the compiler (its resolved path and the first line of ``cc --version``),
- the flags that change the object (every flag but ``-I``: include folders are located
  differently in each checkout and virtual environment, while what they contribute is in
  the next item),
- the preprocessed source (``cc -E -P``: the file with every header it includes expanded
  and no line markers, so neither a temporary folder's name nor an unused header counts),

so an object is rebuilt exactly when what it compiles, or how, changes. The cache folder is
``$DUET_BUILD_CACHE``, else ``build/cache`` in the source tree (:func:`cache_root`).

Concurrency: several processes (parallel test workers, a build beside a run) may ask for the
same object at once. Each entry has a lock file (``fcntl.flock``); the first asker compiles
into a temporary name and renames it into place, the others wait for the lock and find the
object there. Independent compilations of one call run in parallel, as many as the machine
has cores (each is a compiler process, so threads suffice).
"""

from __future__ import annotations

import atexit
import fcntl
import hashlib
import os
import shutil
import subprocess
import tempfile
import threading
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from functools import cache
from pathlib import Path

_ROOT = Path(__file__).resolve().parent.parent


def cache_root() -> Path:
    """Where the objects live (module docstring): ``$DUET_BUILD_CACHE``, else
    ``build/cache`` in the source tree; elsewhere (the packages bundled into a Python FMU,
    which may compile a law in its host) a scratch folder of this process, removed at its
    exit, so nothing is left beside the bundled packages."""
    env = os.environ.get("DUET_BUILD_CACHE")
    if env:
        return Path(env)
    if (_ROOT / "pyproject.toml").is_file():
        return _ROOT / "build" / "cache"
    return _scratch()


@cache
def _scratch() -> Path:
    folder = Path(tempfile.mkdtemp(prefix="duet_objects_"))
    atexit.register(shutil.rmtree, folder, True)
    return folder


@cache
def compiler_id(cc: str) -> str:
    """The compiler's resolved path and version line (part of every key)."""
    path = shutil.which(cc) or cc
    run = subprocess.run([path, "--version"], capture_output=True, text=True)
    line = run.stdout.splitlines()[0] if run.stdout else f"exit {run.returncode}"
    return f"{os.path.realpath(path)}\0{line}"


@dataclass(frozen=True)
class Source:
    """One translation unit: a C file, compiled with ``flags`` (``-I`` folders included)."""

    path: Path
    flags: tuple[str, ...]
    cwd: Path | None = None  # folder the compiler runs in (relative -I and includes)


def _key_flags(flags: Sequence[str]) -> list[str]:
    return [f for f in flags if not f.startswith("-I")]


def key(src: Source, cc: str) -> str:
    """The cache key of ``src`` compiled by ``cc`` (module docstring)."""
    pre = subprocess.run([cc, *src.flags, "-E", "-P", str(src.path)], cwd=src.cwd,
                         capture_output=True)
    if pre.returncode != 0:
        raise RuntimeError(f"preprocessing {src.path.name} with {cc} failed:\n"
                           f"{pre.stderr.decode(errors='replace')}")
    h = hashlib.sha256()
    for part in (compiler_id(cc).encode(), "\0".join(_key_flags(src.flags)).encode(),
                 pre.stdout):
        h.update(len(part).to_bytes(8, "little"))
        h.update(part)
    return h.hexdigest()[:24]


@cache
def _workers() -> int:
    return max(1, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity")
               else (os.cpu_count() or 1))


#: at most one compiler process per core in this process, however the builds nest
_SLOTS = threading.BoundedSemaphore(_workers())


def _object(src: Source, cc: str, k: str) -> Path:
    """The object of ``src`` (key ``k``) from the cache, compiled first when it is not
    there."""
    folder = cache_root() / "obj"
    folder.mkdir(parents=True, exist_ok=True)
    obj = folder / f"{k}.o"
    if obj.exists():
        return obj
    with open(folder / f"{k}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # released when the file closes
        if obj.exists():  # another builder made it while this one waited
            return obj
        fd, tmp = tempfile.mkstemp(suffix=".o", dir=folder)
        os.close(fd)
        try:
            with _SLOTS:
                run = subprocess.run([cc, *src.flags, "-c", "-o", tmp, str(src.path)],
                                     cwd=src.cwd, capture_output=True, text=True)
            if run.returncode != 0:
                raise RuntimeError(f"compiling {src.path.name} with {cc} failed:\n"
                                   f"{run.stderr}")
            os.replace(tmp, obj)
        finally:
            if os.path.exists(tmp):
                os.unlink(tmp)
    return obj


def objects(sources: Sequence[Source], cc: str) -> list[Path]:
    """The object file of each source (module docstring), compiled in parallel; sources
    with the same key are compiled once."""
    keys = parallel(lambda s: key(s, cc), sources)
    unique = dict(zip(keys, sources, strict=True))
    built = dict(zip(unique, parallel(lambda kv: _object(kv[1], cc, kv[0]),
                                      list(unique.items())), strict=True))
    return [built[k] for k in keys]


def link(objs: Sequence[Path], out: Path, cc: str, flags: Sequence[str] = (),
         libraries: Sequence[str] = ()) -> Path:
    """Link ``objs`` into the shared library ``out`` (written whole, then renamed)."""
    out.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(suffix=".so", dir=out.parent)
    os.close(fd)
    try:
        run = subprocess.run([cc, "-shared", *flags, "-o", tmp, *map(str, objs),
                              *libraries, "-lm"], capture_output=True, text=True)
        if run.returncode != 0:
            raise RuntimeError(f"linking {out.name} with {cc} failed:\n{run.stderr}")
        os.chmod(tmp, 0o755)
        os.replace(tmp, out)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return out


def parallel(fn, items: Sequence) -> list:
    """``[fn(x) for x in items]`` with as many threads as cores (for builds whose work is
    in compiler processes)."""
    if len(items) <= 1:
        return [fn(x) for x in items]
    with ThreadPoolExecutor(max_workers=min(_workers(), len(items))) as pool:
        return list(pool.map(fn, items))
