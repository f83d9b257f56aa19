"""Smoke test of the in-process stack: the laws as components on the DART plant."""

import numpy as np
import pyarrow.parquet as pq

from fmu.components import BUILTIN
from fmu.system.master import Connection, Master, Slot
from orchestrator.config import load
from orchestrator.run import run

from ..orchestrator.test_config import EXP_A


def build(seconds_push=None):
    comps = {
        "plant": (1, {"box_position": [0.30, 0.0, 0.30]}),
        "reference": (1, {"start": [0.30, 0.0, 0.30], "end": [0.72, 0.0, 0.35],
                          "speed": [0.4, 0.0, 0.1], "t0": 1.0}),
        "observer": (1, {}),
        "mpc": (100, {"use_estimate": True}),
        "contact_qp": (100, {}),
        "admittance": (1, {}),
    }
    slots = []
    for name, (period, params) in comps.items():
        c = BUILTIN[name]()
        c.setup(params)
        slots.append(Slot(name, c, period))
    C = Connection
    conns = [C("plant", "box_pose_cam", t, "box_pose")
             for t in ("observer", "mpc", "contact_qp", "admittance")]
    conns += [C("mpc", "f_body", "observer", "f_applied"),
              C("mpc", "f_body", "contact_qp", "f_body"),
              C("observer", "x_est", "mpc", "x_est"), C("observer", "f_e", "mpc", "f_e"),
              C("reference", "preview", "mpc", "preview"),
              C("reference", "v_ref", "admittance", "v_ref")]
    for s in ("l", "r"):
        conns += [C("plant", f"q_{s}", "contact_qp", f"q_{s}"),
                  C("plant", f"q_{s}", "admittance", f"q_{s}"),
                  C("plant", f"ft_{s}", "admittance", f"ft_{s}"),
                  C("contact_qp", f"wrench_des_{s}", "admittance", f"wrench_des_{s}"),
                  C("admittance", f"qd_{s}", "plant", f"qd_{s}")]
    return Master(1e-3, slots, conns, order=["mpc", "contact_qp"])


def test_the_stack_squeezes_and_lifts_the_box_off_the_table():
    m = build()
    m.initialize()
    m.run(1300)
    out = m.slots["plant"].component.get_outputs()
    assert m.slots["mpc"].calls == 13 and m.slots["admittance"].calls == 1300
    assert out["dropped"][0] == 0
    assert out["box_pos"][2] > 0.303  # lifted off the table (top at 0.245 + 0.055)
    # Both pads squeeze: the measured normal force is close to what the QP asked for.
    des = m.slots["contact_qp"].component.get_outputs()["wrench_des_l"]
    assert abs(out["ft_l"][2] - des[2]) < 0.2 * abs(des[2])
    assert np.all(np.isfinite(out["ft_r"]))


def test_without_pushes_the_stack_carries_the_box_along_the_path(tmp_path):
    cfg = load(EXP_A, overrides=["simulation.stop_time=4.0", "scenario.events=[]"])
    s = run(cfg, tmp_path, progress=False)
    t = pq.read_table(tmp_path / "signals.parquet")
    assert s["held"] and s["max_slip_mm"] < 10.0
    x = t.column("plant.box_pos[1]").to_numpy()
    assert x[-1] - x[0] > 0.25  # carried forward (the path is 0.42 m)


def test_every_mode_validates_and_runs(tmp_path):
    for mode in ("ac", "mpc_ac", "mpc_neso_ac", "empc_neso_ac"):
        cfg = load(EXP_A, mode=mode, overrides=["simulation.stop_time=0.3"])
        s = run(cfg, tmp_path / mode, progress=False)
        assert s["mode"] == mode and s["components"]["admittance"]["calls"] == 300


def test_admittance_only_with_the_papers_literal_squeeze_drops_the_box(tmp_path):
    # mu m g / 2 = 0.25 N of squeeze carries 2 mu^2 m g / 2 ~ 0.09 N: the box falls at lift.
    cfg = load(EXP_A, mode="ac", overrides=["simulation.stop_time=1.5", "scenario.events=[]"])
    s = run(cfg, tmp_path, progress=False)
    assert not s["held"] and 0.3 < s["dropped_at"] < 1.5  # the lift starts at 0.3 s


def test_estimator_weighs_the_held_box_and_finds_its_centre(tmp_path):
    from fmu.components import EstimatorComponent
    from plant_dart.plant import Plant

    pl = Plant({"pad_preload": 12.0, "table": False, "box_position": (0.45, 0.0, 0.30)})
    hold = {"qd_l": [0.0] * 7, "qd_r": [0.0] * 7}
    for _ in range(500):
        out = pl.step(hold)
    est = EstimatorComponent()
    est.setup({})
    est.initialize()
    est.set_inputs({k: out[k] for k in ("ft_l", "ft_r", "q_l", "q_r")})
    est.do_step(0.5, 0.001)
    o = est.get_outputs()
    assert abs(o["mass"][0] - 0.28) < 0.01 * 0.28
    np.testing.assert_allclose(o["cog_xy"], out["box_pos"][:2], atol=2e-3)
    np.testing.assert_allclose(o["contact_l"][1], 0.125, atol=2e-3)  # on the left face
