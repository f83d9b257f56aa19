"""Execution-time tables in a configuration: every form resolved into the plan's models,
every bad field refused in one line naming the file and the field, and the export refusing
what it cannot say."""

from pathlib import Path

import pytest

from fmu.system.execution import Constant, LogNormal, Measured, Normal, Timing, Trace, Uniform
from orchestrator.cli import main
from orchestrator.config import ConfigError, load
from orchestrator.export import dropped_features
from orchestrator.plan import resolve

ROOT = Path(__file__).resolve().parents[2]
EXP_A = ROOT / "configs" / "experiment_a.toml"
MPC = "components.mpc.timing"


def plan_with(*sets, mode=None):
    return resolve(load(EXP_A, mode=mode, overrides=list(sets)))


def test_every_form_of_execution_resolves_into_its_model(tmp_path):
    trace = tmp_path / "solve.csv"
    trace.write_text("execution_s\n0.07\n\n0.09\n")
    forms = {"0.08": Constant(0.08), '"measured"': Measured(1.0),
             '{distribution = "normal", mean = 0.08, std = 0.01}': Normal(0.08, 0.01),
             '{distribution = "uniform", low = 0.05, high = 0.1}': Uniform(0.05, 0.1),
             '{distribution = "lognormal", median = 0.08, sigma = 0.3}': LogNormal(0.08, 0.3),
             f'{{trace = "{trace}"}}': Trace((0.07, 0.09), str(trace))}
    for text, model in forms.items():
        timing = plan_with(f"{MPC}.execution={text}").components["mpc"].timing
        assert (timing.model, timing.overrun, timing.seed) == (model, "skip", 1)
    p = plan_with(f"{MPC}.execution=\"measured\"", f"{MPC}.scale=2.5", f"{MPC}.overrun=\"queue\"",
                  "simulation.seed=7")
    assert p.components["mpc"].timing == Timing(Measured(2.5), "queue", 7)
    assert p.components["plant"].timing is None and p.order_timing is None
    group = plan_with("simulation.order_timing.execution=0.0764",
                      'simulation.order_timing.overrun="abort"').order_timing
    assert (group.model, group.overrun) == (Constant(0.0764), "abort")


@pytest.mark.parametrize("sets, match", [
    ([f"{MPC}.execution=-0.1"], r"\[components.mpc.timing\] execution = -0.1: expected a time"),
    ([f"{MPC}.execution=nan"], r"\[components.mpc.timing\] execution = nan"),
    ([f'{MPC}.execution="fast"'], r"execution: 'fast' is not a model"),
    ([f"{MPC}=0.3"], r"\[components.mpc.timing\]: must be a table"),
    ([f'{MPC}.execution={{distribution = "gamma", k = 2}}'],
     r"execution.distribution: 'gamma' is not one of normal, uniform, lognormal"),
    ([f'{MPC}.execution={{distribution = "normal", mean = 0.1}}'],
     r"a normal distribution has exactly mean and std"),
    ([f'{MPC}.execution={{distribution = "normal", mean = 0.1, std = -0.01}}'],
     r"execution.std = -0.01: expected a time >= 0 s"),
    ([f'{MPC}.execution={{distribution = "normal", mean = -0.1, std = 0.01}}'],
     r"execution.mean = -0.1"),
    ([f'{MPC}.execution={{distribution = "uniform", low = 0.2, high = 0.1}}'],
     r"execution.high = 0.1: expected high >= low"),
    ([f'{MPC}.execution={{distribution = "lognormal", median = 0, sigma = 0.3}}'],
     r"execution.median = 0: expected a time > 0 s"),
    ([f"{MPC}.execution=0.1", f"{MPC}.jitter=0.01"], r"unknown key 'jitter'"),
    ([f'{MPC}.overrun="skip"'], r"overrun without an execution-time model"),
    ([f"{MPC}.execution=0.1", f'{MPC}.overrun="drop"'],
     r"timing\] overrun: 'drop' is not one of skip, queue, abort"),
    ([f"{MPC}.execution=0.1", f"{MPC}.scale=2"], r"scale: only with execution = \"measured\""),
    ([f'{MPC}.execution="measured"', f"{MPC}.scale=-1"], r"scale = -1: expected a factor > 0"),
    (["components.plant.timing.execution=0.001"], r"\[components.plant\] timing: the plant is"),
    (["simulation.order_timing.execution=0.1", "simulation.mode=\"ac\""],
     r"\[simulation.order_timing\]: a model for the Gauss-Seidel group needs"),
    (["simulation.order_timing.execution=0.1", f"{MPC}.execution=0.05"],
     r"mpc also has a timing of its own"),
    (["simulation.order_timing.execution=0.1", 'simulation.order=["mpc", "admittance"]'],
     r"must share one period, got 0.1 s, 0.001 s"),
    (["simulation.order_timing=0.1"], r"\[simulation.order_timing\]: must be a table"),
])
def test_bad_timing_fields_are_named_in_one_line(sets, match):
    with pytest.raises(ConfigError, match=match) as e:
        load(EXP_A, overrides=sets)
    assert "experiment_a.toml" in str(e.value) and len(str(e.value).splitlines()) == 1


@pytest.mark.parametrize("text, match", [
    (None, r"cannot read .*missing.csv"),
    ("execution_s\n", r"has no durations"),
    ("0.1\n0.2\n", r"line 1: a header line is expected"),
    ("execution_s\n0.1\nabc\n", r"line 3: 'abc' is not a duration"),
    ("execution_s\n0.1,0.2\n", r"line 2: '0.1,0.2' is not a duration"),
    ("execution_s\n-0.1\n", r"line 2: '-0.1' is not a duration >= 0 s"),
    ("execution_s\nnan\n", r"line 2: 'nan'"),
])
def test_bad_traces_are_named_with_their_line(tmp_path, text, match):
    path = tmp_path / "missing.csv"
    if text is not None:
        path.write_text(text)
    with pytest.raises(ConfigError, match=match) as e:
        load(EXP_A, overrides=[f'{MPC}.execution={{trace = "{path}"}}'])
    assert "[components.mpc.timing] execution.trace" in str(e.value)
    assert len(str(e.value).splitlines()) == 1


def test_an_export_refuses_an_execution_time_model_unless_lossy_is_allowed(tmp_path, capsys):
    """OSP and SSP have no execution time: exit 2 naming the table and why, nothing written;
    with --allow-lossy the system is written and the loss is a warning."""
    mode = (ROOT / "configs" / "modes" / "ac.toml").read_text()
    cfg = tmp_path / "timed.toml"
    cfg.write_text("[simulation]\nstop_time = 1.0\nbase_step = 0.001\n\n" + mode
                   + "\n[components.admittance.timing]\nexecution = 0.0005\n")
    assert [n.split(" (")[0] for n in dropped_features(load(cfg))] == [
        "[components.admittance.timing]"]
    args = ["export", str(cfg), "--format", "osp", "--out", str(tmp_path / "osp")]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert "[components.admittance.timing] (an execution-time model" in err
    assert "--allow-lossy" in err and not (tmp_path / "osp").exists()
    assert main([*args, "--allow-lossy"]) == 0
    assert "dropped: [components.admittance.timing]" in capsys.readouterr().err
    assert (tmp_path / "osp" / "OspSystemStructure.xml").exists()
