"""Native laws of the MPC and the contact-force QP: QP data -> casadi's DAQP conic -> read-out.

Each step Function composes the casadi Function the in-process component evaluates for its
QP data (fmu.components.mpc.measured_qp_function, fmu.components.geometry.grasp_function)
with casadi's ``conic`` of the ``daqp`` plugin (its generated C calls the static DAQP library
that ships with casadi; it sets its workspace up, and frees it, at every call) and the
component's read-out, so the FMU and the component cannot drift apart.

Success. casadi's call does not return DAQP's exit flag, so a solve counts as solved when
its answer x with the multipliers (lam_x, lam_a) meets the KKT conditions (:func:`kkt_ok`):
every row and bound within tolerance, H x + g + lam_x + A' lam_a = 0 to rounding, and each
multiplier on the side of its active bound (casadi's sign: lam > 0 at an upper bound, lam < 0
at a lower). A step that is not solved keeps the last solved outputs (the law's state) and
sets ``unsolved``, as the components do; a non-unit quaternion or a non-finite input is
refused by the law's guards with the component's message (NativeLaw.guards; the outputs
would be NaN too).

What differs from the components (the parameters that select it have one choice): the
backend is DAQP only (``backend`` = 'daqp'); the contact QP has no ProxQP fallback (DAQP
solves every recorded step), and needs a positive friction reserve (its row count is fixed
at 9 a contact) and no moment rows (the component refuses those too). Before its first step
an FMU's outputs are the declared starts, the component's initial outputs at the default
mass: with another ``mass`` the MPC component starts f_body at -m g, the FMU at the start
(its first step takes -m g as u_prev, as the component does).
"""

from __future__ import annotations

import functools

import casadi as ca
import numpy as np

from controller.finite import squares_finite_sx
from controller.mpc import MODELS, QP_OUTPUTS, QP_PARAMS
from controller.observer import ramp_lag
from controller.pose_checks import pose_ok_sx
from controller.qp import KKT_TOL, DAQPSolver
from fmu.components.contact_qp import ContactQPComponent
from fmu.components.geometry import PAD_OFFSET, STACKED, grasp_function
from fmu.components.mpc import MPCComponent, measured_qp_function
from fmu.components.placement import NAMES as PLACEMENT
from fmu.components.placement import base_positions_sx
from fmu.components.reference import HORIZON

from .laws import POSE_GUARD
from .spec import NativeLaw

#: DAQP's options, as controller.qp.DAQPSolver sets them
DAQP_OPTS = {"error_on_fail": False,
             "daqp": {"primal_tol": 1e-10, "dual_tol": 1e-10, "eps_prox": 0.0}}
ABOUT = ("reference", "zero")


def daqp_solver(name: str, n: int, m: int) -> ca.Function:
    """casadi's conic (daqp plugin) for dense QPs of n variables and m rows."""
    return ca.conic(name, "daqp", {"h": ca.Sparsity.dense(n, n), "a": ca.Sparsity.dense(m, n)},
                    DAQP_OPTS)


def _scale(v):
    return 1 + ca.fabs(v)


def kkt_ok(H, g, A, lba, uba, lbx, ubx, x, lam_x, lam_a, tol: tuple = KKT_TOL):
    """1 when x, lam (finite) solve the QP min 1/2 x'Hx + g'x, lba <= A x <= uba, lbx <= x <= ubx,
    as controller.qp.kkt_ok decides it for the in-process laws (same tolerances), with
    (tp, td) = tol: violation <= tp (1 + |.|), lam+ (upper slack) + lam- (lower slack)
    <= tp (1 + |lam|)(1 + |.|) per row, |H x + g + lam_x + A' lam_a| <= td (1 + |g| + |Hx|)."""
    tp, td = tol
    r = ca.mtimes(A, x)
    vals, lam = ca.vertcat(x, r), ca.vertcat(lam_x, lam_a)
    lo, hi = ca.vertcat(lbx, lba), ca.vertcat(ubx, uba)
    viol = ca.fmax(lo - vals, vals - hi) - tp * _scale(vals)
    Hx = ca.mtimes(H, x)
    stat = ca.fabs(Hx + g + lam_x + ca.mtimes(A.T, lam_a))
    stat = stat - td * (1 + ca.mmax(ca.fabs(g)) + ca.mmax(ca.fabs(Hx)))
    comp = ca.fmax(lam, 0) * (hi - vals) + ca.fmax(-lam, 0) * (vals - lo)
    comp = comp - tp * _scale(lam) * _scale(vals)
    return ca.logic_and(squares_finite_sx(ca.vertcat(x, lam)),
                        ca.mmax(ca.vertcat(viol, stat, comp)) <= 0)


