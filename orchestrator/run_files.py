"""Reading what a run folder holds (for ``duet plot`` and ``duet replay``), every damaged or
odd file a :class:`RunFileError` that names it: a recording that is empty, cut short or
not Arrow at all, a summary.json that is not a JSON object, a config.toml that is not
TOML."""

from __future__ import annotations

import json
import tomllib
from pathlib import Path

import pyarrow as pa

from .recorder import STREAM, TABLE, read_recording


class RunFileError(ValueError):
    """A file of a run folder cannot be read as what it should be; the message names it."""


def _text(path: Path) -> str:
    try:
        return path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        why = exc.strerror if isinstance(exc, OSError) else "not UTF-8 text"
        raise RunFileError(f"{path}: cannot be read ({why})") from None


def read_json(path: Path) -> dict:
    """A JSON object file; ``{}`` when it does not exist."""
    if not path.exists():
        return {}
    try:
        data = json.loads(_text(path))
    except json.JSONDecodeError as exc:
        raise RunFileError(f"{path}: not valid JSON ({exc.msg} at line {exc.lineno}); the "
                           "run folder is damaged") from None
    if not isinstance(data, dict):
        raise RunFileError(f"{path}: expected a JSON object, got {type(data).__name__}")
    return data


def read_toml(path: Path) -> dict:
    """A TOML file (a run's resolved config.toml); ``{}`` when it does not exist."""
    if not path.exists():
        return {}
    try:
        return tomllib.loads(_text(path))
    except tomllib.TOMLDecodeError as exc:
        raise RunFileError(f"{path}: TOML syntax error: {exc}; the run folder is "
                           "damaged") from None


def read_signals_table(run_dir: str | Path, signals=None) -> pa.Table:
    """The run's recording (see :func:`orchestrator.recorder.read_recording`), with at least
    one sample; FileNotFoundError when the folder holds none."""
    run = Path(run_dir)
    name = TABLE if (run / TABLE).exists() else STREAM
    try:
        table = read_recording(run, signals)
    except FileNotFoundError:
        raise
    except (pa.ArrowException, OSError) as exc:
        raise RunFileError(f"{run / name}: not a readable recording ({exc}); the run "
                           "folder is damaged") from None
    if table.num_rows == 0 or "time" not in table.column_names:
        raise RunFileError(f"{run / name}: holds no samples (the run recorded nothing)")
    return table
