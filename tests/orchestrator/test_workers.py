"""``duet run --realtime`` with the slow components in worker processes: which ones, the
``worker`` field checked, and a short run of experiment A with the MPC and the QP in one
worker (what the results say and how the jobs flowed; never the wall time)."""

import json

import pytest

from orchestrator.config import ConfigError, load
from orchestrator.plan import resolve
from orchestrator.run import build_master, run

from .test_config import EXP_A

MPC = "components.mpc.timing"


def workers(*sets, realtime=True):
    """The names of the slots that compute in a worker."""
    master = build_master(resolve(load(EXP_A, overrides=list(sets))), realtime=realtime)
    try:
        return {n for n, s in master.slots.items() if s.worker}
    finally:
        master.terminate()


def test_under_realtime_the_slots_of_10_ms_or_more_compute_in_workers_and_else_none():
    assert workers() == {"mpc", "contact_qp"}  # 100 ms; the rest run at 1 ms
    assert workers(realtime=False) == set()
    assert workers(f"{MPC}.worker=true", realtime=False) == set()  # ignored without it
    assert workers("components.observer.timing.worker=true") == {"mpc", "contact_qp",
                                                                  "observer"}
    assert workers(f"{MPC}.execution=0.08") == set()  # a simulated model stays: the group too


@pytest.mark.parametrize("sets, match", [
    ([f'{MPC}.worker="yes"'], r"\[components.mpc.timing\] worker: expected true or false"),
    ([f"{MPC}.worker=true", f"{MPC}.scale=2"], r"scale: only with execution = \"measured\""),
])
def test_a_bad_worker_field_is_named_in_one_line(sets, match):
    with pytest.raises(ConfigError, match=match) as e:
        load(EXP_A, overrides=sets)
    assert len(str(e.value).splitlines()) == 1


@pytest.mark.parametrize("sets, match", [
    ([f"{MPC}.worker=true", f"{MPC}.execution=0.08"], r"mpc.timing\] worker: in a worker"),
    ([f"{MPC}.worker=true", f'{MPC}.overrun="abort"', f'{MPC}.execution="measured"'],
     r"abort\" cannot give up"),
])
def test_a_worker_with_a_simulated_model_or_abort_is_refused_under_realtime(sets, match):
    plan = resolve(load(EXP_A, overrides=sets))
    with pytest.raises(ConfigError, match=match):
        build_master(plan, realtime=True)


def test_a_realtime_run_computes_the_mpc_and_the_qp_in_one_worker(tmp_path):
    cfg = load(EXP_A, overrides=["simulation.stop_time=0.3"])
    summary = run(cfg, tmp_path / "run", progress=False, realtime=True)
    assert summary["status"] == "completed"
    fig = summary["execution_timing"]["mpc+contact_qp"]
    assert fig["model"] == "worker (measured)" and fig["bit_identical"] is False
    assert isinstance(fig["cores"], int) and fig["overrun"] == "skip"
    log = json.loads((tmp_path / "run" / "timing.json").read_text())["execution_timing"]
    jobs = log["mpc+contact_qp"]
    done = [i for i, o in enumerate(jobs["outcome"]) if o == "done"]
    assert jobs["jobs"] == len(done) + fig["unfinished"] >= 1
    for i in done:  # a group member is seen at once without a worker: v = max(s, m) = m
        r, s, f, v = (jobs[k][i] for k in ("release", "start", "finish", "visible"))
        assert r == s and f >= s + 0.001 - 1e-12 and v == f
        assert jobs["execution_s"][i] > 0
    assert jobs["release"][0] == 0.0  # and every release on the period's grid:
    assert all(abs(r / 0.1 - round(r / 0.1)) < 1e-9 for r in jobs["release"])
    assert summary["components"]["mpc"]["calls"] == len(done)  # counted when they arrive
