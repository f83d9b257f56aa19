"""Where the controller's models differ from the plant it runs against (summary.json's
``model_mismatch``).

Three quantities are compared, each the value a component was set up with (its parameter
as given, else its declared start: an FMU's from its model description, so Duet's FMUs and
any FMU declaring these names are read as the in-process components are):

* ``box_mass_kg``: the plant's ``box_mass`` against the model mass of the observer, the MPC,
  the contact QP (its reserve rule's nominal load) and the EMPC (``mpc.mass``,
  ``contact.mass``);
* ``mu``: the plant's pad friction ``mu`` against the contact QP's, the grip reflex's and the
  EMPC's (``contact.mu``);
* ``arm_bases``: the plant's placement ([scene]) against each component that declares the
  placement parameters (contact QP, admittance, grip reflex, estimator, EMPC), as the four numbers
  base_offset, base_x, base_z, base_pitch.

Each entry is ``{"plant": value, "controller": {COMPONENT: value}}`` with only the components
that differ (an EMPC's two tables as ``NAME.mpc`` and ``NAME.contact``); a quantity on which
all agree is absent, so ``{}`` means the models agree with the plant.
"""

from __future__ import annotations

from controller.contact_qp import ContactQPParams
from controller.mpc import MPCParams
from fmu.components.placement import NAMES as PLACEMENT

#: component kind -> the parameter holding its box-mass model, its mu
MASS_OF = {"observer": "mass", "mpc": "mass", "contact_qp": "mass"}
MU_OF = {"contact_qp": "mu", "grip": "mu"}


def _value(comp, name: str):
    """The parameter ``name`` as the component was set up (given, else declared start);
    None when it declares no such parameter."""
    try:
        v = comp.param(name)
    except (KeyError, ValueError):
        return None
    return float(v) if isinstance(v, int | float) and not isinstance(v, bool) else v


def _placement(comp) -> dict | None:
    """The four placement numbers a component was set up with, None when it has none."""
    values = {n: _value(comp, n) for n in PLACEMENT}
    return None if any(v is None for v in values.values()) else values


def _empc(comp) -> dict:
    """(mass of its mpc table, of its contact table, its mu) as the EMPC sets them up."""
    p = comp.parameters
    mp, cp = dict(p.get("mpc", {})), dict(p.get("contact", {}))
    return {"mpc.mass": float(mp.get("mass", MPCParams().mass)),
            "contact.mass": float(cp.get("mass", ContactQPParams().mass)),
            "contact.mu": float(cp.get("mu", ContactQPParams().mu))}


def model_mismatch(plan, components: dict) -> dict:
    """``model_mismatch`` of a run (module docstring) from its plan (each component's role:
    its kind, or the model name of one of Duet's FMUs) and its components (name ->
    component, set up); {} without a plant."""
    kinds = {n: plan.components[n].role for n in components}
    plant = plan.plant and components[plan.plant.name]
    if plant is None:
        return {}
    truth = {"box_mass_kg": _value(plant, "box_mass"), "mu": _value(plant, "mu"),
             "arm_bases": _placement(plant)}
    found = {k: {} for k in truth}
    for name, comp in components.items():
        kind = kinds[name]
        if name == plan.plant.name:
            continue
        if kind == "empc":
            e = _empc(comp)
            for key, q in (("mpc.mass", "box_mass_kg"), ("contact.mass", "box_mass_kg"),
                           ("contact.mu", "mu")):
                found[q][f"{name}.{key.split('.')[0]}"] = e[key]
        if kind in MASS_OF:
            found["box_mass_kg"][name] = _value(comp, MASS_OF[kind])
        if kind in MU_OF:
            found["mu"][name] = _value(comp, MU_OF[kind])
        bases = _placement(comp)
        if bases is not None:
            found["arm_bases"][name] = bases
    out = {}
    for q, plant_value in truth.items():
        differ = {n: v for n, v in found[q].items() if v is not None and v != plant_value}
        if plant_value is not None and differ:
            out[q] = {"plant": plant_value, "controller": differ}
    return out


def mismatch_line(mismatch: dict) -> str:
    """One line for the terminal naming each quantity and who differs, e.g. ``model
    mismatch: box_mass_kg plant 0.45 vs observer 0.28, mpc 0.28``."""
    parts = []
    for q, entry in mismatch.items():
        others = ", ".join(f"{n} {_short(v)}" for n, v in entry["controller"].items())
        parts.append(f"{q} plant {_short(entry['plant'])} vs {others}")
    return "model mismatch (controller's model vs plant): " + "; ".join(parts)


def _short(v) -> str:
    if isinstance(v, dict):
        return "(" + ", ".join(f"{k} {x:g}" for k, x in v.items()) + ")"
    return f"{v:g}" if isinstance(v, float) else str(v)
