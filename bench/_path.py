"""Imported first by each benchmark: run as ``python bench/NAME.py``, the script's folder
leads sys.path, and ``bench/controller.py`` or ``bench/orchestrator.py`` would shadow the
packages of the same names. Drop the folder (this module is already loaded)."""

import sys
from pathlib import Path

_HERE = Path(__file__).resolve().parent
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != _HERE]
