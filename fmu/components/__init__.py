"""One thin component per law and for the plant (the kinds in ``_WHERE`` below); no law
lives here.

:data:`BUILTIN` maps a kind to its class and imports the module only when the kind is used,
so an FMU of a controller component does not import DART. A kind ``chain__A__B`` is the
chain of kinds A and B (:mod:`fmu.components.chain`: several components stepped as one, for
export); it is made on first use and not listed.
"""

from __future__ import annotations

import importlib
from collections.abc import Mapping

_WHERE = {
    "plant": ("plant", "PlantComponent"),
    "reference": ("reference", "ReferenceComponent"),
    "observer": ("observer", "ObserverComponent"),
    "mpc": ("mpc", "MPCComponent"),
    "contact_qp": ("contact_qp", "ContactQPComponent"),
    "admittance": ("admittance", "AdmittanceComponent"),
    "grip": ("grip", "GripComponent"),
    "empc": ("empc", "EMPCComponent"),
    "constant_wrenches": ("constant", "ConstantWrenches"),
    "estimator": ("estimator", "EstimatorComponent"),
}


class _Registry(Mapping):
    def __getitem__(self, kind: str):
        if kind not in _WHERE and isinstance(kind, str) and kind.startswith("chain__"):
            from .chain import chain_class, member_kinds

            return chain_class(member_kinds(kind))
        module, cls = _WHERE[kind]
        return getattr(importlib.import_module(f"{__name__}.{module}"), cls)

    def __iter__(self):
        return iter(_WHERE)

    def __len__(self):
        return len(_WHERE)


BUILTIN = _Registry()


def __getattr__(name: str):
    # ``from fmu.components import EstimatorComponent`` keeps working, lazily.
    for kind, (_module, cls) in _WHERE.items():
        if cls == name:
            return BUILTIN[kind]
    raise AttributeError(name)
