"""Imported first by each benchmark: run as ``python bench/NAME.py``, the script's folder
leads sys.path, and ``bench/controller.py`` or ``bench/orchestrator.py`` would shadow the
packages of the same names. Drop the folder (this module is already loaded), and load a
sibling benchmark module from its file instead (:func:`sibling`)."""

import importlib.util
import sys
from pathlib import Path

_HERE = Path(__file__).resolve().parent
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != _HERE]


def sibling(name: str):
    """The module ``bench/<name>.py``, loaded from its file (once)."""
    key = f"bench_{name.lstrip('_')}"
    if key not in sys.modules:
        spec = importlib.util.spec_from_file_location(key, _HERE / f"{name}.py")
        mod = importlib.util.module_from_spec(spec)
        sys.modules[key] = mod
        spec.loader.exec_module(mod)
    return sys.modules[key]


def previous(commit: str, module: str):
    """``module`` as it was at ``commit`` (``bench/_previous.py``)."""
    return sibling("_previous").load(commit, module)


def previous_master(commit: str):
    """The master module as it was at ``commit``: ``fmu.system.master``, or before it moved
    there, ``orchestrator.master``."""
    try:
        return previous(commit, "fmu.system.master")
    except ModuleNotFoundError:
        return previous(commit, "orchestrator.master")
