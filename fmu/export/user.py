"""A component of one's own as an FMU: ``duet build-fmus --component FILE.py``.

The file (``duet describe --template KIND`` writes one to start from) defines exactly one
concrete subclass of :class:`fmu.component.Component`; its FMU is named after the file's
stem and built as Duet's own are (:func:`fmu.export.build.build_fmus`): the Duet packages
bundled under the FMU's own package, the file among them as ``fmu.components.user.STEM``
(its imports of Duet made relative like theirs, so the same rules hold: ``from fmu.component
import ...``, never ``import fmu``), the compiled laws it loads carried, the script naming
the class. The stem may not be a built-in kind's name (an FMU's model name is its stem, and
a run treats a model named like a built-in kind as Duet's own FMU of that kind).
"""

from __future__ import annotations

import importlib.util
import inspect
import sys
from pathlib import Path

from ..component import Component
from .bundle import relative_imports

#: where the file goes inside the bundle (a package of its own: its name cannot shadow a
#: module of Duet's)
USER_PACKAGE = "fmu.components.user"


def check_user_file(path: Path) -> tuple[Path, type]:
    """The file's absolute path and its component class; ValueError naming the file."""
    from ..components import BUILTIN

    path = Path(path).resolve()
    if path.suffix != ".py" or not path.is_file():
        raise ValueError(f"--component {path}: not a Python file")
    if not path.stem.isidentifier() or path.stem in BUILTIN or path.stem.startswith("chain__"):
        raise ValueError(f"--component {path}: the file's name is the FMU's name and must be "
                         f"a Python identifier other than a built-in kind "
                         f"({', '.join(BUILTIN)}), e.g. my_{path.stem}.py")
    name = f"_duet_user_{path.stem}"
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    try:
        spec.loader.exec_module(module)
    except Exception as exc:  # the user's code: say where it failed, in one line
        raise ValueError(f"--component {path}: importing it failed: "
                         f"{type(exc).__name__}: {exc}") from None
    finally:
        sys.modules.pop(name, None)
    found = [c for _, c in inspect.getmembers(module, inspect.isclass)
             if issubclass(c, Component) and c.__module__ == name
             and not inspect.isabstract(c)]
    if len(found) != 1:
        raise ValueError(f"--component {path}: defines {len(found)} component classes "
                         "(subclasses of fmu.component.Component with initialize, do_step "
                         "and get_outputs); it must define exactly one")
    cls = found[0]
    for v in cls.variables:
        if not v.description:
            raise ValueError(f"--component {path}: {cls.__name__}.{v.name} needs a "
                             "description (an FMU describes every variable)")
    return path, cls


def stage_user_file(path: Path, staged: Path) -> None:
    """Put the file into the staged packages as ``fmu.components.user.STEM``."""
    rel = Path(*USER_PACKAGE.split(".")) / path.name
    folder = staged / rel.parent
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "__init__.py").write_text('"""A component of a user\'s own (fmu.export.user)."""\n')
    (staged / rel).write_text(relative_imports(path.read_text(encoding="utf-8"), rel))
