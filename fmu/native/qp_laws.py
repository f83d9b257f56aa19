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
sets ``unsolved``, as the components do; a non-unit quaternion or (for the MPC) a non-finite
input makes the outputs NaN, so the FMU refuses the step (the component raises ValueError).

What differs from the components (the parameters that select it have one choice): the
backend is DAQP only (``backend`` = 'daqp'); the contact QP has no ProxQP fallback (DAQP
solves every recorded step), and needs a positive friction reserve (its row count is fixed
at 9 a contact) and no moment rows (the component refuses those too).
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from controller.mpc import MODELS, QP_OUTPUTS, QP_PARAMS
from fmu.components.mpc import MPCComponent, measured_qp_function
from fmu.components.reference import HORIZON

from .spec import NativeLaw

#: DAQP's options, as controller.qp.DAQPSolver sets them
DAQP_OPTS = {"error_on_fail": False,
             "daqp": {"primal_tol": 1e-10, "dual_tol": 1e-10, "eps_prox": 0.0}}
#: relative tolerance of the KKT check (:func:`kkt_ok`)
KKT_TOL = 1e-9
ABOUT = ("reference", "zero")


def daqp_solver(name: str, n: int, m: int) -> ca.Function:
    """casadi's conic (daqp plugin) for dense QPs of n variables and m rows."""
    return ca.conic(name, "daqp", {"h": ca.Sparsity.dense(n, n), "a": ca.Sparsity.dense(m, n)},
                    DAQP_OPTS)


def _scale(v):
    return 1 + ca.fabs(v)


def kkt_ok(H, g, A, lba, uba, lbx, ubx, x, lam_x, lam_a, tol: float = KKT_TOL):
    """1 when x, lam solve the QP min 1/2 x'Hx + g'x, lba <= A x <= uba, lbx <= x <= ubx:
    violation <= tol (1 + |.|), |H x + g + lam_x + A' lam_a| <= tol (1 + |g| + |H x|) and
    lam+ (upper slack) + lam- (lower slack) <= tol (1 + |lam|)(1 + |row|) per row."""
    r = ca.mtimes(A, x)
    vals, lam = ca.vertcat(x, r), ca.vertcat(lam_x, lam_a)
    lo, hi = ca.vertcat(lbx, lba), ca.vertcat(ubx, uba)
    viol = ca.fmax(lo - vals, vals - hi) - tol * _scale(vals)
    Hx = ca.mtimes(H, x)
    stat = ca.fabs(Hx + g + lam_x + ca.mtimes(A.T, lam_a))
    stat = stat - tol * (1 + ca.mmax(ca.fabs(g)) + ca.mmax(ca.fabs(Hx)))
    comp = ca.fmax(lam, 0) * (hi - vals) + ca.fmax(-lam, 0) * (vals - lo)
    comp = comp - tol * _scale(lam) * _scale(vals)
    return ca.mmax(ca.vertcat(viol, stat, comp)) <= 0


def _solve(solver, H, g, A, lba, uba, lbx, ubx):
    """(x, ok) of one solve (:func:`kkt_ok` on its answer)."""
    s = solver(h=H, g=g, a=A, lba=lba, uba=uba, lbx=lbx, ubx=ubx)
    return s["x"], kkt_ok(H, g, A, lba, uba, lbx, ubx, s["x"], s["lam_x"], s["lam_a"])


def _sym(variables, name: str) -> ca.MX:
    v = next(v for v in variables if v.name == name)
    return ca.MX.sym(name, v.size)


def _nan_if(bad, x):
    """x, or NaN where ``bad`` (the FMU then refuses the step)."""
    return ca.if_else(bad, ca.DM.nan(x.numel()), x)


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
    x, ok = _solve(daqp_solver("mpc_daqp", 3 * N, 3 * N), qp["H"], qp["g"], qp["C"], qp["l"],
                   qp["u"], qp["lb"], qp["ub"])
    free = qp["free_ok"]
    U = ca.if_else(free, qp["x_free"], x, True)
    solved = ca.logic_or(free, ok)
    f_body = _nan_if(qp["bad"], ca.if_else(solved, U[:3], u_last))
    symbols = {**ins, "u_prev": u_prev, "fresh": fresh}
    names = list(symbols)
    return ca.Function("mpc_native_step", list(symbols.values()),
                       [f_body, ca.DM.zeros(1), f_body, solved, 1 - solved],
                       names, ["u_prev_next", "fresh_next", "f_body", "solved", "unsolved"])


def _mpc_variables():
    """MPCComponent.variables; ``backend`` with the one choice the native FMU implements."""
    out = []
    for v in MPCComponent.variables:
        if v.name == "backend":
            v = type(v)(v.name, v.causality, v.size, v.unit,
                        "QP solver: 'daqp' (the native FMU has DAQP only)", start="daqp",
                        type="string")
        out.append(v)
    return tuple(out)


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
    variables = _mpc_variables()
    roles = {n: ("parameter", n) for n in f.name_in()}
    roles.update({n: ("input", n) for n in ("x_est", "f_e", "box_pose", "preview")})
    roles.update({"u_prev": ("state", "u_prev"), "fresh": ("state", "fresh")})
    start = next(v for v in variables if v.name == "f_body").start
    return NativeLaw(
        name="mpc", step=f, roles=roles,
        outputs={"u_prev_next": ("state", "u_prev"), "fresh_next": ("state", "fresh"),
                 "f_body": ("output", "f_body"), "solved": ("output", "solved"),
                 "unsolved": ("output", "unsolved")},
        period="ts", initial_state={"u_prev": tuple(start), "fresh": (1.0,)},
        variables=variables,
        choices={"model": MODELS, "input_weight_about": ABOUT, "backend": ("daqp",)},
        description="MPC of the box's translation (eq. 11-17), DAQP in generated C",
        check=_mpc_check(),
        check_messages=tuple(f"mpc {n} must be positive" for n in (
            "ts", "mass", "v_max", "a_max", "coupling_damping", "weight r"))
        + ("mpc weights q and p must be non-negative",))


def start_values(law: NativeLaw) -> dict[str, np.ndarray]:
    """The declared start of each real variable of ``law``."""
    return {v.name: v.start_value() for v in law.variables if v.type == "real"}
