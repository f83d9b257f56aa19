"""Every law's compiled step functions, built once per process (controller.codegen).

``step_function(name)`` returns the named casadi Function, compiled to C when the machine
has a compiler (else casadi's interpreter): the functions the 1 kHz components call.
``FUNCTIONS`` lists them; ``python -m controller.build_laws`` compiles them all ahead.
"""

from __future__ import annotations

from functools import cache

import casadi as ca

from .codegen import compiled


def _observer() -> ca.Function:
    from .observer_step import observer_step_function
    return observer_step_function()


def _admittance() -> ca.Function:
    from .admittance_step import dual_arm_step_function
    from .kinematics import gen3_urdf_path, load_chain
    return dual_arm_step_function(load_chain(gen3_urdf_path(), "base_link",
                                             "end_effector_link"))


def _grip() -> ca.Function:
    from .grip import grip_step_function
    return grip_step_function()


def _reference_sample() -> ca.Function:
    from .reference_casadi import reference_sample_function
    return reference_sample_function()


def _reference_preview() -> ca.Function:
    from .reference_casadi import reference_preview_function
    return reference_preview_function(PREVIEW_HORIZON)


def _empc_stack() -> ca.Function:
    from .contact_qp import ContactQPParams, constraint_rows
    from .empc import CONTACTS, stacking_function
    return stacking_function(PREVIEW_HORIZON, CONTACTS, constraint_rows(ContactQPParams()))


#: the MPC's horizon N: the reference's preview has N + 1 points
PREVIEW_HORIZON = 10

#: name -> builder of the symbolic Function (before compilation)
FUNCTIONS = {"observer_step": _observer, "admittance_step": _admittance, "grip_step": _grip,
             "reference_sample": _reference_sample, "reference_preview": _reference_preview,
             "empc_stack": _empc_stack}


@cache
def symbolic(name: str) -> ca.Function:
    """The named Function as casadi builds it (interpreted)."""
    return FUNCTIONS[name]()


def step_function(name: str) -> ca.Function:
    """The named Function, compiled when possible (controller.codegen.compiled)."""
    return compiled(symbolic(name))
