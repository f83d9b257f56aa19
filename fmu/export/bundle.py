"""What an FMU carries of the project: its packages, a fingerprint of them, and the PyPI
requirements they need.

Each FMU's Python code lives under a package name of its own. The build copies the Duet
packages into one top-level package ``duet_<hash>`` (``resources/duet_<hash>/controller``,
``.../sensors``, ``.../plant_dart``, ``.../fmu``), with every import of one Duet package from
another turned into a relative import (:func:`relative_imports`); ``<hash>`` is taken over
those files' bytes, the component kind and the FMI version. So an FMU never imports, and
never leaves behind, a module called ``controller``, ``sensors``, ``plant_dart`` or ``fmu``: a
host with modules of those names keeps them, and two different FMUs in one process never
share a module (each may have been extracted to a folder its host has deleted since).
Rewriting at build time is chosen over an import hook because it needs nothing installed in
the host's import system and gives plain modules whose names say where they come from.

Beside the packages, ``duet_<hash>/build/casadi`` holds the compiled laws the component
uses (:mod:`fmu.export.libraries`), named in its manifest ``bundled.txt``. The slave compares
the fingerprint of the bundled code and libraries it runs with the one baked into the FMU's
script and refuses to instantiate on a mismatch (an FMU whose sources or libraries were
changed after the build).
"""

from __future__ import annotations

import ast
import hashlib
import importlib
import re
from functools import lru_cache
from pathlib import Path

PACKAGES = ("controller", "sensors", "plant_dart", "fmu")
DATA_SUFFIXES = (".py", ".urdf")

#: PyPI distributions the bundled code imports (ranges come from pyproject.toml)
REQUIREMENTS = ("numpy", "scipy", "casadi", "proxsuite", "daqp")
PLANT_REQUIREMENTS = ("dartpy",)

#: "" in the source tree, "duet_<hash>." inside an FMU
_TOP = __name__[: -len("fmu.export.bundle")]


def package_files(root: Path) -> list[Path]:
    """Files of a package folder that an FMU bundles (sources and data, no caches)."""
    return sorted(p for p in root.rglob("*") if p.is_file() and p.suffix in DATA_SUFFIXES
                  and "__pycache__" not in p.parts)


#: the compiled laws' folder inside a bundle (controller.codegen's cache beside the packages)
LIBRARY_DIR = Path("build") / "casadi"
MANIFEST = "bundled.txt"


def fingerprint_of(roots: list[Path], libraries: list[Path] = ()) -> str:
    """SHA-256 over the bundled files' relative paths and bytes, then the libraries' names
    and bytes (a missing one counts as such)."""
    h = hashlib.sha256()
    for root in roots:
        for p in package_files(root):
            h.update(p.relative_to(root.parent).as_posix().encode())
            h.update(p.read_bytes())
    for lib in sorted(libraries, key=lambda p: p.name):
        h.update(b"\0library\0" + lib.name.encode() + b"\0")
        h.update(lib.read_bytes() if lib.is_file() else b"\0missing\0")
    return h.hexdigest()[:16]


def bundled_libraries(top: Path) -> list[Path]:
    """The libraries the bundle under ``top`` carries, as its manifest names them (none in
    the source tree, which has no manifest)."""
    manifest = top / LIBRARY_DIR / MANIFEST
    if not manifest.is_file():
        return []
    return [top / LIBRARY_DIR / n for n in manifest.read_text().split()]


def package_name(fingerprint: str, kind: str, version: int) -> str:
    """The top-level package an FMU's bundled code lives under."""
    h = hashlib.sha256(f"{fingerprint}/{kind}/fmi{version}".encode()).hexdigest()[:16]
    return f"duet_{h}"


def relative_imports(text: str, rel: Path) -> str:
    """``text`` (the module at ``rel`` inside the bundle) with each ``from P.x import y``
    of a Duet package P made relative (``from ..P.x import y``). ``import P`` has no
    relative form and is refused."""
    tree = ast.parse(text, filename=str(rel))
    lines = text.splitlines(keepends=True)
    dots = "." * (len(rel.parent.parts) + 1)  # up to the bundle's top package
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                if a.name.split(".")[0] in PACKAGES:
                    raise ValueError(f"{rel}:{node.lineno}: 'import {a.name}' cannot be "
                                     "bundled; write 'from ... import ...'")
        elif (isinstance(node, ast.ImportFrom) and node.level == 0
              and node.module.split(".")[0] in PACKAGES):
            i, col = node.lineno - 1, node.col_offset
            line = lines[i]
            new, n = re.subn(r"^from\s+" + re.escape(node.module) + r"\b",
                             f"from {dots}{node.module}", line[col:])
            if n != 1:
                raise ValueError(f"{rel}:{node.lineno}: cannot rewrite this import")
            lines[i] = line[:col] + new
    return "".join(lines)


def requirements(names: tuple[str, ...], pyproject: Path) -> list[str]:
    """The project's version ranges of ``names``, from its pyproject.toml."""
    import tomllib

    deps = tomllib.loads(pyproject.read_text())["project"]["dependencies"]
    by_name = {re.split(r"[<>=!~ ;\[]", d, maxsplit=1)[0].lower(): d for d in deps}
    missing = [n for n in names if n not in by_name]
    if missing:
        raise ValueError(f"{pyproject}: no dependency entry for {', '.join(missing)}")
    return [by_name[n] for n in names]


def package_roots() -> list[Path]:
    """Folders of the Duet packages as this process imports them (the bundled copies
    inside an FMU)."""
    return [Path(importlib.import_module(_TOP + n).__file__).parent for n in PACKAGES]


@lru_cache(maxsize=1)
def loaded_fingerprint() -> str:
    """Fingerprint of the Duet code and libraries this module belongs to (computed once)."""
    roots = package_roots()
    return fingerprint_of(roots, bundled_libraries(roots[0].parent))
