"""modelDescription.xml of a native FMU, FMI 2.0 or 3.0 (with a placeholder for the token).

Outputs are computed in doStep and held until the next one, so none depends directly on an
input or parameter at a communication point: every output is listed with an empty
``dependencies`` (FMI 2.0.4 Sec. 2.2.8, FMI 3.0 Sec. 2.4.8: absent would mean "on all").
Before the first step an output holds its declared start (zeros unless declared).
"""

from __future__ import annotations

from xml.etree.ElementTree import Element, SubElement, indent, tostring

from ..component import EXPERIMENT_STOP
from ..export.about import about
from ..export.units import UNITS
from .c_tables import TOKEN_PLACEHOLDER
from .layout import scalars
from .spec import NativeLaw, experiment_step

LAYER = "fmu.native"
_TYPES2 = {"real": "Real", "integer": "Integer", "boolean": "Boolean", "string": "String"}
_TYPES3 = {"real": "Float64", "integer": "Int32", "boolean": "Boolean", "string": "String"}


def _start(s) -> str:
    if s.type == "boolean":
        return "true" if s.start else "false"
    return repr(float(s.start)) if s.type == "real" else str(s.start)


def _units(root: Element, names: set[str]) -> None:
    if not names:
        return
    units = SubElement(root, "UnitDefinitions")
    for name in sorted(names):
        SubElement(SubElement(units, "Unit", name=name), "BaseUnit",
                   {k: str(v) for k, v in UNITS[name].items()})


def _common(root: Element, law: NativeLaw, unit_names: set[str]) -> None:
    _units(root, unit_names)
    cats = SubElement(root, "LogCategories")
    SubElement(cats, "Category", name="logStatusError", description="errors")
    SubElement(root, "DefaultExperiment", experiment(law))


def experiment(law: NativeLaw) -> dict[str, str]:
    """The DefaultExperiment's attributes: from 0 to experiment A's stop time, in steps of the
    component's period (fmu.native.spec.experiment_step), as the Python FMUs have it."""
    return {"startTime": "0.0", "stopTime": repr(EXPERIMENT_STOP),
            "stepSize": repr(experiment_step(law))}


def _header(law: NativeLaw) -> dict[str, str]:
    """The root's description, tool, naming and the project's attributes (fmu.export.about)."""
    project = about()
    return {"description": _description(law), "generationTool": project.tool(LAYER),
            "variableNamingConvention": "structured", **project.attributes()}


def _description(law: NativeLaw) -> str:
    return law.description or f"{law.name}: a Duet law as a native co-simulation FMU"


def _attributes(s) -> dict:
    """The attributes a scalar has in both FMI versions' descriptions."""
    attrs = {"name": s.name, "valueReference": str(s.vr), "description": s.description,
             "causality": s.causality,
             "variability": s.variability if s.type == "real" or s.causality == "parameter"
             else "discrete"}
    if s.causality == "output":
        attrs["initial"] = "calculated"
    return attrs


def fmi2(law: NativeLaw) -> Element:
    """The FMI 2.0 model description."""
    sc = scalars(law)
    root = Element("fmiModelDescription", fmiVersion="2.0", modelName=law.name,
                   guid=TOKEN_PLACEHOLDER, **_header(law), numberOfEventIndicators="0")
    SubElement(root, "CoSimulation", modelIdentifier=law.name, needsExecutionTool="false",
               canHandleVariableCommunicationStepSize="true", canInterpolateInputs="false",
               maxOutputDerivativeOrder="0", canRunAsynchronuously="false",
               canBeInstantiatedOnlyOncePerProcess="false",
               canNotUseMemoryManagementFunctions="true", canGetAndSetFMUstate="true",
               canSerializeFMUstate="true", providesDirectionalDerivative="false")
    _common(root, law, {s.unit for s in sc if s.unit})
    mv = SubElement(root, "ModelVariables")
    for s in sc:
        attrs = _attributes(s)
        el = SubElement(SubElement(mv, "ScalarVariable", attrs), _TYPES2[s.type])
        if s.unit:
            el.set("unit", s.unit)
        if s.causality != "output":
            el.set("start", _start(s))
    ms = SubElement(root, "ModelStructure")
    outs = [i + 1 for i, s in enumerate(sc) if s.causality == "output"]
    if outs:
        listed, init = SubElement(ms, "Outputs"), SubElement(ms, "InitialUnknowns")
        for i in outs:
            SubElement(listed, "Unknown", index=str(i), dependencies="")
            SubElement(init, "Unknown", index=str(i), dependencies="")
    return root


def fmi3(law: NativeLaw) -> Element:
    """The FMI 3.0 model description (``time`` is the last value reference)."""
    sc = scalars(law)
    root = Element("fmiModelDescription", fmiVersion="3.0", modelName=law.name,
                   instantiationToken=TOKEN_PLACEHOLDER, **_header(law))
    SubElement(root, "CoSimulation", modelIdentifier=law.name,
               canHandleVariableCommunicationStepSize="true", canGetAndSetFMUState="true",
               canSerializeFMUState="true", hasEventMode="false",
               providesIntermediateUpdate="false")
    _common(root, law, {s.unit for s in sc if s.unit} | {"s"})
    mv = SubElement(root, "ModelVariables")
    for s in sc:
        attrs = _attributes(s)
        if s.unit:
            attrs["unit"] = s.unit
        el = SubElement(mv, _TYPES3[s.type], attrs)
        if s.causality != "output":
            if s.type == "string":
                SubElement(el, "Start", value=s.start)
            else:
                el.set("start", _start(s))
    SubElement(mv, "Float64", name="time", valueReference=str(len(sc)),
               description="simulation time", causality="independent",
               variability="continuous", unit="s")
    ms = SubElement(root, "ModelStructure")
    outs = [s.vr for s in sc if s.causality == "output"]
    for tag in ("Output", "InitialUnknown"):
        for vr in outs:
            SubElement(ms, tag, valueReference=str(vr), dependencies="")
    return root


def model_description(law: NativeLaw, version: int) -> str:
    """The XML text (UTF-8 declaration, indented) for FMI ``version`` 2 or 3."""
    root = {2: fmi2, 3: fmi3}[version](law)
    indent(root)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + tostring(root, encoding="unicode") + "\n"
