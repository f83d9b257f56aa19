"""A weight put into the held box and taken out again (experiment B's configuration with its
own events replaced): the box is held, and the NESO's estimate follows the load down."""

import numpy as np
import pyarrow.parquet as pq

from .test_config import ROOT

EXP_B = ROOT / "configs" / "experiment_b.toml"
G = 9.81  # the plant's default gravity
IN_OUT = ('scenario.events=[{type = "mass", mass = 0.15, start = 3.0}, '
          '{type = "mass", mass = -0.15, start = 7.0}]')


def test_150_g_in_at_3_s_and_out_at_7_s_is_held_and_the_estimate_comes_back(tmp_path):
    """Truth: the added mass's weight, -m_added g along world z (no force events, the box at
    the controller's mass). Within 1 s of the removal the estimate's error is below 0.1 N
    and stays there to the end (8.2 s); before the removal it had found the 150 g."""
    from orchestrator.config import load
    from orchestrator.run import run

    cfg = load(EXP_B, "mpc_neso_ac", [IN_OUT, "simulation.stop_time=8.2"])
    summary = run(cfg, tmp_path, progress=False)
    assert summary["held"], summary["dropped_at"]
    t = pq.read_table(tmp_path / "signals.parquet")
    time = t.column("time").to_numpy()
    added = t.column("plant.added_mass").to_numpy()
    assert added[(time > 3.05) & (time < 6.95)].min() == 0.15
    assert added[time > 7.05].max() == 0.0
    est = np.column_stack([t.column(f"observer.f_e_world[{i}]").to_numpy() for i in (1, 2, 3)])
    true = np.zeros_like(est)
    true[:, 2] = -added * G
    err = np.linalg.norm(est - true, axis=1)
    assert err[(time > 6.5) & (time < 7.0)].max() < 0.1  # the 1.47 N weight had been found
    assert err[time >= 8.0].max() < 0.1, err[time >= 7.0]
