"""An earlier commit's laws, components and master, importable beside this tree's in one
process.

:func:`load` extracts ``controller/``, ``fmu/``, ``orchestrator/``, ``plant_dart/`` and
``sensors/`` of a commit
(``git archive``) into a temporary folder as the package ``duet_<commit>``, with their
absolute imports of one another pointed into it, so that a benchmark can time the old and
the new implementation call by call on the same inputs.
"""

from __future__ import annotations

import importlib
import io
import re
import subprocess
import sys
import tarfile
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
#: the packages of a commit that are extracted (those it has: sensors/ came later)
PACKAGES = ("controller", "fmu", "orchestrator", "plant_dart", "sensors")
_IMPORT = re.compile(r"^(\s*)(from|import) (" + "|".join(PACKAGES) + r")\b", re.MULTILINE)


def _extract(commit: str, dest: Path) -> None:
    listed = subprocess.run(["git", "-C", str(ROOT), "ls-tree", "--name-only", commit],
                            capture_output=True, text=True).stdout.split()
    wanted = [p for p in PACKAGES if p in listed] or list(PACKAGES[:3])  # (an error below)
    p = subprocess.run(["git", "-C", str(ROOT), "archive", commit, *wanted],
                       capture_output=True)
    if p.returncode:
        why = p.stderr.decode(errors="replace").strip()
        raise RuntimeError(f"cannot extract commit {commit!r} of {ROOT} (a clone with its "
                           f"history is needed): {why}")
    tar = p.stdout
    with tarfile.open(fileobj=io.BytesIO(tar)) as t:
        t.extractall(dest, filter="data")


def load(commit: str, module: str):
    """``module`` (e.g. ``fmu.components.mpc``) as it was at ``commit``."""
    pkg = f"duet_{commit[:12]}"
    if pkg not in sys.modules:
        base = Path(tempfile.mkdtemp(prefix="duet_previous_")) / pkg
        _extract(commit, base)
        for py in base.rglob("*.py"):
            py.write_text(_IMPORT.sub(rf"\1\2 {pkg}.\3", py.read_text()))
        (base / "__init__.py").write_text("")
        sys.path.insert(0, str(base.parent))
    return importlib.import_module(f"{pkg}.{module}")
