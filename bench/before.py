"""The reference, observer and admittance components as they were before issue #14's
compiled steps, loaded from git into a temporary package for side-by-side timing.

``load(rev)`` writes ``fmu/components/{reference,observer,admittance,geometry}.py`` of git
revision ``rev`` into a temporary package ``duet_before`` (its ``component`` module is
today's fmu.component) and returns the three component classes. Their ``controller``
imports are today's modules, whose numpy and casadi laws these components called.
"""

from __future__ import annotations

import importlib
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
#: the last commit with the per-arm casadi calls and numpy glue
BEFORE = "881c454"
_FILES = ("reference", "observer", "admittance", "geometry")


def load(rev: str = BEFORE) -> dict:
    """name -> component class of revision ``rev``."""
    tmp = Path(tempfile.mkdtemp(prefix="duet_before_"))
    pkg = tmp / "duet_before"
    (pkg / "components").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "component.py").write_text("from fmu.component import *  # noqa: F403\n"
                                      "from fmu.component import as_law_kwargs, "
                                      "law_parameters  # noqa: F401\n")
    (pkg / "components" / "__init__.py").write_text("")
    for name in _FILES:
        src = subprocess.run(["git", "-C", str(ROOT), "show",
                              f"{rev}:fmu/components/{name}.py"],
                             capture_output=True, text=True, check=True).stdout
        (pkg / "components" / f"{name}.py").write_text(src)
    sys.path.insert(0, str(tmp))
    mods = {n: importlib.import_module(f"duet_before.components.{n}")
            for n in ("reference", "observer", "admittance")}
    return {"reference": mods["reference"].ReferenceComponent,
            "observer": mods["observer"].ObserverComponent,
            "admittance": mods["admittance"].AdmittanceComponent}
