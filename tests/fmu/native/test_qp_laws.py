"""Native FMUs of the MPC and the contact QP (fmu.native.qp_laws), FMI 2 and 3: on experiment
A's recorded inputs (and with the MPC's constraints binding, the contact QP's demand out of
reach) a C host without Python publishes what the in-process components (DAQP backend)
publish, to 1e-6 N with the same flags; fmpy validates them, simulates them on their start
values, restores their states; the binaries need no Python; a law without a period takes any
step as one evaluation; the parameter rules and a bad pose are refused with Error."""

import subprocess
import zipfile

import fmpy
import numpy as np
import pytest
from fmpy.fmi1 import FMICallException
from fmpy.validation import validate_fmu

from fixtures.c_host import run_host
from fixtures.fmi_host import Host
from fixtures.recorded import cases, component, replay, stacked
from fmu.components.contact_qp import ContactQPComponent
from fmu.native import build_native_fmu
from fmu.native.qp_laws import contact_qp_law, mpc_law
from fmu.native.spec import DEFAULT_STEP

ERROR = 3
OUTS = {"mpc": ("f_body", "solved", "unsolved"),
        "contact_qp": ("wrench_des_l", "wrench_des_r", "saturated", "unsolved")}


@pytest.fixture(scope="module")
def qp_laws():
    return {"mpc": mpc_law(), "contact_qp": contact_qp_law()}


@pytest.fixture(scope="module")
def qp_fmus(tmp_path_factory, qp_laws):
    """{(kind, FMI version): path of the built FMU}."""
    root = tmp_path_factory.mktemp("native_qp")
    return {(k, v): build_native_fmu(law, v, root / f"fmi{v}")
            for k, law in qp_laws.items() for v in (2, 3)}


def expected(kind: str, inputs) -> np.ndarray:
    """The component's outputs (DAQP backend) per step, as the FMU's output scalars."""
    outs = replay(component(kind), inputs)
    return np.hstack([stacked(outs, n).reshape(len(outs), -1) for n in OUTS[kind]])


def _constrained_mpc_steps(inputs) -> int:
    c, n = component("mpc"), 0
    for i, x in enumerate(inputs):
        c.set_inputs(x)
        n += c.condensed()["free_ok"][0] == 0.0
        c.do_step(0.1 * i, 0.1)
    return n


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("kind", ["mpc", "contact_qp"])
def test_c_host_publishes_what_the_component_does(qp_fmus, qp_laws, c_host, tmp_path, kind,
                                                  version):
    flags = 2  # solved/unsolved, saturated/unsolved
    for case, inputs in cases(kind).items():
        rep = run_host(c_host[version], qp_fmus[kind, version], qp_laws[kind],
                       tmp_path / case, inputs, 0.1, -1.0)
        got, want = np.array(rep["y"]), expected(kind, inputs)
        # seen: 0 / 1.3e-13 N (MPC), 1.1e-9 N (contact, recorded), 8.5e-7 N (saturated: the
        # DAQP casadi 3.8.2 bundles leaves phase 2's rows violated by up to 3e-8 N where
        # daqp 0.11 in Python meets them to 1e-15, on a Hessian of condition 8e6)
        np.testing.assert_allclose(got[:, :-flags], want[:, :-flags], rtol=0, atol=1e-6)
        np.testing.assert_array_equal(got[:, -flags:], want[:, -flags:])
        assert rep["state"] == "same" and rep["serialized"].startswith("same")
        assert np.all(got[:, -1] == 0)  # every step solved
    if kind == "mpc":
        assert _constrained_mpc_steps(cases("mpc")["binding"]) > 0  # DAQP did run
    else:
        assert np.all(got[:, -2] == 1)  # the out-of-reach demands are saturated


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("kind", ["mpc", "contact_qp"])
def test_fmpy_validates_and_simulates_the_start_values(qp_fmus, kind, version):
    path = str(qp_fmus[kind, version])
    assert validate_fmu(path) == []
    r = fmpy.simulate_fmu(path, stop_time=0.5, output_interval=0.1)
    assert r["time"][-1] == pytest.approx(0.5)
    if kind == "mpc":  # at rest on the reference: the hold force, solved
        assert np.allclose([r[f"f_body[{i}]"][-1] for i in (1, 2, 3)], [0, 0, 0.28 * 9.81],
                           atol=0.5)
        assert r["solved"][-1] == 1
    else:  # the start demand (the box's weight) met by the holding grasp
        assert r["unsolved"][-1] == 0 and r["saturated"][-1] == 0
        assert abs(r["wrench_des_l[1]"][-1]) + abs(r["wrench_des_r[1]"][-1]) > 0


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("kind", ["mpc", "contact_qp"])
def test_binary_needs_no_python(qp_fmus, kind, version, tmp_path):
    with zipfile.ZipFile(qp_fmus[kind, version]) as z:
        z.extractall(tmp_path)
    so = next(tmp_path.glob("binaries/*/*.so"))
    ldd = subprocess.run(["ldd", str(so)], capture_output=True, text=True, check=True).stdout
    assert "python" not in ldd.lower() and "casadi" not in ldd.lower()
    undefined = subprocess.run(["nm", "-D", "--undefined-only", str(so)], capture_output=True,
                               text=True, check=True).stdout
    assert "Py" not in undefined and "casadi" not in undefined


