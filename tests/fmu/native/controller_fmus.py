"""controller.fmu of each FMI version, built once per test session for all workers (the
compile of its law.c is shared through the build cache)."""

from __future__ import annotations

from pathlib import Path

from fmu.native.controller import build_controller_fmus

from ...conftest import locked, shared_folder


def controller_fmu(tmp_path_factory, version: int) -> Path:
    """The session's controller.fmu of FMI ``version`` (2 or 3)."""
    root = shared_folder(tmp_path_factory, "controller_fmu")
    with locked(root):
        return build_controller_fmus(version, root / f"fmi{version}", log=lambda *_: None)[0]
