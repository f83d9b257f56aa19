"""FMU files: checked archives, extraction once per process, model descriptions, and the
vector variables of structured scalar names.

Each FMU file is extracted once per process, after its archive is checked (no member
outside its folder, at most :data:`MAX_UNPACKED` bytes unpacked unless the run
configuration allows more), with ``fmpy.extract`` into one temporary folder
``duet_fmus_<pid>_*``. That folder must outlive every module an FMU imported from it, so it
is removed at the very end of the process: by :func:`cleanup`, which Duet's entry points call
last (right before ``os._exit``, see :func:`fmu.importer.exit_now`) and which is also an
``atexit`` handler for a process that ends the ordinary way. Folders left by a process that
died (a crash, a kill) are removed by the next process that extracts an FMU. Every problem is
an :class:`FMUError` naming the FMU.
"""

from __future__ import annotations

import re
import shutil
import tempfile
import zipfile
from functools import lru_cache
from pathlib import Path, PurePosixPath

from ..component import Variable
from ..export.slave import JSON_PARAMETER

_STRUCTURED = re.compile(r"^(?P<base>.+)\[(?P<index>\d+)\]$")
_TYPES = {"Real": "real", "Float64": "real", "Integer": "integer", "Int32": "integer",
          "Enumeration": "integer", "Boolean": "boolean", "String": "string"}


class FMUError(ValueError):
    """An FMU that cannot be used; the message (one line) names the FMU and the problem,
    ``log`` holds what the FMU logged (if it ran)."""

    log: list = []


def check_archive(path: Path) -> None:
    """The file exists, is a zip, and no member escapes the extraction folder."""
    if not path.exists():
        raise FMUError(f"FMU {path}: file does not exist")
    if not zipfile.is_zipfile(path):
        raise FMUError(f"FMU {path}: not an FMU (not a zip archive)")
    with zipfile.ZipFile(path) as z:
        for name in z.namelist():
            p = PurePosixPath(name.replace("\\", "/"))
            if p.is_absolute() or ".." in p.parts or re.match(r"^[A-Za-z]:", name):
                raise FMUError(f"FMU {path}: member {name!r} would be extracted outside its "
                               "folder; refusing the archive")
        if "modelDescription.xml" not in z.namelist():
            raise FMUError(f"FMU {path}: no modelDescription.xml in the archive")


#: the most an FMU may unpack to, by default (a run configuration's component may say
#: otherwise: ``max_unpacked_mb``)
MAX_UNPACKED = 1 << 30


def safe_extract(path: Path, dest: Path, limit: int = MAX_UNPACKED) -> None:
    """Extract a checked archive into ``dest`` (at most ``limit`` bytes unpacked)."""
    from fmpy import extract

    check_archive(path)  # refuses members that would land outside dest
    with zipfile.ZipFile(path) as z:
        # zipfile writes at most a member's declared size (and checks its CRC), so the sum
        # of the declared sizes bounds what lands on disk.
        total = sum(i.file_size for i in z.infolist())
    if total > limit:
        raise FMUError(f"FMU {path}: unpacks to {total / 2**20:.1f} MiB, more than the limit "
                       f"of {limit / 2**20:.1f} MiB; refusing it (a run configuration allows "
                       "more with the component's max_unpacked_mb)")
    dest.mkdir(parents=True, exist_ok=True)
    try:
        extract(str(path), str(dest))
    except Exception as exc:  # fmpy raises a bare Exception for an illegal member name
        raise FMUError(f"FMU {path}: cannot be extracted ({exc})") from None


_EXTRACTED: dict[tuple, Path] = {}
_EXTRACT_ROOT: list[Path] = []
_PREFIX = "duet_fmus_"


def extracted(path: Path, limit: int = MAX_UNPACKED) -> Path:
    """The folder an FMU is extracted into, once per process and file content."""
    path = Path(path).resolve()
    st = path.stat()
    key = (str(path), st.st_mtime_ns, st.st_size)
    if key not in _EXTRACTED:
        if not _EXTRACT_ROOT:
            import atexit
            import os

            _remove_orphans()
            _EXTRACT_ROOT.append(Path(tempfile.mkdtemp(prefix=f"{_PREFIX}{os.getpid()}_")))
            atexit.register(cleanup)
        dest = _EXTRACT_ROOT[0] / f"{len(_EXTRACTED)}_{path.stem}"
        safe_extract(path, dest, limit)
        _EXTRACTED[key] = dest
    return _EXTRACTED[key]


def cleanup() -> None:
    """Remove this process's extraction folder (call it last: the modules FMUs imported
    from it are used until the process ends)."""
    while _EXTRACT_ROOT:
        shutil.rmtree(_EXTRACT_ROOT.pop(), ignore_errors=True)
    _EXTRACTED.clear()


def _remove_orphans() -> None:
    """Remove extraction folders whose process is gone (it crashed or was killed)."""
    import os

    for d in Path(tempfile.gettempdir()).glob(f"{_PREFIX}*"):
        pid = d.name[len(_PREFIX):].split("_")[0]
        if not pid.isdigit() or int(pid) == os.getpid():
            continue
        try:
            os.kill(int(pid), 0)
        except ProcessLookupError:
            shutil.rmtree(d, ignore_errors=True)
        except OSError:
            pass  # alive, or another user's


