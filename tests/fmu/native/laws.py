"""The laws the native-FMU tests build: a toy integrator and one arm's admittance step."""

from __future__ import annotations

import casadi as ca
import numpy as np

from controller.admittance import AdmittanceParams, arm_step_function
from fmu.component import Variable
from fmu.native import NativeLaw

MODES = ("add", "subtract")


def toy_step() -> ca.Function:
    """z' = z + P g s e c u (s = +1 for 'add', -1 for 'subtract'; e enabled; c an integer
    scale), n' = n + 1; outputs y = z', count = n'."""
    z, n, u = ca.SX.sym("z", 3), ca.SX.sym("n"), ca.SX.sym("u", 3)
    g, P, mode = ca.SX.sym("gain"), ca.SX.sym("period"), ca.SX.sym("mode")
    scale, enabled = ca.SX.sym("scale"), ca.SX.sym("enabled")
    z1 = z + P * g * (1 - 2 * mode) * enabled * scale * u
    return ca.Function("toy_step", [z, n, u, g, P, mode, scale, enabled], [z1, n + 1, z1, n + 1],
                       ["z", "n", "u", "gain", "period", "mode", "scale", "enabled"],
                       ["z_next", "n_next", "y", "count"])


def toy_check() -> ca.Function:
    """The toy's parameter rules: gain at most 100, scale positive."""
    g, scale = ca.SX.sym("gain"), ca.SX.sym("scale")
    return ca.Function("toy_check", [g, scale], [g <= 100, scale > 0], ["gain", "scale"],
                       ["gain_ok", "scale_ok"])


def toy_law() -> NativeLaw:
    """A discrete integrator with a tunable gain, period 1 ms and a string parameter."""
    return NativeLaw(
        name="toy_integrator", step=toy_step(),
        roles={"z": ("state", "z"), "n": ("state", "n"), "u": ("input", "u"),
               "gain": ("parameter", "gain"), "period": ("parameter", "period"),
               "mode": ("parameter", "mode"), "scale": ("parameter", "scale"),
               "enabled": ("parameter", "enabled")},
        outputs={"z_next": ("state", "z"), "n_next": ("state", "n"), "y": ("output", "y"),
                 "count": ("output", "count")},
        period="period", initial_state={"z": (0.0, 0.0, 0.0), "n": (0.0,)},
        variables=(
            Variable("u", "input", 3, "m/s", "rate being integrated", start=(1.0, 2.0, -1.0)),
            Variable("y", "output", 3, "m", "integral of gain times rate"),
            Variable("count", "output", 1, "1", "law steps taken"),
            Variable("gain", "parameter", 1, "1", "integrator gain", start=2.0, tunable=True),
            Variable("period", "parameter", 1, "s", "law period", start=1e-3),
            Variable("mode", "parameter", 1, "1", "add or subtract the rate", start="add",
                     type="string"),
            Variable("scale", "parameter", 1, "1", "integer scale of the rate", start=1,
                     type="integer"),
            Variable("enabled", "parameter", 1, "1", "integrate at all", start=True,
                     type="boolean"),
        ),
        choices={"mode": MODES}, check=toy_check(),
        check_messages=("gain must be at most 100", "scale must be positive"))


