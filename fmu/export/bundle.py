"""What an FMU carries of the project: its packages, a fingerprint of them, and the PyPI
requirements they need.

FMUs loaded into one Python process share ``sys.modules``: the first ``import controller``
wins for all of them. The slave therefore compares the fingerprint of the Duet code it is
actually running with the fingerprint baked in at build time and refuses to instantiate on a
mismatch (an FMU built from other sources than the ones already loaded).
"""

from __future__ import annotations

import hashlib
import importlib
from functools import lru_cache
from pathlib import Path

PACKAGES = ("controller", "plant_dart", "fmu")
DATA_SUFFIXES = (".py", ".urdf")

#: PyPI distributions the bundled code imports (ranges come from pyproject.toml)
REQUIREMENTS = ("numpy", "scipy", "casadi", "proxsuite", "daqp")
PLANT_REQUIREMENTS = ("dartpy",)


def package_files(root: Path) -> list[Path]:
    """Files of a package folder that an FMU bundles (sources and data, no caches)."""
    return sorted(p for p in root.rglob("*") if p.is_file() and p.suffix in DATA_SUFFIXES
                  and "__pycache__" not in p.parts)


def fingerprint_of(roots: list[Path]) -> str:
    """SHA-256 over the bundled files' relative paths and bytes."""
    h = hashlib.sha256()
    for root in roots:
        for p in package_files(root):
            h.update(str(p.relative_to(root.parent)).encode())
            h.update(p.read_bytes())
    return h.hexdigest()[:16]


def requirements(names: tuple[str, ...], pyproject: Path) -> list[str]:
    """The project's version ranges of ``names``, from its pyproject.toml."""
    import re
    import tomllib

    deps = tomllib.loads(pyproject.read_text())["project"]["dependencies"]
    by_name = {re.split(r"[<>=!~ ;\[]", d, maxsplit=1)[0].lower(): d for d in deps}
    missing = [n for n in names if n not in by_name]
    if missing:
        raise ValueError(f"{pyproject}: no dependency entry for {', '.join(missing)}")
    return [by_name[n] for n in names]


def package_roots() -> list[Path]:
    """Folders of the Duet packages as this process imports them."""
    return [Path(importlib.import_module(n).__file__).parent for n in PACKAGES]


@lru_cache(maxsize=1)
def loaded_fingerprint() -> str:
    """Fingerprint of the Duet code this process runs (computed once)."""
    return fingerprint_of(package_roots())