@functools.lru_cache(maxsize=8)
def kkt_function(n: int, m: int) -> ca.Function:
    """:func:`kkt_ok` for dense QPs of n variables and m rows as one SX Function (straight
    C code: as MX operations it took ~15 us of the contact QP's step)."""
    H, A = ca.SX.sym("H", n, n), ca.SX.sym("A", m, n)
    vn = [ca.SX.sym(k, n) for k in ("g", "lbx", "ubx", "x", "lam_x")]
    vm = [ca.SX.sym(k, m) for k in ("lba", "uba", "lam_a")]
    g, lbx, ubx, x, lam_x = vn
    lba, uba, lam_a = vm
    ins = [H, g, A, lba, uba, lbx, ubx, x, lam_x, lam_a]
    return ca.Function(f"kkt_{n}_{m}", ins,
                       [kkt_ok(H, g, A, lba, uba, lbx, ubx, x, lam_x, lam_a)])


def _solve(solver, H, g, A, lba, uba, lbx, ubx):
    """(x, ok) of one solve (:func:`kkt_ok` on its answer)."""
    s = solver(h=H, g=g, a=A, lba=lba, uba=uba, lbx=lbx, ubx=ubx)
    check = kkt_function(A.size2(), A.size1())
    return s["x"], check(ca.densify(H), g, A, lba, uba, lbx, ubx, s["x"], s["lam_x"],
                         s["lam_a"])


def _sym(variables, name: str) -> ca.MX:
    v = next(v for v in variables if v.name == name)
    return ca.MX.sym(name, v.size)


def _nan_if(bad, x):
    """x, or NaN where ``bad`` (the FMU then refuses the step)."""
    return ca.if_else(bad, ca.DM.nan(x.numel()), x)


def switch(name: str, cond, args: list, when_true, when_false):
    """when_true(*args) if cond else when_false(*args), one vector each, only the branch
    taken evaluated (MX if_else with short_circuit would re-evaluate, inside its branches,
    everything the branches depend on from the step's inputs)."""
    syms = [ca.MX.sym(f"{name}_{i}", a.sparsity()) for i, a in enumerate(args)]
    f_true = ca.Function(f"{name}_true", syms, [when_true(*syms)])
    f_false = ca.Function(f"{name}_false", syms, [when_false(*syms)])
    return ca.Function.if_else(name, f_true, f_false)(cond, *args)


def mpc_qp_select(N: int) -> ca.Function:
    """The component's measured QP (measured_qp_function) of each (model, about) choice,
    chosen by the index 2 model + about (one branch evaluated)."""
    fs = [measured_qp_function(N, m, a) for m in MODELS for a in ABOUT]
    return ca.Function.conditional("mpc_qp_choice", fs[:-1], fs[-1])


