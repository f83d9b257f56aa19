"""FMI 2.0 co-simulation adapter of the generic slave, on pythonfmu."""

from __future__ import annotations

from xml.etree.ElementTree import Element, SubElement

from pythonfmu import Boolean, DefaultExperiment, Fmi2Causality, Fmi2Slave, Integer, Real, String
from pythonfmu.enums import Fmi2Initial, Fmi2Status, Fmi2Variability

from .slave import SlaveCore
from .units import UNITS

_TYPES = {"real": Real, "integer": Integer, "boolean": Boolean, "string": String}
_TAGS = {"real": "Real", "integer": "Integer", "boolean": "Boolean", "string": "String"}


class Fmi2Adapter(SlaveCore, Fmi2Slave):
    """A Duet component as an FMI 2.0 slave (the generated script names the component)."""

    def __init__(self, **kwargs):
        Fmi2Slave.__init__(self, **kwargs)
        self._core_init(DefaultExperiment)
        self.register_scalars(_TYPES, Fmi2Causality, Fmi2Variability, Fmi2Initial.calculated)

    # -- fast value transfer (one list access per scalar) ----------------------------------
    def get_real(self, vrs):
        return self.core_get(vrs)

    def set_real(self, vrs, values):
        self.core_set(vrs, values)

    get_integer = get_boolean = get_string = get_real
    set_integer = set_boolean = set_string = set_real

    def report(self, text: str) -> None:
        self.log(text, Fmi2Status.error)

    # -- model description: units, output dependencies, initial unknowns ------------------
    def to_xml(self, model_options=None) -> Element:
        root = super().to_xml(model_options or {})
        cs = root.find("CoSimulation")
        cs.set("canGetAndSetFMUstate", "true")  # SlaveCore._get_fmu_state and the rest
        cs.set("canSerializeFMUstate", "true")
        used = sorted({s.unit for s in self.scalars if s.unit})
        units = Element("UnitDefinitions")
        for name in used:
            u = SubElement(units, "Unit", name=name)
            SubElement(u, "BaseUnit", {k: str(v) for k, v in UNITS[name].items()})
        root.insert(list(root).index(root.find("CoSimulation")) + 1, units)
        for s, el in zip(self.scalars, root.find("ModelVariables"), strict=True):
            if s.unit:
                el.find(_TAGS[s.type]).set("unit", s.unit)
            if s.type == "real" and s.start is not None:  # exact (pythonfmu writes 16 digits)
                el.find("Real").set("start", repr(float(s.start)))
        self.describe_tool(root)
        # Outputs are computed in doStep and held until the next one: at a communication point
        # none depends on an input directly (no direct feedthrough). FMI 2.0.4 Sec. 2.2.8:
        # ``dependencies`` absent means "depends on all knowns", an empty list "on none".
        structure = root.find("ModelStructure")
        outputs = [i for i, s in enumerate(self.scalars) if s.causality == "output"]
        listed = structure.find("Outputs")
        for el in listed.iter("Unknown") if listed is not None else ():
            el.set("dependencies", "")
        if outputs:
            init = SubElement(structure, "InitialUnknowns")
            for i in outputs:
                SubElement(init, "Unknown", index=str(i + 1))
        return root
