"""A NativeLaw that does not fit its Function is refused at construction, naming the
mismatch (before any code is generated)."""

import dataclasses

import casadi as ca
import pytest

from fixtures.native_laws import toy_law
from fmu.component import Variable


def _without(d: dict, key: str) -> dict:
    return {k: v for k, v in d.items() if k != key}


def _vars(law, name, **change):
    return tuple(dataclasses.replace(v, **change) if v.name == name else v
                 for v in law.variables)


CASES = {
    "an input without a role": (lambda law: {"roles": _without(law.roles, "gain")},
                                "step input 'gain' has no role"),
    "a state never written": (lambda law: {"outputs": _without(law.outputs, "n_next")},
                              "state 'n' must be read by one input and written by one"),
    "an output never written": (lambda law: {"outputs": _without(law.outputs, "count")},
                                "output 'count' must be written by one output of step"),
    "a role on an output": (lambda law: {"roles": {**law.roles, "u": ("input", "y")}},
                            "'y' has causality 'output', used as 'input'"),
    "a size mismatch": (lambda law: {"initial_state": {**law.initial_state, "z": (0.0,)}},
                        "step input 'z' has 3 entries, state 'z' has 1"),
    "a string without choices": (lambda law: {"choices": {}},
                                 "string variable 'mode' must be a parameter with choices"),
    "a start not among the choices": (lambda law: {"choices": {"mode": ("up", "down")}},
                                      "start 'add' of 'mode' is not one of"),
    "a tunable period": (lambda law: {"variables": _vars(law, "period", tunable=True)},
                         "must be a fixed real scalar parameter"),
    "a bad name": (lambda law: {"name": "toy-law"}, "name must be a C identifier"),
    "a missing description": (lambda law: {"variables": _vars(law, "u", description="")},
                              "variable 'u' needs a description"),
    "check messages miscounted": (lambda law: {"check_messages": ("one",)},
                                  "check has 2 outputs, check_messages 1"),
    "a negative period": (lambda law: {"variables": _vars(law, "period", start=-1e-3)},
                          "period must be positive"),
    "guards without a guard output": (
        lambda law: {"guards": (("input u must be small", "u"),)},
        "guards need one step output with the role ('guard', 'guards')"),
    "a guard output without guards": (
        lambda law: {"outputs": {**law.outputs, "y": ("guard", "guards")}},
        "step output 'y' has 3 entries, guard 'guards' has 0"),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_an_inconsistent_law_is_refused(case):
    law = toy_law()
    change, says = CASES[case]
    with pytest.raises(ValueError, match="native law") as e:
        dataclasses.replace(law, **change(law))
    assert says in str(e.value)


def test_a_sparse_output_is_refused():
    x = ca.SX.sym("x", 2)
    f = ca.Function("f", [x], [ca.vertcat(x[0], ca.SX(1, 1))], ["x"], ["x_next"])
    assert not f.sparsity_out(0).is_dense()
    with pytest.raises(ValueError, match="step output 'x_next' is sparse"):
        dataclasses.replace(toy_law(), step=f, roles={"x": ("state", "x")},
                            outputs={"x_next": ("state", "x")}, initial_state={"x": (0, 0)},
                            variables=(Variable("p", "parameter", 1, "s", "period",
                                                start=1e-3),), period="p", choices={})


@pytest.mark.parametrize("guards, says", [
    ((("too big", "y"), ("no", "")), "guard 'too big' shows 'y', which is not an input"),
    ((("", "u"), ("no", "")), "a guard needs a message"),
    ((("one", "u"),), "step output 'refused' has 2 entries, guard 'guards' has 1"),
])
def test_inconsistent_guards_are_refused(guards, says):
    from fixtures.native_laws import guarded_toy_law

    law = guarded_toy_law()
    with pytest.raises(ValueError, match="native law") as e:
        dataclasses.replace(law, guards=guards)
    assert says in str(e.value)
