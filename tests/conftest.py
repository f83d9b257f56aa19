"""Shared fixtures: the FMUs, built once per test session from this tree; and the end of a
session that ran FMUs in-process (see fmu.importer.fmus_loaded)."""

import fcntl
import os
from contextlib import contextmanager
from pathlib import Path

import pytest


def pytest_sessionfinish(session, exitstatus):
    session.config._duet_exitstatus = int(exitstatus)


@pytest.hookimpl(trylast=True)
def pytest_unconfigure(config):
    # After the summary is printed: remove the FMUs' extraction folder (the modules loaded
    # from it are done with) and end past the wrappers' native exit-time finalizers
    # (PythonFMU issue 228; the slave defuses it in Python hosts, fmu.export.host, and
    # os._exit keeps a test session from depending on that).
    from fmu.importer import exit_now, fmus_loaded

    if fmus_loaded():
        exit_now(getattr(config, "_duet_exitstatus", 0))


def shared_folder(tmp_path_factory, name: str) -> Path:
    """A folder of this test session that every pytest-xdist worker shares (each worker's
    own base folder is one below the session's), to build an artefact once for all."""
    base = tmp_path_factory.getbasetemp()
    if os.environ.get("PYTEST_XDIST_WORKER"):
        base = base.parent
    return base / name


@contextmanager
def locked(folder: Path):
    """Hold a lock on ``folder`` (its ``.lock`` file beside it) across processes."""
    folder.parent.mkdir(parents=True, exist_ok=True)
    with open(folder.with_name(folder.name + ".lock"), "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        yield folder


@pytest.fixture(scope="session")
def fmus(tmp_path_factory):
    """{2: folder of the FMI 2 FMUs, 3: folder of the FMI 3 FMUs}, built once per session
    for all workers (the first builds, the others find them up to date). Tests read them;
    a test that changes an FMU works on a copy."""
    from fmu.export.build import build_fmus

    root = shared_folder(tmp_path_factory, "fmus")
    out = {v: root / f"fmi{v}" for v in (2, 3)}
    with locked(root):
        for v in (2, 3):
            build_fmus(v, out[v], log=lambda *_: None)
    return out
