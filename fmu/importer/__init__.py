"""The import side of FMI: any FMU file as a Duet component (through fmpy).

:mod:`.archive` checks and extracts FMU files and reads their model descriptions;
:mod:`.describe` is what the rest of Duet reads of one (model name, version, variables) and
instantiates it; :mod:`.adapter` runs one as a :class:`fmu.component.Component`.
"""

from .adapter import FMUComponent, exit_now, fmus_loaded
from .archive import FMUError
from .describe import DEFAULT_MAX_UNPACKED_MB, FMUDescription, describe

__all__ = ["DEFAULT_MAX_UNPACKED_MB", "FMUComponent", "FMUDescription", "FMUError", "describe",
           "exit_now", "fmus_loaded"]
