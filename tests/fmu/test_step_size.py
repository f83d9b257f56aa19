"""Issue 13, defect 2: a communication step h takes h / period internal steps (the inputs
held), h must be a whole multiple of the period within 1 ns, and a component's configured
period is its law's own period parameter."""

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException

from controller.observer import NESO, ESOParams
from fixtures.fmi_host import Host
from fmu.components import BUILTIN
from fmu.components.observer import TOOL_MASS
from orchestrator.config import ConfigError, load
from orchestrator.run import build_master

from .test_export import ROOT

POSE = [0.3, 0.0, 0.3, 1.0, 0.0, 0.0, 0.0]
F_APPLIED = [0.5, 0.0, 2.0]  # not the box's weight: the observer sees an external force
OUT = ["f_e[1]", "f_e[2]", "f_e[3]"] + [f"x_est[{i}]" for i in range(1, 7)]


def _reference_at(t_end: float) -> np.ndarray:
    """Eq. 7 at its own period (1 ms) in plain numpy (NESO.update_reference), the way the
    component feeds it: observed mass box + tools, u from the measured force plus the box's
    weight, released at once (release_height 0), started at the first position."""
    m = ESOParams().mass
    neso = NESO(ESOParams(mass=m + TOOL_MASS))
    y = np.array(POSE[:3])
    neso.reset(y0=y)
    f_w = np.array(F_APPLIED) + m * np.array([0.0, 0.0, -9.81])
    for _ in range(round(t_end / 1e-3)):
        neso.update_reference(y, f_w, True)
    return np.concatenate([neso.force_world, neso.position, neso.velocity])


def _observer(fmus, version) -> Host:
    h = Host(fmus[version] / "observer.fmu")
    pose = {f"box_pose[{i + 1}]": v for i, v in enumerate(POSE)}
    force = {f"f_applied[{i + 1}]": v for i, v in enumerate(F_APPLIED)}
    h.initialize(release_height=0.0, **pose, **force)
    return h