def _steps(host, kind, inputs, h):
    """One step of h per input; the outputs after each."""
    law_outs = [n for n in host.vr if n.split("[")[0] in OUTS[kind]]
    out = []
    for i, x in enumerate(inputs):
        host.set({f"{n}[{j + 1}]": v for n, val in x.items() for j, v in enumerate(val)})
        host.step(h * i, h)
        out.append(host.get(law_outs))
    return np.array(out)


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("kind", ["mpc", "contact_qp"])
def test_fmpy_state_round_trip_repeats_the_steps(qp_fmus, kind, version):
    inputs = cases(kind)["recorded"]
    host = Host(qp_fmus[kind, version])
    host.initialize()
    _steps(host, kind, inputs[:40], 0.1)
    state = host.get_state()
    data = host.serialize(state)
    first = _steps(host, kind, inputs[40:60], 0.1)
    host.set_state(state)
    again = _steps(host, kind, inputs[40:60], 0.1)
    host.set_state(host.deserialize(data))
    third = _steps(host, kind, inputs[40:60], 0.1)
    assert np.array_equal(first, again) and np.array_equal(first, third)
    host.free()


@pytest.mark.parametrize("version", [2, 3])
def test_a_law_without_a_period_takes_any_step_as_one_evaluation(qp_fmus, qp_laws, version):
    """contact_qp has period=None: steps of 0.1 s, 0.037 s and 2.5 s give the same outputs,
    and the description's step size is the component's period (issue 26: it was the 1 ms
    default of a law without a period, where the Python FMU's is 100 ms)."""
    law = qp_laws["contact_qp"]
    assert law.period is None and law.period_value() == DEFAULT_STEP
    inputs = cases("contact_qp")["recorded"][::20]
    runs = []
    for h in (0.1, 0.037, 2.5):
        host = Host(qp_fmus["contact_qp", version])
        host.initialize()
        runs.append(_steps(host, "contact_qp", inputs, h))
        host.free()
    assert np.array_equal(runs[0], runs[1]) and np.array_equal(runs[0], runs[2])
    md = fmpy.read_model_description(str(qp_fmus["contact_qp", version]))
    assert float(md.defaultExperiment.stepSize) == ContactQPComponent.default_period == 0.1


def _refused_init(path, says, **params):
    host = Host(path)
    host.enter_initialization()
    host.set(params)
    host.log.clear()
    with pytest.raises(FMICallException) as e:
        host.fmu.exitInitializationMode()
    assert e.value.status == ERROR and says in host.messages(), host.log


