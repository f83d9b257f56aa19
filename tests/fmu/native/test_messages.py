"""Issue 26, the messages of the native FMUs as a user reads them: a step is printed as the
shortest text of its double ("0.0005 s", was "0.00050000000000000001 s"); the law's name
comes once ("contact_qp: contact_qp mu ..." before); a refused parameter shows its value as
the Python component's message does (the reference's lift_start); an FMI 3 FMU names FMI 3's
functions (fmi3DeserializeFMUState, not FMI 2's deserializeFMUstate); and the README names
the contact QP's tunables as its variables are named."""

import re
from pathlib import Path

import pytest
from fmpy.fmi1 import FMICallException

from fixtures.fmi_host import Host
from fmu.components.contact_qp import ContactQPComponent
from fmu.components.reference import ReferenceComponent

ROOT = Path(__file__).resolve().parents[3]
ERROR = 3


def _refused(host, call, *args) -> str:
    host.log.clear()
    with pytest.raises(FMICallException) as e:
        call(*args)
    assert e.value.status == ERROR
    return host.messages()


@pytest.mark.parametrize("version", [2, 3])
def test_a_step_is_printed_as_the_shortest_text_of_its_double(native_fmus, version):
    host = Host(native_fmus[version] / "observer.fmu")
    host.initialize()
    h = 0.0015 - 0.001  # 0.0005000000000000001 as a double: printed as Python prints it
    says = _refused(host, host.step, 0.0, h)
    assert f"observer: communication step h = {h!r} s is not a whole multiple of the period " \
           "0.001 s (within 1 ns)" in says
    host = Host(native_fmus[version] / "observer.fmu")
    host.initialize()
    assert "h = 0.0005 s" in _refused(host, host.step, 0.0, 0.0005)


@pytest.mark.parametrize("version", [2, 3])
def test_the_laws_name_comes_once_and_the_value_as_the_component_gives_it(native_fmus,
                                                                           version):
    host = Host(native_fmus[version] / "contact_qp.fmu")
    host.enter_initialization()
    host.set({"mu": 0.0})
    says = _refused(host, host.fmu.exitInitializationMode)
    assert "contact_qp: contact_qp" not in says
    with pytest.raises(ValueError) as e:  # the component's own words, the reference
        c = ContactQPComponent()
        c.setup({"mu": 0.0})
        c.initialize()
    assert str(e.value) == "contact_qp mu must be positive, got 0.0"
    assert says == "contact_qp mu must be positive, got 0"


@pytest.mark.parametrize("version", [2, 3])
def test_the_native_reference_shows_the_value_the_python_one_shows(native_fmus, version):
    params = {"t0": 1.0, "lift": 0.02, "lift_start": 5.0}
    with pytest.raises(ValueError) as e:
        c = ReferenceComponent()
        c.setup(params)
        c.initialize()
    host = Host(native_fmus[version] / "reference.fmu")
    host.enter_initialization()
    host.set(params)
    says = _refused(host, host.fmu.exitInitializationMode)
    want, value = str(e.value).rsplit(", got ", 1)
    assert want == "reference: lift_start must be in [0, t0)"
    head, got = says.rsplit(", got ", 1)
    assert head == want and float(got) == float(value) == 5.0


@pytest.mark.parametrize("version", [2, 3])
def test_the_state_functions_are_named_as_the_fmi_version_spells_them(native_fmus, version):
    host = Host(native_fmus[version] / "observer.fmu")
    host.initialize()
    says = _refused(host, host.deserialize, b"not a state")
    name = {2: "fmi2DeSerializeFMUstate", 3: "fmi3DeserializeFMUState"}[version]
    assert says.startswith(f"observer: {name}: 11 bytes, a state of this FMU has ")
    if version == 3:
        assert "FMUstate" not in says


def test_the_readme_names_the_contact_qps_tunables_as_its_variables():
    text = (ROOT / "README.md").read_text()
    tunable = sorted(v.name for v in ContactQPComponent.variables if v.tunable)
    m = re.search(r"the contact QP's ([\w`, ]+?) are `tunable`", text)
    assert m, "the README's sentence on the tunable parameters"
    named = sorted(n.strip(" `") for n in m.group(1).replace(" and ", ", ").split(","))
    assert named == tunable == ["f_lower", "f_upper", "margin", "mu"]
    assert "f_L" not in text and "f_U" not in text
