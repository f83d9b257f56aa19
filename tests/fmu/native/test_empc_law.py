"""The native EMPC FMU (fmu.native.empc_law), FMI 2 and 3: on experiment A's recorded inputs
(and with the grip too weak to hold the box: every step unsolved) a C host without Python
publishes what the in-process component publishes (DAQP backend), to 1e-6 N with the same
flags, and its saved and serialized states repeat the steps bit for bit; fmpy validates it,
restores its states, runs its start values; its binary needs no Python; parameter rules and
bad inputs are refused with the component's words; in closed loop (duet run --fmus) it
gives the in-process run of mode empc_neso_ac."""

import fmpy
import numpy as np
import pytest
from fmpy.fmi1 import FMICallException
from fmpy.validation import validate_fmu

from fixtures.c_host import run_host
from fixtures.fmi_host import Host
from fixtures.recorded import component, recorded, replay, stacked
from fmu.native import build_native_fmu
from fmu.native.empc_law import empc_law

from . import test_qp_laws

ERROR = 3
OUTS = ("f_body", "wrench_des_l", "wrench_des_r", "solved", "unsolved")
WEAK = {"contact": {"f_upper": 0.5}}  # 8 x 0.5 N of squeeze cannot carry the box with the reserve


@pytest.fixture(scope="module")
def law():
    return empc_law()


@pytest.fixture(scope="module")
def fmus(tmp_path_factory, law):
    """{FMI version: path of the built FMU} (law.c compiled once, controller.ccache)."""
    root = tmp_path_factory.mktemp("native_empc")
    return {v: build_native_fmu(law, v, root / f"fmi{v}") for v in (2, 3)}


@pytest.fixture(scope="module")
def inputs():
    return recorded("empc")[0]


def expected(inputs, params=None) -> np.ndarray:
    """The component's outputs per step (DAQP backend unless ``params`` say otherwise), as
    the FMU's output scalars."""
    outs = replay(component("empc", params), inputs)
    return np.hstack([stacked(outs, n).reshape(len(outs), -1) for n in OUTS])


@pytest.fixture(scope="module")
def component_outputs(inputs):
    return expected(inputs)


@pytest.mark.parametrize("version", [2, 3])
def test_c_host_publishes_what_the_component_does(fmus, law, c_host, tmp_path, inputs,
                                                  component_outputs, version):
    rep = run_host(c_host[version], fmus[version], law, tmp_path, inputs, 0.1, -1.0)
    got = np.array(rep["y"])
    # seen: 5.4e-14 N on f_body, 3.6e-9 N on the readings (the DAQP casadi bundles)
    np.testing.assert_allclose(got[:, :-2], component_outputs[:, :-2], rtol=0, atol=1e-6)
    np.testing.assert_array_equal(got[:, -2:], component_outputs[:, -2:])
    assert np.all(got[:, -1] == 0)  # every recorded step solved
    assert rep["state"] == "same" and rep["serialized"].startswith("same")


@pytest.mark.parametrize("version", [2, 3])
def test_unsolved_steps_keep_the_outputs_as_the_component_does(fmus, law, c_host, tmp_path,
                                                              inputs, version):
    """contact.f_upper = 0.5 N leaves no force plan that keeps the reserve: every step is
    unsolved, f_body stays -m g and the readings zero, in the component and the FMU."""
    few = inputs[::20]
    want = expected(few, WEAK)
    host = Host(fmus[version])
    host.enter_initialization()
    host.set({"contact.f_upper": 0.5})
    host.fmu.exitInitializationMode()
    got = _steps(host, few, 0.1)
    host.free()
    assert np.all(want[:, -1] == 1)
    np.testing.assert_array_equal(got, want)  # the kept outputs: exact


def _set(host, values: dict) -> None:
    """Set vector inputs by their scalars' names (NAME[1], NAME[2], ...)."""
    host.set({f"{n}[{j + 1}]": v for n, val in values.items() for j, v in enumerate(val)})


def _outputs(host) -> list[float]:
    return host.get([n for n in host.vr if n.split("[")[0] in OUTS])


def _steps(host, inputs, h):
    """One step of h per input; the outputs after each."""
    rows = []
    for i, x in enumerate(inputs):
        _set(host, x)
        host.step(h * i, h)
        rows.append(_outputs(host))
    return np.array(rows)


@pytest.mark.parametrize("version", [2, 3])
def test_fmpy_state_round_trip_repeats_the_steps(fmus, inputs, version):
    host = Host(fmus[version])
    host.initialize()
    _steps(host, inputs[:40], 0.1)
    state = host.get_state()
    data = host.serialize(state)
    first = _steps(host, inputs[40:55], 0.1)
    host.set_state(state)
    again = _steps(host, inputs[40:55], 0.1)
    host.set_state(host.deserialize(data))
    third = _steps(host, inputs[40:55], 0.1)
    assert np.array_equal(first, again) and np.array_equal(first, third)
    host.free()