@pytest.mark.parametrize("version", [2, 3])
def test_parameter_rules_are_refused_with_their_message(qp_fmus, version):
    _refused_init(qp_fmus["contact_qp", version], "needs a positive reserve", reserve=0.0)
    _refused_init(qp_fmus["contact_qp", version], "0 <= f_lower < f_upper", f_lower=20.0)
    _refused_init(qp_fmus["mpc", version], "mpc mass must be positive", mass=0.0)


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("kind", ["mpc", "contact_qp"])
def test_a_pose_that_is_no_unit_quaternion_is_an_error(qp_fmus, kind, version):
    """The component raises ValueError; the FMU refuses the step (its outputs would be NaN)
    and keeps its outputs."""
    host = Host(qp_fmus[kind, version])
    host.initialize()
    x = cases(kind)["recorded"][0]
    before = _steps(host, kind, [x], 0.1)
    host.set({f"box_pose[{i + 1}]": v for i, v in enumerate([0.3, 0, 0.3, 1.1, 0, 0, 0])})
    host.log.clear()
    with pytest.raises(FMICallException) as e:
        host.step(0.1, 0.1)
    assert e.value.status == ERROR
    assert (f"{kind}: input box_pose must be a position and a unit quaternion (w, x, y, z), "
            "got [0.3, 0, 0.3, 1.1, 0, 0, 0]") in host.messages()
    names = [n for n in host.vr if n.split("[")[0] in OUTS[kind]]
    assert np.array_equal(host.get(names), before[0])


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("kind", ["mpc", "contact_qp"])
@pytest.mark.parametrize("where", ["input", "pose"])
def test_an_input_too_large_to_square_is_refused_as_the_component_refuses_it(qp_fmus, kind,
                                                                             version, where):
    """A value whose square overflows (in another input, or in the pose's position, which
    check_pose passes as finite) counts as non-finite for the component's compiled check and
    for the FMU's guards alike; both say the same, the FMU shows no values."""
    name, says = (("x_est[1]", "non-finite value in x_est, f_e or preview") if kind == "mpc"
                  else ("f_body[1]", "non-finite value in f_body, q_l or q_r"))
    if where == "pose":
        name = "box_pose[1]"
    comp = component(kind)
    x = {k: np.array(v, float) for k, v in cases(kind)["recorded"][0].items()}
    x[name.split("[")[0]][0] = 1e200
    comp.set_inputs(x)
    with pytest.raises(ValueError, match=f"{kind}: {says}"):
        comp.do_step(0.0, 0.1)
    host = Host(qp_fmus[kind, version])
    host.initialize()
    host.set({name: 1e200})
    host.log.clear()
    with pytest.raises(FMICallException) as e:
        host.step(0.0, 0.1)
    assert e.value.status == ERROR and f"{kind}: {says}" in host.messages()
    assert "got [" not in host.messages()


@pytest.mark.parametrize("version", [2, 3])
def test_an_unsolved_contact_qp_keeps_the_last_solved_wrenches(qp_fmus, version):
    """f_upper tuned to 0.5 N leaves no force that keeps the reserve (both phases
    infeasible): unsolved, not saturated, the last solved wrenches kept, as the component
    does; tuned back, it solves again."""
    inputs = cases("contact_qp")["recorded"][:15]
    c, want = component("contact_qp"), []
    host = Host(qp_fmus["contact_qp", version])
    host.initialize()
    got = []
    for i, x in enumerate(inputs):
        if i in (5, 10):
            f_upper = 0.5 if i == 5 else 15.0
            c.tune({"f_upper": f_upper})
            host.set({"f_upper": f_upper})
        want.append(np.hstack([np.ravel(o) for o in replay(c, [x])[0].values()]))
        got.append(_steps(host, "contact_qp", [x], 0.1)[0])
    host.free()
    names = list(c.get_outputs())
    assert names == ["saturated", "unsolved", "wrench_des_l", "wrench_des_r"]
    want = np.array(want)[:, [*range(2, 14), 0, 1]]  # in the FMU's order
    got = np.array(got)
    np.testing.assert_allclose(got[:, :12], want[:, :12], rtol=0, atol=1e-6)
    np.testing.assert_array_equal(got[:, 12:], want[:, 12:])
    assert list(got[:, 13]) == [0] * 5 + [1] * 5 + [0] * 5
    assert np.array_equal(got[5:10, :12], np.tile(got[4, :12], (5, 1)))