@lru_cache(maxsize=64)
def _description(path: str, mtime: float):
    import xml.etree.ElementTree as ET

    from fmpy import read_model_description

    check_archive(Path(path))
    try:
        with zipfile.ZipFile(path) as z:
            text = z.read("modelDescription.xml")
    except (zipfile.BadZipFile, OSError, EOFError) as exc:  # a CRC error, a cut archive
        raise FMUError(f"FMU {path}: modelDescription.xml cannot be read from the archive "
                       f"({exc}); the file is damaged") from None
    try:
        version = ET.fromstring(text).get("fmiVersion")
    except ET.ParseError as exc:
        raise FMUError(f"FMU {path}: modelDescription.xml does not parse ({exc})") from None
    if version not in ("2.0", "3.0"):
        raise FMUError(f"FMU {path}: FMI version {version} cannot be run (the adapter runs "
                       "2.0 and 3.0)")
    try:
        md = read_model_description(path, validate=False)
    except Exception as exc:  # fmpy raises its own errors for a malformed description
        raise FMUError(f"FMU {path}: modelDescription.xml is not a valid FMI {version} "
                       f"description ({exc})") from None
    if md.coSimulation is None:
        raise FMUError(f"FMU {path}: not a co-simulation FMU")
    return md


def model_description(path: Path):
    """fmpy's ModelDescription of an FMU, checked (cached per file and mtime)."""
    path = Path(path)
    if not path.exists():
        raise FMUError(f"FMU {path}: file does not exist")
    return _description(str(path.resolve()), path.stat().st_mtime)


def group_variables(md) -> tuple[list[Variable], dict[str, list]]:
    """Vector variables from structured scalar names, and each one's scalars (in order)."""
    groups: dict[str, list] = {}
    for sv in md.modelVariables:
        if sv.causality not in ("input", "output", "parameter"):
            continue
        m = _STRUCTURED.match(sv.name)
        base, idx = (m["base"], int(m["index"])) if m else (sv.name, 0)
        groups.setdefault(base, []).append((idx, sv))
    out, scal = [], {}
    for base, items in groups.items():
        items.sort(key=lambda x: x[0])
        svs = [sv for _, sv in items]
        idxs = [i for i, _ in items]
        if len(svs) > 1 and idxs != list(range(1, len(svs) + 1)):
            raise FMUError(f"{md.modelName}: the scalars of {base!r} are not numbered 1..n")
        first = svs[0]
        typ = _TYPES.get(first.type)
        if typ is None or any(_TYPES.get(sv.type) != typ for sv in svs):
            raise FMUError(f"{md.modelName}: variable {base!r} has an unsupported or mixed "
                           f"type ({first.type})")
        if any(sv.causality != first.causality for sv in svs):
            raise FMUError(f"{md.modelName}: the scalars of {base!r} differ in causality")
        units = tuple((sv.unit or (sv.declaredType.unit if sv.declaredType else None) or "1")
                      for sv in svs)
        start = ()
        if first.causality != "output" and all(sv.start is not None for sv in svs):
            try:
                start = _start(typ, svs)
            except ValueError:
                raise FMUError(f"{md.modelName}: variable {base!r} has a start value that "
                               f"is not a {typ} number "
                               f"({', '.join(repr(sv.start) for sv in svs)})") from None
        out.append(Variable(base, first.causality, len(svs), units[0],
                            first.description or "", start=start, type=typ, units=units,
                            tunable=first.variability == "tunable"))
        scal[base] = svs
    return out, scal


def _start(typ: str, svs: list):
    """The declared start of a variable's scalars, as its type (ValueError if it is not)."""
    first = svs[0]
    if typ == "real":
        return tuple(float(sv.start) for sv in svs)
    if typ == "integer":
        return int(first.start)
    if typ == "boolean":
        return str(first.start).lower() in ("true", "1")
    return str(first.start)


def split_parameters(variables: list[Variable], params: dict,
                     where: str) -> tuple[list[tuple[Variable, list]], dict]:
    """Configured parameters as FMI values: (variable, its scalars' values) for those the FMU
    declares, and the others for its JSON parameter (an FMUError when it has none)."""
    declared = {v.name: v for v in variables if v.causality == "parameter"}
    assigned, extra = [], {}
    for name, value in params.items():
        var = declared.get(name)
        if var is None:
            extra[name] = value
            continue
        try:
            assigned.append((var, var.coerce(value)))
        except (TypeError, ValueError) as exc:
            raise FMUError(f"{where}: parameter {name!r}: {exc}") from None
    if extra and JSON_PARAMETER not in declared:
        raise FMUError(f"{where}: no parameter(s) {', '.join(sorted(extra))}; it has "
                       f"{', '.join(sorted(declared)) or 'none'}")
    return assigned, extra


def prepare_python_fmu(unzip: Path, where: str) -> None:
    """Import a pythonfmu FMU's own script before its wrapper does.

    The wrapper imports the module named in ``resources/slavemodule.txt``. When a module of
    that name from another file (another build of the same FMU) is already in
    ``sys.modules`` it would silently reuse that one, so that one is dropped (instances made
    from it keep working). And when the script cannot be imported (a package it needs is
    missing), pythonfmu3's wrapper ends the process: importing it here first turns that
    into an error with the Python exception.
    """
    import importlib
    import sys
    import traceback

    name_file = unzip / "resources" / "slavemodule.txt"
    if not name_file.exists():
        return  # not a pythonfmu FMU
    name = name_file.read_text().strip()
    own = (unzip / "resources").resolve()
    mod = sys.modules.get(name)
    if mod is not None and own not in Path(getattr(mod, "__file__", "") or "/").resolve().parents:
        del sys.modules[name]
    sys.path.insert(0, str(own))
    try:
        importlib.import_module(name)
    except Exception as exc:
        sys.modules.pop(name, None)
        text = "".join(traceback.format_exception_only(exc)).strip()
        raise FMUError(f"{where}: instantiation failed: its Python script {name} cannot be "
                       f"imported:\n{text}") from None
    finally:
        sys.path.remove(str(own))  # the wrapper puts it there itself, and the slave removes it