def mpc_step(N: int = HORIZON) -> ca.Function:
    """One MPC period (fmu.components.mpc): u_last = -m g before the first step, else the
    last solved f_body; the condensed QP; U = -H^-1 g when that is feasible (free_ok), else
    DAQP; f_body = u_0 when solved, else u_last."""
    V = MPCComponent.variables
    ins = {n: _sym(V, n) for n in ("x_est", "f_e", "box_pose", "preview", "use_estimate",
                                    "model", "input_weight_about", *(k for k, _ in QP_PARAMS))}
    u_prev, fresh = ca.MX.sym("u_prev", 3), ca.MX.sym("fresh")
    params = ca.vertcat(*(ins[k] for k, _ in QP_PARAMS))
    u_last = ca.if_else(fresh, -ins["mass"] * ins["gravity"], u_prev)
    fe = ca.if_else(ins["use_estimate"], ins["f_e"], ca.DM.zeros(3))
    index = 2 * ins["model"] + ins["input_weight_about"]
    qp = dict(zip([*QP_OUTPUTS, "bad"], mpc_qp_select(N)(
        index, ins["x_est"], fe, ins["box_pose"], ins["preview"], u_last, params), strict=True))
    solver = daqp_solver("mpc_daqp", 3 * N, 3 * N)
    r = switch("mpc_solve", qp["free_ok"],
               [qp[k] for k in ("x_free", "H", "g", "C", "l", "u", "lb", "ub")],
               lambda x_free, *_: ca.vertcat(x_free, 1),
               lambda _, *data: ca.vertcat(*_solve(solver, *data)))
    U, solved = r[:3 * N], r[3 * N]  # DAQP (and its check) only when -H^-1 g is infeasible
    f_body = _nan_if(qp["bad"], ca.if_else(solved, U[:3], u_last))
    symbols = {**ins, "u_prev": u_prev, "fresh": fresh}
    names = list(symbols)
    guards = ca.vertcat(1 - pose_ok_sx(ins["box_pose"]), qp["bad"])  # in check order
    return ca.Function("mpc_native_step", list(symbols.values()),
                       [f_body, ca.DM.zeros(1), f_body, solved, 1 - solved, guards],
                       names, ["u_prev_next", "fresh_next", "f_body", "solved", "unsolved",
                               "guards"])


def _mpc_check() -> ca.Function:
    """MPCParams' rules: ts, mass, v_max, a_max, B_t positive; r positive; q, p >= 0."""
    V = MPCComponent.variables
    s = {n: _sym(V, n) for n in ("ts", "mass", "v_max", "a_max", "coupling_damping", "q", "r",
                                  "p")}
    pos = [s[n] > 0 for n in ("ts", "mass", "v_max", "a_max", "coupling_damping")]
    rules = [*pos, ca.mmin(s["r"]) > 0, ca.mmin(ca.vertcat(s["q"], s["p"])) >= 0]
    return ca.Function("mpc_native_check", list(s.values()), rules, list(s), [
        f"{n}_ok" for n in ("ts", "mass", "v_max", "a_max", "coupling_damping", "r", "qp")])


def mpc_law() -> NativeLaw:
    """The NativeLaw of the MPC component (kind ``mpc``; period: its parameter ts)."""
    f = mpc_step()
    variables = _with_backend(MPCComponent.variables)
    roles = {n: ("parameter", n) for n in f.name_in()}
    roles.update({n: ("input", n) for n in ("x_est", "f_e", "box_pose", "preview")})
    roles.update({"u_prev": ("state", "u_prev"), "fresh": ("state", "fresh")})
    start = next(v for v in variables if v.name == "f_body").start
    return NativeLaw(
        name="mpc", step=f, roles=roles,
        outputs={"u_prev_next": ("state", "u_prev"), "fresh_next": ("state", "fresh"),
                 "f_body": ("output", "f_body"), "solved": ("output", "solved"),
                 "unsolved": ("output", "unsolved"), "guards": ("guard", "guards")},
        guards=(POSE_GUARD, ("non-finite value in x_est, f_e or preview", "")),
        period="ts", initial_state={"u_prev": tuple(start), "fresh": (1.0,)},
        variables=variables,
        choices={"model": MODELS, "input_weight_about": ABOUT, "backend": ("daqp",)},
        description="MPC of the box's translation (eq. 11-17), DAQP in generated C",
        check=_mpc_check(),
        check_messages=tuple(f"mpc {n} must be positive" for n in (
            "ts", "mass", "v_max", "a_max", "coupling_damping", "weight r"))
        + ("mpc weights q and p must be non-negative",),
        check_shows=("ts", "mass", "v_max", "a_max", "coupling_damping", "r", ""))


