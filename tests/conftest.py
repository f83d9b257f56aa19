"""Shared fixtures: the FMUs, built once per test session from this tree."""

import pytest


@pytest.fixture(scope="session")
def fmus(tmp_path_factory):
    """{2: folder of the FMI 2 FMUs, 3: folder of the FMI 3 FMUs}."""
    from fmu.export.build import build_fmus

    root = tmp_path_factory.mktemp("fmus")
    out = {}
    for v in (2, 3):
        out[v] = root / f"fmi{v}"
        build_fmus(v, out[v], log=lambda *_: None)
    return out
