"""The native FMUs of every component that has a native law, FMI 2 and 3, built once per
session for all workers (kept when up to date, fmu.native.catalog), for the tests that hold
them beside the Python FMUs (the ``fmus`` fixture of tests/conftest.py); and how the
project's C hosts of FMUs are compiled."""


import pytest

from ..conftest import locked, shared_folder


@pytest.fixture(scope="session")
def native_fmus(tmp_path_factory):
    """{2: folder of the native FMI 2 FMUs, 3: of the FMI 3 ones} (catalog's kinds)."""
    from fmu.native.catalog import build_native_fmus

    with locked(shared_folder(tmp_path_factory, "native_fmus")) as root:
        return {v: build_native_fmus(v, root / f"fmi{v}", log=lambda *_: None)[0].parent
                for v in (2, 3)}