def _reserve_rule(s: dict) -> tuple:
    """ContactQPParams' derived values: lag = observer_lag or the NESO's ramp lag; R = r
    (lag + delay) when reserve < 0; margin = m g / (m g + r (lag + delay)) when it is 0."""
    lag = ca.if_else(s["observer_lag"] == 0, ramp_lag(), s["observer_lag"])
    need = s["disturbance_rate"] * (lag + s["command_delay"])
    load = s["mass"] * 9.81
    reserve = ca.if_else(s["reserve"] < 0, need, s["reserve"])
    margin = ca.if_else(s["margin"] == 0, load / (load + need), s["margin"])
    return reserve, margin


RULE_NAMES = ("mu", "disturbance_rate", "observer_lag", "command_delay", "mass", "reserve",
              "margin", "f_lower", "f_upper", "moment_rows")


def _contact_check() -> ca.Function:
    """ContactQPParams' rules (mu, mass > 0; rates, lag, delay >= 0; margin in (0, 1];
    0 <= f_lower < f_upper), a positive reserve and no moment rows (module docstring)."""
    s = {n: _sym(ContactQPComponent.variables, n) for n in (*RULE_NAMES, "base_offset")}
    reserve, margin = _reserve_rule(s)
    rules = [s["mu"] > 0, s["disturbance_rate"] >= 0, s["observer_lag"] >= 0,
             s["command_delay"] >= 0, s["mass"] > 0, reserve > 0,
             ca.logic_and(margin > 0, margin <= 1),
             ca.logic_and(s["f_lower"] >= 0, s["f_lower"] < s["f_upper"]),
             s["moment_rows"] == 0, s["base_offset"] > 0]
    return ca.Function("contact_qp_native_check", list(s.values()), rules, list(s),
                       [f"rule_{i}" for i in range(len(rules))])


#: the rules' messages (the component's words: each starts with the kind, which the FMU then
#: does not repeat) and the parameter each shows (fmu.native.spec)
CONTACT_MESSAGES = (
    "contact_qp mu must be positive", "contact_qp disturbance_rate must be >= 0",
    "contact_qp observer_lag must be >= 0", "contact_qp command_delay must be >= 0",
    "contact_qp mass must be positive",
    "contact_qp: the native FMU needs a positive reserve (reserve > 0, or < 0 with the "
    "reserve rule's disturbance_rate > 0)", "contact_qp margin must be in (0, 1] (0: the rule's)",
    "contact_qp needs 0 <= f_lower < f_upper",
    "contact_qp: moment_rows needs a 6-value demand; this component's f_body has 3",
    "contact_qp base_offset must be positive")
CONTACT_SHOWS = ("mu", "disturbance_rate", "observer_lag", "command_delay", "mass", "reserve",
                 "margin", "", "", "base_offset")


def _phases(g: dict, d, eps, tol):
    """Phase 1, min ||f||^2 with G f = d and eq. 18 (exact when solved and ||G f - d|| <=
    tol); else phase 2, min ||G f - d||^2 + eps ||f||^2 with eq. 18 (controller.contact_qp):
    (forces, solved, saturated)."""
    n = g["G"].size2()
    big = DAQPSolver.BIG * ca.DM.ones(n)
    x1, ok1 = _solve(daqp_solver("contact_daqp_exact", n, g["A1t"].size2()), 2 * ca.DM.eye(n),
                     ca.DM.zeros(n), g["A1t"].T, g["lo1"], g["hi1"], -big, big)
    exact = ca.logic_and(ok1, ca.norm_2(ca.mtimes(g["G"], x1) - d) <= tol)
    solver = daqp_solver("contact_daqp_ls", n, g["A2t"].size2())

    def least_squares(x1, G, d, eps, A2t, lo2, hi2):
        H2 = 2 * (ca.mtimes(G.T, G) + eps * ca.DM.eye(n))
        x2, ok2 = _solve(solver, H2, -2 * ca.mtimes(G.T, d), A2t.T, lo2, hi2, -big, big)
        return ca.vertcat(x2, ok2, ok2)

    r = switch("contact_phase", exact, [x1, g["G"], d, eps, g["A2t"], g["lo2"], g["hi2"]],
               lambda x1, *_: ca.vertcat(x1, 1, 0), least_squares)
    return r[:n], r[n], r[n + 1]