@pytest.mark.parametrize("version", [2, 3])
def test_fmpy_validates_and_simulates_the_start_values(fmus, law, version):
    """fmpy's own run on the declared starts (the joints at the home pose of
    fmu/components/joints.py, the box at the origin) gives what the component gives on the
    same inputs."""
    path = str(fmus[version])
    assert validate_fmu(path) == []
    r = fmpy.simulate_fmu(path, stop_time=0.3, output_interval=0.1)
    assert r["time"][-1] == pytest.approx(0.3)
    starts = {v.name: v.start_value() for v in law.variables if v.causality == "input"}
    want = expected([starts] * 3)[-1]
    names = [f"{v.name}[{i + 1}]" if v.size > 1 else v.name for v in law.variables
             if v.causality == "output" for i in range(v.size)]
    got = np.array([r[n][-1] for n in names])
    # seen: 1.0e-6 N on f_body (casadi's DAQP cycles on this problem too), 2e-8 N m
    np.testing.assert_allclose(got[:-2], want[:-2], rtol=0, atol=1e-5)
    np.testing.assert_array_equal(got[-2:], want[-2:])


@pytest.mark.parametrize("version", [2, 3])
def test_binary_needs_no_python(fmus, version, tmp_path):
    test_qp_laws.test_binary_needs_no_python({("empc", version): fmus[version]}, "empc",
                                             version, tmp_path)


@pytest.mark.parametrize("version", [2, 3])
def test_parameter_rules_are_refused_with_their_message(fmus, version):
    _refused_init = test_qp_laws._refused_init
    _refused_init(fmus[version], "needs a positive reserve", **{"contact.reserve": 0.0})
    _refused_init(fmus[version], "0 <= contact.f_lower < contact.f_upper",
                  **{"contact.f_lower": 20.0})
    _refused_init(fmus[version], "mpc.mass", **{"mpc.mass": 0.0})


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("name, value, says", [
    ("box_pose", [0.3, 0, 0.3, 1.1, 0, 0, 0],
     "empc: input box_pose must be a position and a unit quaternion (w, x, y, z), "
     "got [0.3, 0, 0.3, 1.1, 0, 0, 0]"),
    ("q_l", [0, 0, 1e200, 0, 0, 0, 0], "empc: non-finite value in x_est, f_e, preview, q_l"),
])
def test_bad_inputs_are_refused_as_the_component_refuses_them(fmus, inputs, version, name,
                                                              value, says):
    """The component raises ValueError with these words; the FMU refuses the step with
    Error and keeps its outputs."""
    comp = component("empc")
    comp.set_inputs({**inputs[0], name: np.array(value, float)})
    with pytest.raises(ValueError, match=says.split(", got")[0].replace("(", r"\(")
                       .replace(")", r"\)")):
        comp.do_step(0.0, 0.1)
    host = Host(fmus[version])
    host.initialize()
    before = _steps(host, inputs[:1], 0.1)
    _set(host, {name: value})
    host.log.clear()
    with pytest.raises(FMICallException) as e:
        host.step(0.1, 0.1)
    assert e.value.status == ERROR and says in host.messages()
    assert np.array_equal(_outputs(host), before[0])


def test_the_shared_qp_function_is_the_numpy_construction(inputs):
    """The Function the component evaluates and the FMU composes (empc_qp_function) against
    the numpy path the component took before the port: the grasp of the numpy geometry
    (grasp_in_box), its rows (grasp_constraints), the law's condensed MPC QP with the
    preview's velocities rotated into {b}, stacked with Kronecker products; and the
    read-out W f against desired_readings (eq. 21) of a force plan."""
    from controller.contact_qp import grasp_constraints
    from controller.spatial import quat_to_matrix
    from fmu.components.geometry import desired_readings, grasp_in_box
    from fmu.components.reference import HORIZON

    c = component("empc")
    law, worst = c.empc, 0.0
    rng = np.random.default_rng(5)
    for x in inputs[::12]:
        c.set_inputs(x)
        qp, W = c.qp_data()
        g, sensors = grasp_in_box(c.arms, x["box_pose"], x["q_l"], x["q_r"], c.pad_size)
        R = quat_to_matrix(x["box_pose"][3:])
        xref = x["preview"].reshape(HORIZON + 1, 6).copy()
        xref[:, 3:] = xref[:, 3:] @ R
        mq = law.mpc.condensed(x["x_est"], xref, x["f_e"], R)
        Gbar = np.kron(np.eye(law.N), np.tile(np.eye(3), (1, law.n)))
        Cp, lp, up = grasp_constraints(g, law.cp)
        want = {"H": Gbar.T @ mq["H"] @ Gbar + law.reg * np.eye(law.nv),
                "g": Gbar.T @ mq["g"],
                "C": np.vstack([mq["C"] @ Gbar, Gbar, np.kron(np.eye(law.N), Cp)]),
                "l": np.concatenate([mq["l"], mq["lb"], np.tile(lp, law.N)]),
                "u": np.concatenate([mq["u"], mq["ub"], np.tile(up, law.N)])}
        for k, v in want.items():
            fin = np.isfinite(v)
            assert np.array_equal(fin, np.isfinite(qp[k])), k
            scale = np.max(np.abs(v[fin]))
            worst = max(worst, float(np.max(np.abs(qp[k][fin] - v[fin]))) / scale)
        f = rng.normal(size=(law.n, 3))
        readings = desired_readings(g, f, sensors)
        np.testing.assert_allclose(W @ f.ravel(), np.concatenate(
            [readings["wrench_des_l"], readings["wrench_des_r"]]), rtol=0, atol=1e-12)
    assert worst <= 1e-12, worst  # seen: 3.3e-16 of each entry's scale (rounding)


