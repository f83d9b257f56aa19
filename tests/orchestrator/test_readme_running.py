"""The README's Running section works command by command after ``make run``, and a mode
given on the command line gets its own default output folder."""

import os
import re
import shlex
import subprocess
import sys
import tomllib

import tomli_w

from orchestrator.config import load
from orchestrator.sweep import load_sweep

from .test_config import EXP_A, ROOT

#: every run in this module is this short (the README's commands are about what they start)
SHORT = "simulation.stop_time=0.2"


def _fenced_commands(text: str, heading: str) -> list[list[str]]:
    """The ``duet`` command lines of the first ``sh`` block after ``heading``."""
    section = text.split(f"\n{heading}\n", 1)[1]
    block = re.search(r"```sh\n(.*?)```", section, re.S).group(1)
    lines = [ln.split("#", 1)[0].strip() for ln in block.splitlines()]
    return [shlex.split(ln) for ln in lines if ln]


def _make_run_command() -> list[str]:
    """The command of the Makefile's ``run`` target, ``$(BIN)/duet`` as ``duet``."""
    recipe = (ROOT / "Makefile").read_text().split("\nrun:", 1)[1].split("\n")[1]
    return shlex.split(recipe.strip().lstrip("@").replace("$(BIN)/", ""))


def _duet(argv: list[str], cwd) -> subprocess.CompletedProcess:
    assert argv[0].endswith("duet"), argv
    args = argv[1:]
    if args[0] == "run":
        args += ["--set", SHORT, "--no-plots", "--no-progress"]
    return subprocess.run([sys.executable, "-m", "orchestrator.cli", *args], cwd=cwd,
                          capture_output=True, text=True, timeout=600,
                          env={**os.environ, "PYTHONPATH": str(ROOT)})


def test_the_readmes_running_commands_work_one_after_another(tmp_path):
    (tmp_path / "configs").symlink_to(ROOT / "configs")
    commands = _fenced_commands((ROOT / "README.md").read_text(), "## Running")
    assert len(commands) >= 3 and any("--mode" in c for c in commands)
    first = _duet(_make_run_command(), tmp_path)  # `make run`'s run, as after a fresh clone
    assert first.returncode == 0, first.stderr
    for argv in commands:
        done = _duet(argv, tmp_path)
        assert done.returncode == 0, f"{shlex.join(argv)}: {done.stderr}"
    # the run in another mode went to its own folder; make run's stayed as it was
    assert (tmp_path / "runs" / "experiment_a-mpc_ac" / "summary.json").is_file()
    cfg = tomllib.loads((tmp_path / "runs" / "experiment_a" / "config.toml").read_text())
    assert cfg["simulation"]["mode"] == "mpc_neso_ac"


def test_a_mode_from_the_command_line_is_appended_to_the_default_output():
    assert load(EXP_A).sim["output"] == "runs/experiment_a"
    assert load(EXP_A, "mpc_neso_ac").sim["output"] == "runs/experiment_a"  # its own mode
    assert load(EXP_A, "mpc_ac").sim["output"] == "runs/experiment_a-mpc_ac"
    assert load(EXP_A, overrides=['simulation.mode="ac"']).sim["output"] == \
        "runs/experiment_a-ac"
    # an output an override gives is used as given
    assert load(EXP_A, "ac", ['simulation.output="runs/x"']).sim["output"] == "runs/x"


def test_a_sweep_points_config_carries_its_mode_and_output(tmp_path):
    sw = load_sweep(ROOT / "configs" / "sweep_latency.toml")
    for p in sw.points[:2]:
        cfg = load(p.base, p.mode, p.override_list())
        path = tmp_path / f"{p.key}.toml"
        path.write_text(tomli_w.dumps(cfg.data))  # as the point's run folder holds it
        again = load(path)
        assert again.sim["mode"] == p.mode
        # re-run alone, the point goes where the sweep's rule put it, not mode-appended twice
        assert again.sim["output"] == cfg.sim["output"]
        base_mode = load(p.base).sim["mode"]
        suffix = "" if p.mode in (None, base_mode) else f"-{p.mode}"
        assert cfg.sim["output"] == load(p.base).sim["output"] + suffix
