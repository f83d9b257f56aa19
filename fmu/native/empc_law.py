"""Native law of the EMPC: the component's QP data -> casadi's DAQP conic -> read-out.

The step Function composes the casadi Function the in-process component evaluates
(fmu.components.empc.empc_qp_function: the MPC's condensed QP, the grasp rows and read-out
W, their stacking into the 240-variable QP with 780 rows) with casadi's ``conic`` of the
``daqp`` plugin, as the native MPC and contact QP do (fmu.native.qp_laws: success is the
KKT check of the answer, a step that is not solved keeps the last solved outputs and sets
``unsolved``, bad inputs are refused by the guards in the component's words). The check
here is the same kkt_ok on MX expressions (loops in the generated C): as SX, the products
with the 780 x 240 rows would be some 400 000 lines of C.

Parameters. The component takes two tables, ``mpc`` (MPCParams) and ``contact``
(ContactQPParams and the pads' size); the FMU declares the fields the EMPC reads as
parameters named ``mpc.FIELD`` and ``contact.FIELD`` (as ``duet describe empc`` lists them),
with the declarations (units, starts, meaning) of the MPC and contact-QP components, none
tunable (the component takes no tuning). What differs from the component: DAQP only
(``mpc.backend`` = 'daqp'), and a positive friction reserve (the rows are fixed at 9 a
contact), as for the native contact QP. The period is ``mpc.ts``.
"""

from __future__ import annotations

import dataclasses

import casadi as ca

from controller.empc import CONTACTS, REGULARIZATION, force_rows
from controller.mpc import MODELS, QP_PARAMS
from controller.pose_checks import pose_ok_sx
from controller.qp import DAQPSolver
from fmu.components import BUILTIN
from fmu.components.empc import QP_DATA, QP_INPUTS, EMPCComponent, empc_qp_function
from fmu.components.geometry import PAD_OFFSET
from fmu.components.placement import NAMES as PLACEMENT
from fmu.components.placement import base_positions_sx
from fmu.components.reference import HORIZON

from .laws import POSE_GUARD
from .qp_laws import ABOUT, _reserve_rule, daqp_solver, kkt_ok
from .spec import NativeLaw

#: the fields of each table the EMPC reads (the others: the law's horizon, fixed by the
#: preview's size, and the contact QP's own solver settings)
FIELDS = {"mpc": (*(k for k, _ in QP_PARAMS), "model", "input_weight_about", "backend"),
          "contact": ("mu", "margin", "disturbance_rate", "observer_lag", "command_delay",
                      "mass", "reserve", "f_lower", "f_upper", "pad_size")}
_OWNER = {"mpc": "mpc", "contact": "contact_qp"}
INPUTS = ("x_est", "f_e", "box_pose", "preview", "q_l", "q_r")


def table_variables() -> tuple:
    """``mpc.FIELD`` and ``contact.FIELD`` parameters (module docstring), fixed; backend
    'daqp' its only choice."""
    out = []
    for table, fields in FIELDS.items():
        declared = {v.name: v for v in BUILTIN[_OWNER[table]].variables}
        for f in fields:
            v = dataclasses.replace(declared[f], name=f"{table}.{f}", tunable=False)
            if f == "backend":
                v = dataclasses.replace(v, start="daqp", description="QP solver: 'daqp' (the "
                                        "native FMU has DAQP only)")
            out.append(v)
    return tuple(out)


def _variables() -> tuple:
    """The FMU's variables: the component's own, then its tables' (table_variables)."""
    return EMPCComponent.variables + table_variables()


def _sym(variables, name: str) -> ca.MX:
    """A dense MX column of the named variable's size (a C-safe casadi name)."""
    v = next(v for v in variables if v.name == name)
    return ca.MX.sym(name.replace(".", "_"), v.size)