def test_the_catalog_names_both_kinds():
    from fmu.native.catalog import LAWS, native_law

    for kind in ("mpc", "contact_qp"):
        assert kind in LAWS and native_law(kind).name == kind


@pytest.mark.parametrize("kind", ["mpc", "contact_qp"])
def test_the_variables_are_the_components(qp_laws, kind):
    """Names, causalities, sizes, units, types and tunability of the component's variables
    (a drop-in replacement); backend keeps its start 'daqp', its only choice here."""
    from fmu.components import BUILTIN

    def key(v):
        return (v.name, v.causality, v.size, v.unit, v.type, v.tunable)

    assert [key(v) for v in qp_laws[kind].variables] == [key(v) for v in BUILTIN[kind].variables]
    assert qp_laws[kind].choices["backend"] == ("daqp",)
    assert qp_laws[kind].variable("backend").start == "daqp"
    c = component(kind)  # the outputs before the first step are the component's
    for v in qp_laws[kind].variables:
        if v.causality == "output":
            np.testing.assert_array_equal(v.start_value(), np.ravel(c.get_outputs()[v.name]))


@pytest.mark.parametrize("version", [2, 3])
def test_experiment_a_runs_the_same_with_the_native_fmus(qp_fmus, tmp_path, version):
    """Closed loop, the first 1.5 s of experiment A: the native mpc and contact_qp FMUs in
    place of the components (duet run --fmus) give the in-process signals (seen: 1.1e-9 N
    on the wrenches and pad forces; the flags equal)."""
    import pyarrow.parquet as pq

    from orchestrator.config import load
    from orchestrator.run import run

    def signals(out):
        t = pq.read_table(out / "signals.parquet")
        return {c: t[c].to_numpy() for c in t.column_names}

    cfg = "configs/experiment_a.toml"
    stop = ["simulation.stop_time=1.5"]
    run(load(cfg, overrides=stop), tmp_path / "inproc", progress=False)
    native = load(cfg, overrides=stop, fmu_dir=qp_fmus["mpc", version].parent)
    assert {n for n, c in native.data["components"].items() if "fmu" in c} == {
        "mpc", "contact_qp"}
    summary = run(native, tmp_path / "native", progress=False)
    want, got = signals(tmp_path / "inproc"), signals(tmp_path / "native")
    assert list(got) == list(want) and summary["held"]
    for name, x in want.items():
        np.testing.assert_allclose(got[name], x, rtol=0, atol=1e-6, err_msg=name)
        if name.endswith(("solved", "unsolved", "saturated")):
            np.testing.assert_array_equal(got[name], x, err_msg=name)


# each choice compiles the component's QP data anew (10-15 s): the one that combines them
# all in make test, each alone in the slow suite
@pytest.mark.parametrize("params", [
    pytest.param({"model": "free_mass"}, marks=pytest.mark.slow),
    pytest.param({"input_weight_about": "zero"}, marks=pytest.mark.slow),
    {"model": "free_mass", "input_weight_about": "zero", "mass": 0.5}])
def test_every_mpc_choice_is_the_components(qp_laws, params):
    """The step Function (casadi's VM; the FMU runs it in C) with the other prediction model
    and input-weight form, constraints binding: the component's f_body (1e-6 N), flags."""
    from fixtures import native_reference as reference

    inputs = cases("mpc")["binding"]
    outs = replay(component("mpc", params), inputs)
    want = np.hstack([stacked(outs, n).reshape(len(outs), -1) for n in OUTS["mpc"]])
    got = np.array(reference.run(qp_laws["mpc"], inputs, params=params))
    np.testing.assert_allclose(got[:, :3], want[:, :3], rtol=0, atol=1e-6)
    np.testing.assert_array_equal(got[:, 3:], want[:, 3:])