def test_the_component_gives_what_it_gave_before_the_port(inputs):
    """Against the outputs recorded from the numpy EMPC component (components_a.npz)."""
    _, before = recorded("empc")
    outs = replay(component("empc"), inputs)
    np.testing.assert_allclose(stacked(outs, "f_body"), before["f_body"], rtol=0,
                               atol=1e-9)  # seen: 4.4e-15 N
    for s in ("l", "r"):  # seen: 2.3e-9 N (the recording predates issue 14's last steps)
        np.testing.assert_allclose(stacked(outs, f"wrench_des_{s}"), before[f"wrench_des_{s}"],
                                   rtol=0, atol=1e-7)
    for name in ("solved", "unsolved"):
        np.testing.assert_array_equal(stacked(outs, name), before[name])


def test_the_catalog_names_the_empc():
    from fmu.native.catalog import LAWS, native_law

    assert "empc" in LAWS and native_law("empc").name == "empc"


def test_the_variables_are_the_components_and_its_tables(law):
    """The component's own variables (a drop-in replacement), then each field of its mpc
    and contact tables the law reads, named and declared as duet describe lists them; the
    outputs before the first step are the component's."""
    from fmu.components import BUILTIN
    from orchestrator.describe import describe_kind

    def key(v):
        return (v.name, v.causality, v.size, v.unit, v.type)

    own = BUILTIN["empc"].variables
    assert [key(v) for v in law.variables[:len(own)]] == [key(v) for v in own]
    rows = {r["name"]: r for r in describe_kind("empc")["parameters"]}
    for v in law.variables[len(own):]:
        r = rows[v.name]
        assert (v.size, v.type, v.unit, v.tunable) == (r["size"], r["type"], r["unit"], False)
        if v.name != "mpc.backend":  # 'daqp', its only choice here
            assert v.default() == pytest.approx(r["default"]) if v.type == "real" \
                else v.default() == r["default"]
    c = component("empc")
    for v in law.variables:
        if v.causality == "output":
            np.testing.assert_array_equal(v.start_value(), np.ravel(c.get_outputs()[v.name]))


@pytest.mark.parametrize("version", [2, 3])
def test_experiment_a_runs_the_same_with_the_native_empc(fmus, tmp_path, version):
    """Closed loop, the first 1.5 s of experiment A in mode empc_neso_ac: the native empc FMU
    in place of the component (duet run --fmus) gives the in-process signals (seen: 1.0e-8
    on every signal, the wrist torques; the flags equal)."""
    import pyarrow.parquet as pq

    from orchestrator.config import load
    from orchestrator.run import run

    def signals(out):
        t = pq.read_table(out / "signals.parquet")
        return {c: t[c].to_numpy() for c in t.column_names}

    cfg = "configs/experiment_a.toml"
    sets = ["simulation.stop_time=1.5", 'simulation.mode="empc_neso_ac"']
    run(load(cfg, overrides=sets), tmp_path / "inproc", progress=False)
    native = load(cfg, overrides=sets, fmu_dir=fmus[version].parent)
    assert {n for n, c in native.data["components"].items() if "fmu" in c} == {"empc"}
    summary = run(native, tmp_path / "native", progress=False)
    want, got = signals(tmp_path / "inproc"), signals(tmp_path / "native")
    assert list(got) == list(want) and summary["held"]
    for name, x in want.items():
        np.testing.assert_allclose(got[name], x, rtol=0, atol=1e-6, err_msg=name)
        if name.endswith(("solved", "unsolved")):
            np.testing.assert_array_equal(got[name], x, err_msg=name)