def qp_select(N: int) -> ca.Function:
    """The component's EMPC QP data (empc_qp_function, reserve rows on) of each (model,
    about) choice, chosen by the index 2 model + about (one branch evaluated)."""
    fs = [empc_qp_function(N, m, a, True) for m in MODELS for a in ABOUT]
    return ca.Function.conditional("empc_qp_choice", fs[:-1], fs[-1])


def _solve(H, g, At, lo, hi):
    """(x, ok) of DAQP on min 1/2 x'Hx + g'x, lo <= At' x <= hi (ok: kkt_ok, on MX)."""
    n, m = At.size1(), At.size2()
    big = DAQPSolver.BIG * ca.DM.ones(n)
    A = At.T
    s = daqp_solver("empc_daqp", n, m)(h=H, g=g, a=A, lba=lo, uba=hi, lbx=-big, ubx=big)
    return s["x"], kkt_ok(H, g, A, lo, hi, -big, big, s["x"], s["lam_x"], s["lam_a"])


def _rows(s: dict) -> dict:
    """The component's fixed inputs of empc_qp_function from the parameters: the MPC's QP
    parameters, the geometry (pad size, bases, pad offset, pitch) and the friction rows' (mu,
    mu_qp, f_lower, f_upper, R with the reserve rule's R and margin)."""
    c = {k: s[f"contact.{k}"] for k in FIELDS["contact"]}
    reserve, margin = _reserve_rule(c)
    base_l, base_r = base_positions_sx(s["base_offset"], s["base_x"], s["base_z"])
    return {"params": ca.vertcat(*(s[f"mpc.{k}"] for k, _ in QP_PARAMS)),
            "geometry": ca.vertcat(c["pad_size"], base_l, base_r, PAD_OFFSET, s["base_pitch"]),
            "friction": ca.vertcat(c["mu"], margin * c["mu"], c["f_lower"], c["f_upper"],
                                   reserve),
            "eps": ca.DM(REGULARIZATION)}


def empc_step(N: int = HORIZON) -> ca.Function:
    """One EMPC period (fmu.components.empc): u_last = -m g before the first step, else the
    last solved f_body; the EMPC QP of the inputs; DAQP; f_body = G f_0 and the desired
    readings W f_0 when solved, else u_last and the last solved readings (state ``last``)."""
    V = _variables()
    params = [*(f"mpc.{k}" for k in FIELDS["mpc"][:-1]), *(f"contact.{k}" for k in
                                                             FIELDS["contact"]), *PLACEMENT]
    s = {n: _sym(V, n) for n in (*INPUTS, *params)}
    u_prev, fresh, last = ca.MX.sym("u_prev", 3), ca.MX.sym("fresh"), ca.MX.sym("last", 12)
    u_last = ca.if_else(fresh, -s["mpc.mass"] * s["mpc.gravity"], u_prev)
    vals = {**s, "u_prev": u_last, **_rows(s)}
    index = 2 * s["mpc.model"] + s["mpc.input_weight_about"]
    q = dict(zip(QP_DATA, qp_select(N)(index, *(vals[k] for k in QP_INPUTS)), strict=True))
    x, solved = _solve(q["H_f"], q["g_f"], q["At"], q["lo"], q["hi"])
    f0 = x[:3 * CONTACTS]
    u0 = ca.mtimes(force_rows(1, CONTACTS), f0)
    nan = ca.if_else(q["bad"], ca.DM.nan(1), 0)  # a refused input: NaN (the FMU refuses it)
    f_body = ca.if_else(solved, u0, u_last) + nan
    w = ca.if_else(solved, ca.mtimes(q["W"], f0), last) + nan
    guards = ca.vertcat(1 - pose_ok_sx(s["box_pose"]), q["bad"])  # in check order
    symbols = {**s, "u_prev": u_prev, "fresh": fresh, "last": last}
    return ca.Function("empc_native_step", list(symbols.values()),
                       [f_body, ca.DM.zeros(1), w, f_body, w[:6], w[6:], solved, 1 - solved,
                        guards], list(symbols),
                       ["u_prev_next", "fresh_next", "last_next", "f_body", "wrench_des_l",
                        "wrench_des_r", "solved", "unsolved", "guards"])


