"""The compiled laws an FMU carries: the libraries of :mod:`controller.codegen` its component
loads.

Which ones. The build sets the component up with its default parameters in a fresh Python
(``python -m fmu.export.libraries KIND``), initializes it, steps it once on its inputs' start
values and reads ``codegen.used``: the libraries that process loaded (building any that were
missing from the cache). A fresh process, because a law may keep its compiled Function for
the rest of a process (an ``lru_cache``), so a second component of the same law in the build
process would load nothing new. This is chosen over copying all of ``build/casadi``, which
holds every library ever built on the machine (other parameters, older sources): the FMU
would grow with the cache and its bytes would depend on what happens to lie there. A
component set up with parameters that change what a law compiles (not its defaults) finds no
library in the FMU; the bundled codegen then compiles it into the extraction folder when the
host has a C compiler, else evaluates the Function in casadi's virtual machine, with the same
results either way (controller.codegen).

Where. ``resources/duet_<hash>/build/casadi/<name>_<hash>.so``: the cache folder of the
bundled ``controller/codegen.py`` (``build/casadi`` beside the packages), with the manifest
``bundled.txt`` naming them; the bundle's fingerprint covers their bytes
(:func:`fmu.export.bundle.fingerprint_of`).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

MARK = "duet-libraries: "


def used_by(cls) -> dict[str, str]:
    """The libraries (name -> path) ``cls`` loads in this process that it had not loaded
    before: set up with its defaults, initialized, stepped once (a step that fails on the
    start inputs still counts for what it loaded)."""
    from controller import codegen

    before = set(codegen.used)
    comp = cls()
    comp.setup({})
    comp.initialize()
    try:
        comp.do_step(0.0, comp.period or cls.default_period)
    except Exception:  # noqa: BLE001 - a law may refuse the start values; its loads count
        pass
    comp.terminate()
    return {k: str(p) for k, p in sorted(codegen.used.items()) if k not in before}


def probe(kind: str) -> dict[str, Path]:
    """:func:`used_by` of component ``kind`` in a fresh Python (module docstring)."""
    from .bundle import package_roots

    top = package_roots()[0].parent
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(
        [str(top)] + [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p]))
    run = subprocess.run([sys.executable, "-m", __name__, kind], cwd=top, env=env,
                         capture_output=True, text=True)
    lines = [ln for ln in run.stdout.splitlines() if ln.startswith(MARK)]
    if run.returncode != 0 or not lines:
        tail = "\n".join(run.stderr.strip().splitlines()[-5:])
        raise RuntimeError(f"{kind}: cannot find the compiled libraries it uses (its "
                           f"default set-up failed in a fresh Python):\n{tail}")
    return {k: Path(p) for k, p in json.loads(lines[-1][len(MARK):]).items()}


def main(argv: list[str]) -> int:
    """``python -m fmu.export.libraries KIND|FILE.py``: print the libraries KIND (or the
    component a user's file defines) uses, one line."""
    from ..components import BUILTIN

    if argv[0].endswith(".py"):
        from .user import check_user_file

        cls = check_user_file(Path(argv[0]))[1]
    else:
        cls = BUILTIN[argv[0]]
    print(MARK + json.dumps(used_by(cls)), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