@pytest.mark.parametrize("version", [2, 3])
def test_the_observer_fmu_takes_h_over_period_updates_for_h_of_1_2_and_10_periods(fmus,
                                                                                   version):
    ref = _reference_at(0.3)
    got = {}
    for periods in (1, 2, 10):
        host = _observer(fmus, version)
        assert host.capabilities()["variable_step"]
        h_ns = periods * 1_000_000
        for n in range(300 // periods):  # Duet's master: t and h from integer nanoseconds
            t, t_next = n * h_ns / 1e9, (n + 1) * h_ns / 1e9
            host.step(t, t_next - t)
        got[periods] = np.array(host.get(OUT))
        host.free()
    # (main advanced one period per doStep: f_e[3] was 0.006 N with h = 10 ms, 1.97 N at 1 ms)
    assert abs(ref[2]) > 0.5
    np.testing.assert_allclose(got[1], ref, rtol=1e-12, atol=1e-12)
    np.testing.assert_array_equal(got[2], got[1])  # the same updates, the same code
    np.testing.assert_array_equal(got[10], got[1])


@pytest.mark.parametrize("version", [2, 3])
def test_a_step_that_is_not_a_whole_number_of_periods_fails_at_that_call(fmus, version):
    host = _observer(fmus, version)
    host.step(0.0, 1e-3)
    with pytest.raises(FMICallException) as e:
        host.step(1e-3, 1.5e-3)
    # FMI 2 through pythonfmu 0.7's wrapper: Fatal (README: FMUs); FMI 3: Error
    assert e.value.status == (4 if version == 2 else 3)
    assert "h = 0.0015 s is not a whole multiple of its period 0.001 s" in host.messages()
    if version == 3:
        host.free()


def test_in_process_the_same_rule_holds_for_the_observer_admittance_mpc_and_empc():
    for kind, P in (("observer", 1e-3), ("admittance", 1e-3), ("mpc", 0.1), ("empc", 0.1)):
        c = BUILTIN[kind]()
        c.setup({})
        assert c.period == P
        assert c.substeps(P) == 1 and c.substeps(3 * P) == 3
        assert c.substeps(2 * P + 4e-10) == 2  # within 1 ns
        for bad in (1.5 * P, 2 * P + 2e-9, 0.0, -P):
            with pytest.raises(ValueError, match="communication step"):
                c.substeps(bad)
    c = BUILTIN["observer"]()
    c.setup({})
    c.initialize()
    with pytest.raises(ValueError, match="not a whole multiple of its period"):
        c.do_step(0.0, 1.5e-3)


def test_the_mpc_stepped_over_two_periods_solves_twice_with_the_inputs_held():
    """Against two steps of one period each, with the same inputs (the hold), bit for bit:
    the second solve starts from the first's u_prev."""
    def make():
        c = BUILTIN["mpc"]()
        c.setup({})
        c.initialize()
        c.set_inputs({"x_est": [0.3, 0, 0.29, 0, 0, 0.02], "f_e": [0.0, 0.0, -0.3],
                      "preview": np.tile([0.3, 0, 0.3, 0.1, 0, 0.02], 11)})
        return c
    a, b = make(), make()
    a.do_step(0.0, 0.2)
    b.do_step(0.0, 0.1)
    once = b.get_outputs()["f_body"].copy()
    b.do_step(0.1, 0.1)
    np.testing.assert_array_equal(a.get_outputs()["f_body"], b.get_outputs()["f_body"])
    assert not np.array_equal(once, b.get_outputs()["f_body"])  # the second solve counted


def test_a_configured_period_is_the_laws_period_and_a_different_one_is_refused():
    exp_a = ROOT / "configs" / "experiment_a.toml"
    cfg = load(exp_a, overrides=["components.observer.period=0.002",
                                 "components.admittance.period=0.002",
                                 "components.mpc.period=0.2"])
    m = build_master(cfg)
    assert m.slots["observer"].period == 2
    assert m.slots["observer"].component.period == 0.002
    m.initialize()
    assert m.slots["observer"].component.neso.p.period == 0.002
    assert m.slots["admittance"].component.ctrl["l"].p.period == 0.002
    assert m.slots["mpc"].component.mpc.p.ts == 0.2
    for over in (["components.observer.parameters.period=0.002"],
                 ["components.mpc.parameters.ts=0.05"]):
        with pytest.raises(ConfigError, match=r"are one value and differ") as e:
            load(exp_a, overrides=over)
        assert "experiment_a.toml" in str(e.value)
    # the same value twice is one value
    load(exp_a, overrides=["components.observer.parameters.period=0.001"])
    empc = load(exp_a, mode="empc_neso_ac", overrides=["components.empc.period=0.2"])
    me = build_master(empc)
    me.initialize()
    assert me.slots["empc"].component.empc.mpc.p.ts == 0.2
    with pytest.raises(ConfigError, match="are one value and differ"):
        load(exp_a, mode="empc_neso_ac",
             overrides=["components.empc.parameters.mpc.ts=0.05"])


def test_a_configured_period_reaches_duets_fmus_as_it_reaches_in_process_components(fmus,
                                                                                   tmp_path):
    """Observer and admittance at 2 ms (law periods 2 ms, one update per step) and the MPC
    at 200 ms: the FMU run gives the in-process run's signals."""
    import pyarrow.parquet as pq

    from orchestrator.run import run

    over = ["simulation.stop_time=0.4", "components.observer.period=0.002",
            "components.admittance.period=0.002", "components.mpc.period=0.2"]
    exp_a = ROOT / "configs" / "experiment_a.toml"
    tables = []
    for fmu_dir, out in ((None, tmp_path / "inproc"), (fmus[2], tmp_path / "fmu")):
        cfg = load(exp_a, overrides=over, fmu_dir=fmu_dir)
        m = build_master(cfg)
        if fmu_dir is not None:
            assert m.slots["observer"].component.parameters["period"] == 0.002
            assert m.slots["mpc"].component.parameters["ts"] == 0.2
        m.terminate()
        run(cfg, out, progress=False)
        tables.append(pq.read_table(out / "signals.parquet"))
    a, b = tables
    assert a.column_names == b.column_names and a.num_rows == b.num_rows == 41
    for c in a.column_names:
        np.testing.assert_array_equal(a[c].to_numpy(), b[c].to_numpy(), err_msg=c)