#: the parameter rules the native EMPC checks (the law's dataclasses' and the placement's)
CHECK_MESSAGES = (
    "mpc.ts, mpc.mass, mpc.v_max, mpc.a_max and mpc.coupling_damping must be positive",
    "mpc weight r must be positive and q, p non-negative",
    "contact.mu and contact.mass must be positive",
    "contact.disturbance_rate, contact.observer_lag and contact.command_delay must be >= 0",
    "the native empc needs a positive reserve (contact.reserve > 0, or < 0 with the reserve "
    "rule's contact.disturbance_rate > 0)",
    "contact.margin must be in (0, 1] (0: the rule's)",
    "needs 0 <= contact.f_lower < contact.f_upper",
    "base_offset must be positive")


def _check() -> ca.Function:
    """MPCParams' and ContactQPParams' rules as the EMPC's parameters take them, a positive
    reserve (module docstring) and the placement's positive base_offset (one scalar output
    per message of :data:`CHECK_MESSAGES`)."""
    V = _variables()
    names = [*(f"mpc.{k}" for k in ("ts", "mass", "v_max", "a_max", "coupling_damping", "q",
                                     "r", "p")),
             *(f"contact.{k}" for k in FIELDS["contact"][:-1]), "base_offset"]
    s = {n: _sym(V, n) for n in names}
    c = {k: s[f"contact.{k}"] for k in FIELDS["contact"][:-1]}
    reserve, margin = _reserve_rule(c)
    pos = ca.vertcat(*(s[f"mpc.{k}"] for k in ("ts", "mass", "v_max", "a_max",
                                               "coupling_damping")))
    rules = [ca.mmin(pos) > 0,
             ca.logic_and(ca.mmin(s["mpc.r"]) > 0, ca.mmin(ca.vertcat(s["mpc.q"],
                                                                       s["mpc.p"])) >= 0),
             ca.logic_and(c["mu"] > 0, c["mass"] > 0),
             ca.mmin(ca.vertcat(c["disturbance_rate"], c["observer_lag"],
                                c["command_delay"])) >= 0,
             reserve > 0, ca.logic_and(margin > 0, margin <= 1),
             ca.logic_and(c["f_lower"] >= 0, c["f_lower"] < c["f_upper"]),
             s["base_offset"] > 0]
    return ca.Function("empc_native_check", list(s.values()), rules, names,
                       [f"rule_{i}" for i in range(len(rules))])


def empc_law() -> NativeLaw:
    """The NativeLaw of the EMPC component (kind ``empc``; period: its parameter mpc.ts)."""
    f = empc_step()
    roles = {n: ("parameter", n) for n in f.name_in()}
    roles.update({n: ("input", n) for n in INPUTS})
    roles.update({n: ("state", n) for n in ("u_prev", "fresh", "last")})
    variables = _variables()
    start = next(v for v in variables if v.name == "f_body").start
    return NativeLaw(
        name="empc", step=f, roles=roles,
        outputs={"u_prev_next": ("state", "u_prev"), "fresh_next": ("state", "fresh"),
                 "last_next": ("state", "last"),
                 **{n: ("output", n) for n in ("f_body", "wrench_des_l", "wrench_des_r",
                                               "solved", "unsolved")},
                 "guards": ("guard", "guards")},
        guards=(POSE_GUARD, ("non-finite value in x_est, f_e, preview, q_l or q_r", "")),
        period="mpc.ts",
        initial_state={"u_prev": tuple(start), "fresh": (1.0,), "last": (0.0,) * 12},
        variables=variables,
        choices={"mpc.model": MODELS, "mpc.input_weight_about": ABOUT, "mpc.backend": ("daqp",)},
        description="EMPC: the MPC over the contact forces of every stage (240 variables, "
                    "780 rows), DAQP in generated C",
        check=_check(), check_messages=CHECK_MESSAGES)
