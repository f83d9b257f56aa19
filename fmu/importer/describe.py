"""What an FMU file is, read once: its model name, FMI version and variables, and how to
instantiate it as a component (in this process or isolated in a child, with an unpack
limit).

This is the one way the rest of Duet reads an FMU's model description (configuration checks,
the run plan, the model-mismatch report): fmpy's objects stay inside :mod:`fmu.importer`.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

from ..component import Component, Variable
from .archive import group_variables, model_description

#: the most an FMU may unpack to unless its run configuration says otherwise
#: (``max_unpacked_mb``)
DEFAULT_MAX_UNPACKED_MB = 1024


@dataclass(frozen=True)
class FMUDescription:
    """An FMU file's model name, FMI version ("2.0" or "3.0") and grouped variables."""

    path: Path
    model_name: str
    fmi_version: str
    variables: tuple[Variable, ...]

    def variable(self, name: str) -> Variable | None:
        return next((v for v in self.variables if v.name == name), None)

    def names(self, causality: str | None = None) -> set[str]:
        return {v.name for v in self.variables
                if causality is None or v.causality == causality}

    def instantiate(self, name: str, isolate: bool = False,
                    max_unpacked_mb: float = DEFAULT_MAX_UNPACKED_MB) -> Component:
        """The FMU as a component named ``name`` (``isolate``: in a child process of its
        own; at most ``max_unpacked_mb`` MiB unpacked)."""
        from .adapter import FMUComponent
        from .isolated import IsolatedFMU

        cls = IsolatedFMU if isolate else FMUComponent
        return cls(self.path, name, int(max_unpacked_mb * 2**20))


def describe(path: str | Path) -> FMUDescription:
    """The description of the FMU at ``path`` (an FMUError naming it when it cannot be
    used; read once per file and modification time)."""
    path = Path(path)
    md = model_description(path)  # (checks the file first: an FMUError if it is not one)
    return _described(path, str(path.resolve()), path.stat().st_mtime_ns, md)


@lru_cache(maxsize=64)
def _described(path: Path, _resolved: str, _mtime_ns: int, md) -> FMUDescription:
    variables, _ = group_variables(md)
    return FMUDescription(path, md.modelName, md.fmiVersion, tuple(variables))
