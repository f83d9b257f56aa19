"""Claiming the reproduction's report folder: ``duet reproduce`` deletes only what it wrote.

* A new or empty folder becomes the report folder; its marker ``.duet-report`` (JSON) lists
  every entry the reproduction writes there (``runs/NAME`` per run, the figures, the
  report's files), added to as they are written.
* A folder holding the marker is an earlier report: the entries its marker lists are
  deleted, nothing else (a user's file beside them stays), and the new report is written
  in place.
* A folder holding anything else is refused unless ``overwrite``; then it is renamed to
  ``NAME.previous``, which Duet never deletes (it is the user's), and the report starts in a
  new ``NAME``. Refused even so: a ``NAME.previous`` already there, and a folder holding the
  current folder or Duet's own source (``--out .`` in a checkout).
"""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

MARKER = ".duet-report"


class ReportFolderError(ValueError):
    """The report folder cannot be used; the message says why (nothing was changed)."""


def _marker(out: Path) -> dict:
    try:
        data = json.loads((out / MARKER).read_text())
    except (OSError, ValueError):
        data = None
    if not isinstance(data, dict) or not isinstance(data.get("entries"), list):
        raise ReportFolderError(f"{out / MARKER}: not a marker duet reproduce wrote (a JSON "
                                "object with a list 'entries'); move it or choose another "
                                "--out")
    return data


def _own(out: Path, entry) -> Path | None:
    """``out / entry`` when the entry names a path inside ``out`` (else None: never followed)."""
    if not isinstance(entry, str) or not entry or os.path.isabs(entry):
        return None
    parts = Path(entry).parts
    if ".." in parts or parts[0] == MARKER:
        return None
    return out / entry


def _remove(path: Path) -> None:
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path)
    elif path.exists() or path.is_symlink():
        path.unlink()


def _holds(outer: Path, inner: Path) -> bool:
    return inner == outer or outer in inner.parents


def claim(out: Path, overwrite: bool, planned: list[str]) -> None:
    """Make ``out`` this reproduction's report folder (see the module docstring), its marker
    listing ``planned``."""
    if out.exists() and not out.is_dir():
        raise ReportFolderError(f"--out {out} exists and is not a folder")
    if out.is_dir() and (out / MARKER).exists():
        for entry in _marker(out)["entries"]:
            path = _own(out, entry)
            if path is not None:
                _remove(path)
        for sub in ("runs", "figures"):  # emptied above unless a user keeps files there
            if (out / sub).is_dir() and not any(os.scandir(out / sub)):
                (out / sub).rmdir()
    elif out.is_dir() and any(os.scandir(out)):
        names = sorted(os.listdir(out))
        shown = ", ".join(names[:3]) + (f" and {len(names) - 3} more" if len(names) > 3
                                        else "")
        here = out.resolve()
        if not overwrite:
            raise ReportFolderError(
                f"--out {out} holds content that is not a report of duet reproduce ({shown}); "
                "choose another --out, or give --overwrite to keep it as "
                f"{here.name}.previous and start afresh")
        source = Path(__file__).resolve().parents[2]
        for what, inner in (("the current folder", Path.cwd().resolve()),
                            ("Duet's own source", source)):
            if _holds(here, inner):
                raise ReportFolderError(f"--out {out} holds {what}, which --overwrite will "
                                        "not set aside; choose another --out")
        aside = here.with_name(here.name + ".previous")
        if aside.exists() or aside.is_symlink():
            raise ReportFolderError(f"--out {out}: {aside} is there already; move or delete "
                                    "it, then run again")
        here.rename(aside)
    out.mkdir(parents=True, exist_ok=True)
    write_marker(out, planned)


def write_marker(out: Path, entries: list[str]) -> None:
    """The marker, listing ``entries`` (written whole: a new file renamed over the old)."""
    tmp = out / f"{MARKER}.tmp"
    tmp.write_text(json.dumps({"written_by": "duet reproduce", "entries": sorted(set(entries))},
                              indent=1))
    tmp.replace(out / MARKER)


def add_entries(out: Path, entries: list[str]) -> None:
    """Add ``entries`` (paths relative to ``out``) to the marker."""
    write_marker(out, _marker(out)["entries"] + list(entries))
