"""An unknown load: the observer's release rule lifts boxes heavier than the controller's
model, and the grip reflex holds load steps beyond the contact QP's reserve (short runs)."""

import pytest

from orchestrator.config import load
from orchestrator.run import run

from .test_config import EXP_A, ROOT

EXP_B = ROOT / "configs" / "experiment_b.toml"

LIFTED = 0.01  # m: half of the reference's 2 cm lift, the summary's lift-off mark


def _run(tmp_path, exp, mode, *overrides, stop=1.5):
    cfg = load(exp, mode, [f"simulation.stop_time={stop}", "record.rate=50.0", *overrides])
    return run(cfg, tmp_path, progress=False, overwrite=True)


@pytest.mark.parametrize("mass", [0.28, 0.45, 0.6, 0.8])
def test_the_proposed_controller_lifts_a_box_of_unknown_mass(tmp_path, mass):
    """Experiment A's lift (2 cm over 0.3-1 s) with the box's mass unknown to the
    controller (its model: 0.28 kg): lifted before the transport's end of lift, the pads
    slipping at most a few millimetres while the box is still down (measured: 0.13, 1.9,
    3.2, 4.3 mm)."""
    s = _run(tmp_path, EXP_A, "mpc_neso_ac", f"components.plant.parameters.box_mass={mass}")
    assert s["held"] and s["status"] == "completed"
    assert s["liftoff_at_s"] is not None and s["liftoff_at_s"] < 1.0
    assert s["liftoff_slip_mm"] <= 5.0
    assert s["model_mismatch"].get("box_mass_kg", {}).get("plant") == (
        None if mass == 0.28 else mass)


def test_the_camera_only_gate_leaves_a_heavier_box_on_the_table(tmp_path):
    """The contrast that shows what the one-sided rule does: with the estimate held at 0
    until the camera sees the box rise, 0.45 kg is not lifted at the model's squeeze."""
    s = _run(tmp_path, EXP_A, "mpc_neso_ac", "components.plant.parameters.box_mass=0.45",
             "components.observer.parameters.release_rule='camera'")
    assert s["liftoff_at_s"] is None


def test_the_grip_reflex_holds_300_g_dropped_in_at_once(tmp_path):
    """Experiment B's box with 300 g at 3 s (2.9 N, twice the reserve R = 1.52 N): the
    reflex raises the squeeze before the box slides off (measured 2.2 mm of slip)."""
    s = _run(tmp_path, EXP_B, "mpc_neso_ac_grip",
             'scenario.events=[{type = "mass", mass = 0.3, start = 3.0}]', stop=3.6)
    assert s["held"] and s["max_slip_mm"] <= 3.0


def test_the_grip_reflex_leaves_an_undisturbed_squeeze_alone(tmp_path):
    """No disturbance, lift and transport start: the reflex's mode squeezes as the paper's
    does (measured: 0.004 % more over experiment A)."""
    quiet = "scenario.events=[]"
    paper = _run(tmp_path / "paper", EXP_A, "mpc_neso_ac", quiet, stop=3.0)
    grip = _run(tmp_path / "grip", EXP_A, "mpc_neso_ac_grip", quiet, stop=3.0)
    assert paper["mean_squeeze_n"] > 5.0
    assert grip["mean_squeeze_n"] == pytest.approx(paper["mean_squeeze_n"], rel=0.01)
