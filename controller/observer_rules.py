"""The observer's parameter rules, written once (controller.rules).

:data:`LAW_RULES` are eq. 7's gains and period (controller.observer.ESOParams checks them);
:data:`COMPONENT_RULES` the component's tool mass and release height
(fmu.components.observer checks them); the native FMU's check compiles both
(fmu.native.laws.observer_law; its period it checks itself).
"""

from __future__ import annotations

from .rules import Rule, finite

LAW_RULES = (
    Rule("beta", 3, "observer beta must be three positive gains",
         lambda v: finite(v) * (v > 0)),
    Rule("alpha", 2, "observer alpha must be two values in [0, 1]",
         lambda v: (v >= 0) * (v <= 1)),
    Rule("delta", None, "observer delta must be positive", lambda v: v > 0),
    Rule("mass", None, "observer mass must be positive", lambda v: v > 0),
    Rule("period", None, "observer period must be positive", lambda v: v > 0),
)

COMPONENT_RULES = (
    Rule("tool_mass", None, "observer tool_mass must be >= 0",
         lambda v: finite(v) * (v >= 0)),
    Rule("release_height", None, "observer release_height must be >= 0",
         lambda v: finite(v) * (v >= 0)),
)
