"""Issue 13, defect 4: a failure gives a non-OK status at the call that failed, its message
through the FMI logger first. FMI 2 (pythonfmu 0.7's wrapper): Fatal, the only non-OK
status it can return there; FMI 3 (pythonfmu3): Error from doStep, Fatal elsewhere. After
Fatal the host calls nothing more (FMI), so these instances are left as they are."""


import numpy as np
import pytest
from fmpy.fmi1 import FMICallException

from fixtures.fmi_host import Host

FATAL, ERROR = 4, 3


@pytest.mark.parametrize("version", [2, 3])
def test_an_invalid_parameter_fails_exit_initialization_mode_with_the_message(fmus, version):
    host = Host(fmus[version] / "observer.fmu")
    host.enter_initialization()
    host.set({"delta": -1.0})
    with pytest.raises(FMICallException) as e:
        host.fmu.exitInitializationMode()
    assert e.value.status == FATAL
    assert "observer delta must be positive, got -1.0" in host.messages()
    assert ERROR in {s for s, _m in host.log}  # the slave's own message, as an error


@pytest.mark.parametrize("version", [2, 3])
def test_an_invalid_parameter_fails_the_get_that_initializes(fmus, version):
    """In initialization mode a get computes the initial outputs: that get fails (before,
    it returned OK and left a Python error set: SystemError in FMPy)."""
    host = Host(fmus[version] / "reference.fmu")
    host.enter_initialization()
    host.set({"t0": 1.0, "lift": 0.02, "lift_start": 5.0})
    with pytest.raises(FMICallException) as e:
        host.get(["p_ref[1]"])
    assert e.value.status == FATAL
    assert "lift_start must be in [0, t0), got 5.0" in host.messages()


@pytest.mark.parametrize("version", [2, 3])
def test_a_failing_step_is_not_a_discard(fmus, version):
    host = Host(fmus[version] / "observer.fmu")
    host.initialize()
    host.step(0.0, 1e-3)
    host.set({"f_applied[1]": float("nan")})
    with pytest.raises(FMICallException) as e:
        host.step(1e-3, 1e-3)
    assert e.value.status == (FATAL if version == 2 else ERROR)
    assert "applied force must be 3 finite values" in host.messages()
    if version == 3:  # Error: the instance may still be asked for values and freed
        assert all(np.isfinite(host.get(["f_e[1]", "x_est[1]"])))  # those of 1 ms
        host.log.clear()
        with pytest.raises(FMICallException) as again:
            host.step(2e-3, 1e-3)
        assert again.value.status == ERROR
        host.free()


@pytest.mark.parametrize("version", [2, 3])
def test_setting_a_fixed_parameter_after_initialization_fails_that_set(fmus, version):
    host = Host(fmus[version] / "observer.fmu")
    host.initialize()
    with pytest.raises(FMICallException) as e:
        host.set({"mass": 0.5})
    assert e.value.status == FATAL
    assert "parameter(s) mass are fixed" in host.messages()


@pytest.mark.parametrize("version", [2, 3])
def test_a_pose_that_is_not_a_pose_is_named_as_such(fmus, version):
    """A zero quaternion is a bad box_pose, not a bad force (the old misleading message)."""
    host = Host(fmus[version] / "observer.fmu")
    host.initialize(**{f"box_pose[{i}]": 0.0 for i in range(4, 8)})
    with pytest.raises(FMICallException):
        host.step(0.0, 1e-3)
    assert "box_pose must be a position and a unit quaternion" in host.messages()
    if version == 3:
        host.free()


