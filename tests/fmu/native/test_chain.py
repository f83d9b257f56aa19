"""The native chain of the MPC and the contact QP (fmu.native.chain) against Duet's
Gauss-Seidel pair as the Python chain steps it (the master's rules, shown equal to the
master's run by the export interop tests): experiment A's recorded inputs of several 100 ms
periods, given at 1 ms steps and changed inside a period (a member not due ignores them),
every output within 1e-6; the FMU valid and free of Python; what it cannot do refused."""

from __future__ import annotations

import subprocess
import zipfile

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException
from fmpy.validation import validate_fmu

from fixtures.fmi_host import Host
from fixtures.recorded import recorded
from fmu.components.chain import chain_class
from fmu.importer.adapter import FMUComponent
from fmu.native import build_native_fmu
from fmu.native.chain import native_chain_law

KINDS = ("mpc", "contact_qp")
FEED = [("mpc", "f_body", "contact_qp", "f_body")]
PY_PARAMS = {"base_step": 1e-3, "periods": [0.1, 0.1], "visible_after": [1e-3, 1e-3],
             "connections": "mpc.f_body>contact_qp.f_body"}


@pytest.fixture(scope="module")
def chain_fmu(tmp_path_factory):
    law = native_chain_law(KINDS, [0.1, 0.1], 1e-3, FEED)
    return build_native_fmu(law, 2, tmp_path_factory.mktemp("native_chain"))


def _chain_inputs(k: int) -> dict:
    """The recorded inputs of period k as the chain's inputs (KIND.NAME)."""
    out = {}
    for kind in KINDS:
        steps, _ = recorded(kind)
        out.update({f"{kind}.{n}": np.asarray(v, float) for n, v in steps[k].items()})
    return out


def _started(comp, params):
    comp.setup(params)
    comp.initialize()
    return comp


def test_the_native_chain_steps_as_the_gauss_seidel_pair(chain_fmu):
    """Periods 10..15 (1.0-1.6 s: lift and transport), 100 ticks each, the inputs of the
    next period from mid-period on."""
    py = _started(chain_class(KINDS)(), PY_PARAMS)
    nat = _started(FMUComponent(chain_fmu, "chain"), {})
    worst = 0.0
    for k in range(10, 16):
        for j in range(100):
            u = _chain_inputs(k if j < 50 else k + 1)
            n = (k - 10) * 100 + j
            for c in (py, nat):
                c.set_inputs(u)
                c.do_step(n * 1e-3, 1e-3)
            want, got = py.get_outputs(), nat.get_outputs()
            assert set(got) == set(want)
            for name, v in want.items():
                err = float(np.max(np.abs(np.asarray(got[name]) - v)))
                worst = max(worst, err)
                assert err <= 1e-6, (n, name, got[name], v)
    assert worst <= 1e-6