def contact_step() -> ca.Function:
    """One contact-QP evaluation (fmu.components.contact_qp): the grasp rows and read-out W
    (grasp_function), the two phases, and the desired readings W f when solved, else the
    last solved ones (the state ``last``, 12)."""
    V = ContactQPComponent.variables
    names = ("f_body", "box_pose", "q_l", "q_r", "pad_size", *RULE_NAMES[:-1], "mu",
             "ls_regularization", "tolerance", *PLACEMENT)
    s = {n: _sym(V, n) for n in dict.fromkeys(names)}
    last = ca.MX.sym("last", 12)
    reserve, margin = _reserve_rule(s)
    base_l, base_r = base_positions_sx(s["base_offset"], s["base_x"], s["base_z"])
    geo = ca.vertcat(s["pad_size"], base_l, base_r, PAD_OFFSET, s["base_pitch"])
    friction = ca.vertcat(s["mu"], margin * s["mu"], s["f_lower"], s["f_upper"], reserve)
    out = grasp_function(True, False)(s["f_body"], s["box_pose"], s["q_l"], s["q_r"], geo,
                                      friction)
    g = dict(zip(["G", "C", "lo", "hi", "W", "bad", *STACKED], out, strict=True))
    forces, solved, saturated = _phases(g, s["f_body"], s["ls_regularization"], s["tolerance"])
    w = _nan_if(g["bad"], ca.if_else(solved, ca.mtimes(g["W"], forces), last))
    guards = ca.vertcat(1 - pose_ok_sx(s["box_pose"]), g["bad"])  # in check order
    s["last"] = last
    return ca.Function("contact_qp_native_step", list(s.values()),
                       [w, w[:6], w[6:], saturated, 1 - solved, guards], list(s),
                       ["last_next", "wrench_des_l", "wrench_des_r", "saturated", "unsolved",
                        "guards"])


def _with_backend(variables) -> tuple:
    """``variables`` with ``backend`` restricted to the one choice the native FMU has."""
    out = []
    for v in variables:
        if v.name == "backend":
            v = type(v)(v.name, v.causality, v.size, v.unit,
                        "QP solver: 'daqp' (the native FMU has DAQP only)", start="daqp",
                        type="string")
        out.append(v)
    return tuple(out)


def contact_qp_law() -> NativeLaw:
    """The NativeLaw of the contact-QP component (kind ``contact_qp``; no period: any step
    is one evaluation of its inputs)."""
    f = contact_step()
    roles = {n: ("parameter", n) for n in f.name_in()}
    roles.update({n: ("input", n) for n in ("f_body", "box_pose", "q_l", "q_r")})
    roles["last"] = ("state", "last")
    return NativeLaw(
        name="contact_qp", step=f, roles=roles,
        outputs={"last_next": ("state", "last"), "wrench_des_l": ("output", "wrench_des_l"),
                 "wrench_des_r": ("output", "wrench_des_r"),
                 "saturated": ("output", "saturated"), "unsolved": ("output", "unsolved"),
                 "guards": ("guard", "guards")},
        guards=(POSE_GUARD, ("non-finite value in f_body, q_l or q_r", "")),
        period=None, initial_state={"last": (0.0,) * 12},
        variables=_with_backend(ContactQPComponent.variables),
        choices={"backend": ("daqp",)},
        description="contact forces in the friction cones (eq. 18-21), DAQP in generated C",
        check=_contact_check(), check_messages=CONTACT_MESSAGES, check_shows=CONTACT_SHOWS,
        default_step=ContactQPComponent.default_period)


def start_values(law: NativeLaw) -> dict[str, np.ndarray]:
    """The declared start of each real variable of ``law``."""
    return {v.name: v.start_value() for v in law.variables if v.type == "real"}
