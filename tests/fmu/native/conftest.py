"""Native FMUs of the toy, the one-arm law and two QP laws (qrqp, daqp), FMI 2 and 3,
built once per session, and the C host (host.c) compiled once per FMI version."""


import pytest

from fixtures.c_host import HOST_C, compile_host
from fixtures.native_laws import arm_law, guarded_toy_law, qp_law, toy_law
from fmu.native import build_native_fmu


@pytest.fixture(scope="session")
def laws():
    return {"toy": toy_law(), "guarded": guarded_toy_law(), "arm": arm_law(),
            "qrqp": qp_law("qrqp"), "daqp": qp_law("daqp")}


@pytest.fixture(scope="session")
def native(tmp_path_factory, laws):
    """{(law key, FMI version): path of the built FMU}."""
    root = tmp_path_factory.mktemp("native")
    return {(k, v): build_native_fmu(law, v, root / f"fmi{v}")
            for k, law in laws.items() for v in (2, 3)}


@pytest.fixture(scope="session")
def c_host(tmp_path_factory):
    """{FMI version: path of the compiled C host}."""
    return compile_host(HOST_C, tmp_path_factory.mktemp("host"))