@pytest.mark.slow  # a second chain of both QP laws: 70 s of compiling on a 2-core machine
def test_a_member_fed_by_a_later_one_reads_its_outputs_before_the_tick(tmp_path):
    """The order reversed: the contact QP reads the MPC's f_body of the period before."""
    order = KINDS[::-1]
    law = native_chain_law(order, [0.1, 0.1], 1e-3, FEED)
    nat = _started(FMUComponent(build_native_fmu(law, 2, tmp_path), "chain"), {})
    py = _started(chain_class(order)(), PY_PARAMS)
    for n in range(300):
        u = _chain_inputs(10 + n // 100)
        for c in (py, nat):
            c.set_inputs(u)
            c.do_step(n * 1e-3, 1e-3)
        want, got = py.get_outputs(), nat.get_outputs()
        for name, v in want.items():
            np.testing.assert_allclose(got[name], v, rtol=0, atol=1e-6, err_msg=name)


def _set_inputs(host, k: int) -> None:
    host.set({f"{n}[{i + 1}]": float(x) for n, v in _chain_inputs(k).items()
              for i, x in enumerate(np.ravel(v))})


def test_a_restored_state_repeats_the_ticks_and_a_step_off_the_grid_is_an_error(chain_fmu):
    """Saved mid-period (tick 150), the next 100 ticks repeat after a restore and after a
    serialized round trip; h = 1.5 ms is refused as for any native FMU."""
    host = Host(chain_fmu)
    host.initialize()
    outs = [v.name for v in host.md.modelVariables if v.causality == "output"]
    for n in range(150):
        _set_inputs(host, 10 + n // 100)
        host.step(n * 1e-3, 1e-3)
    saved = host.get_state()

    def ticks():
        got = []
        for n in range(150, 250):
            _set_inputs(host, 10 + n // 100)
            host.step(n * 1e-3, 1e-3)
            got.append(host.get(outs))
        return got

    first = ticks()
    host.set_state(saved)
    assert ticks() == first
    host.set_state(host.deserialize(host.serialize(saved)))
    assert ticks() == first
    assert first[0] != first[-1]
    with pytest.raises(FMICallException):
        host.step(0.25, 1.5e-3)
    assert "not a whole multiple" in host.messages()
    host.free()


def test_valid_and_free_of_python(chain_fmu, tmp_path):
    assert validate_fmu(str(chain_fmu)) == []
    with zipfile.ZipFile(chain_fmu) as z:
        z.extractall(tmp_path)
    so = next(tmp_path.glob("binaries/linux64/*.so"))
    ldd = subprocess.run(["ldd", str(so)], capture_output=True, text=True, check=True).stdout
    nm = subprocess.run(["nm", "-D", "--undefined-only", str(so)], capture_output=True,
                        text=True, check=True).stdout
    assert "python" not in ldd.lower() and "Py" not in nm


def test_a_period_parameter_off_the_chain_s_is_refused(chain_fmu):
    with pytest.raises(Exception, match="mpc.ts must be 0.1 s"):
        _started(FMUComponent(chain_fmu, "chain"), {"mpc.ts": 0.05})


@pytest.mark.parametrize("args, says", [
    ((["mpc", "plant"], [0.1, 0.001], 1e-3), "no native law of plant"),
    ((KINDS, [0.1, 0.1], 1e-3, FEED, [1e-3, 0.02]), "latency"),
    ((KINDS, [0.1, 0.1005], 1e-3, FEED), "not a whole multiple"),
    ((KINDS, [0.1, 0.1], 1e-3, [("mpc", "f_body", "mpc", "f_e")]), "its own member"),
    ((KINDS, [0.1, 0.1], 1e-3, [("mpc", "f_body", "contact_qp", "F_body")]),
     "contact_qp has no input 'F_body'"),
    ((KINDS, [0.1, 0.1], 1e-3, [("mpc", "force", "contact_qp", "f_body")]),
     "mpc has no output 'force'"),
])
def test_what_it_cannot_do_is_refused(args, says):
    with pytest.raises(ValueError, match=says):
        native_chain_law(*args)


def test_a_member_s_guard_refuses_the_chain_s_step_in_its_words(chain_fmu):
    """A pose that is no unit quaternion at the MPC's input: the chain refuses the tick the
    MPC is due at with the MPC's message and the chain input's values; not due (tick 1),
    the MPC's guard refuses nothing."""
    host = Host(chain_fmu)
    host.initialize()
    good = _chain_inputs(10)
    host.set({f"{n}[{i + 1}]": v for n, val in good.items() for i, v in enumerate(val)})
    host.step(0.0, 1e-3)  # tick 0: both members due
    host.set({f"mpc.box_pose[{i + 1}]": v for i, v in enumerate([0.3, 0, 0.3, 1.1, 0, 0, 0])})
    host.step(1e-3, 1e-3)  # tick 1: nobody due, the bad pose is not read
    host.step(2e-3, 98e-3)  # ticks 2 to 99
    host.log.clear()
    with pytest.raises(FMICallException):
        host.step(0.1, 1e-3)  # tick 100: the MPC is due
    assert ("mpc: input box_pose must be a position and a unit quaternion (w, x, y, z), "
            "got [0.3, 0, 0.3, 1.1, 0, 0, 0]") in host.messages()
    host.free()