def arm_law() -> NativeLaw:
    """One arm's admittance and velocity loop (controller.admittance.arm_step_function)."""
    from fmu.components.geometry import ArmModels

    chain = ArmModels().chain
    p = AdmittanceParams(joint_velocity_limits=tuple(chain.velocity_limits))
    f = arm_step_function(chain, p)
    return NativeLaw(
        name="arm_admittance", step=f,
        roles={"q": ("input", "q"), "twist": ("state", "twist"), "x_err": ("state", "x_err"),
               "wrench_meas": ("input", "wrench_meas"), "wrench_des": ("input", "wrench_des"),
               "twist_des": ("input", "twist_des")},
        outputs={"qdot": ("output", "qdot"), "twist_next": ("state", "twist"),
                 "x_err_next": ("state", "x_err"), "w": ("output", "manipulability")},
        period=p.period, initial_state={"twist": (0.0,) * 6, "x_err": (0.0,) * 6},
        variables=(
            Variable("q", "input", 7, "rad", "joint positions",
                     start=(0.0, 0.3, 0.0, 1.2, 0.0, 0.8, 0.0)),
            Variable("wrench_meas", "input", 6, "N|N.m", "measured wrench, sensor frame",
                     start=(1.0, 0.0, -2.0, 0.0, 0.1, 0.0)),
            Variable("wrench_des", "input", 6, "N|N.m", "desired wrench, sensor frame"),
            Variable("twist_des", "input", 6, "m/s|rad/s", "reference twist, sensor frame"),
            Variable("qdot", "output", 7, "rad/s", "joint velocity command"),
            Variable("manipulability", "output", 1, "1", "sqrt(det J J')"),
        ),
        description="one arm's admittance with inner velocity loop (eq. 21-25)")


def random_inputs(law: NativeLaw, rng: np.random.Generator) -> dict[str, np.ndarray]:
    """Random values for every input variable of ``law``."""
    return {v.name: v.start_value() + 0.5 * rng.standard_normal(v.size)
            for v in law.variables if v.causality == "input"}


def qp_law(plugin: str) -> NativeLaw:
    """x' = the point nearest x + P u with |sum x'| <= limit and |x'_i| <= 2 limit: a casadi
    conic (``plugin``: qrqp or daqp) inside the step, whose generated code has memory."""
    H, A = ca.DM.eye(3), ca.DM([[1.0, 1.0, 1.0]])
    opts = {"qrqp": {"print_iter": False, "print_header": False, "print_info": False},
            "daqp": {}}[plugin]
    qp = ca.conic(f"clip_{plugin}", plugin, {"h": H.sparsity(), "a": A.sparsity()},
                  {**opts, "error_on_fail": False})
    x, u, lim = ca.MX.sym("x", 3), ca.MX.sym("u", 3), ca.MX.sym("limit")
    sol = qp(h=H, g=-(x + 1e-3 * u), a=A, lba=-lim, uba=lim, lbx=-2 * lim, ubx=2 * lim)
    f = ca.Function(f"qp_step_{plugin}", [x, u, lim], [sol["x"], sol["x"]],
                    ["x", "u", "limit"], ["x_next", "y"])
    return NativeLaw(
        name=f"clip_{plugin}", step=f,
        roles={"x": ("state", "x"), "u": ("input", "u"), "limit": ("parameter", "limit")},
        outputs={"x_next": ("state", "x"), "y": ("output", "y")},
        period=1e-3, initial_state={"x": (0.0, 0.0, 0.0)},
        variables=(Variable("u", "input", 3, "1", "push", start=(300.0, 100.0, 0.0)),
                   Variable("y", "output", 3, "1", "the bounded point"),
                   Variable("limit", "parameter", 1, "1", "bound of the sum", start=0.2,
                            tunable=True)))


def guarded_toy_law() -> NativeLaw:
    """The toy integrator with two input guards: |u| at most 10 (shown), and u_3 not
    negative while the gain is above 50 (not shown)."""
    law = toy_law()
    f = law.step
    syms = [ca.SX.sym(n, f.sparsity_in(i)) for i, n in enumerate(f.name_in())]
    res = f.call(syms)
    u, g = syms[f.name_in().index("u")], syms[f.name_in().index("gain")]
    guards = ca.vertcat(ca.norm_2(u) > 10, ca.logic_and(g > 50, u[2] < 0))
    step = ca.Function("toy_guarded_step", syms, [*res, guards], f.name_in(),
                       [*f.name_out(), "refused"])
    return NativeLaw(
        name="toy_guarded", step=step, roles=law.roles,
        outputs={**law.outputs, "refused": ("guard", "guards")}, period=law.period,
        initial_state=law.initial_state, variables=law.variables, choices=law.choices,
        check=law.check, check_messages=law.check_messages,
        guards=(("input u must be at most 10 in size", "u"),
                ("input u[3] must not be negative with a gain above 50", "")))
