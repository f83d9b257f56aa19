"""The report's execution-time part: its runs, and what its table and note read from rows."""

from pathlib import Path

from orchestrator.config import load
from orchestrator.plan import resolve
from orchestrator.reproduce import execution_time as et

ROOT = Path(__file__).resolve().parents[2]


def test_the_runs_cover_both_experiments_modes_and_the_papers_times():
    jobs = et.execution_jobs()
    for exp, times in et.PAPER.items():
        for mode, paper in times.items():
            mine = [j for j in jobs if j.experiment == exp and j.mode == mode
                    and j.group == "execution"]
            values = [j.value for j in mine]
            assert paper in values and -1.0 in values and 1.0 in values
            assert 0.0 not in values  # the main run is the 0 s row
            assert len(set(values)) == len(values)
            assert all(any(o.endswith('overrun="skip"') for o in j.overrides) for j in mine)


def test_each_runs_fields_load_as_a_model_of_the_right_component():
    for mode, unit in et.UNIT.items():
        cfg = load(ROOT / "configs" / "experiment_a.toml", mode, et.overrides(mode, 0.857))
        plan = resolve(cfg)
        if mode == "mpc_neso_ac":
            assert plan.order_timing is not None and plan.order == ("mpc", "contact_qp")
        else:
            assert plan.components["empc"].timing is not None
        assert unit in ("+".join(plan.order), "empc")


def _row(mode, value, held, exp="A", dropped_at=None, timing=None):
    group = "main" if value == 0.0 else "execution"
    return {"experiment": exp, "mode": mode, "group": group, "value": value,
            "status": "completed", "held": held, "dropped_at": dropped_at, "events": [],
            "max_slip_mm": 1.0 if held else 20.0, "rms_tracking_error_mm": 30.0,
            "execution_timing": {et.UNIT[mode]: timing or {}}}


def test_the_note_names_the_last_time_held_and_the_first_dropped():
    m = "mpc_neso_ac"
    rows = [_row(m, 0.0, True), _row(m, 0.05, True), _row(m, 0.1, True),
            _row(m, 0.2, False, dropped_at=4.6, timing={"overruns": 40, "skipped": 60,
                                                         "latency_ms": {"p50": 200.0,
                                                                        "max": 200.0}})]
    assert et.first_drop(rows, "A", m) == 0.2
    assert "A, MPC + NESO + AC: held up to 100 ms, not at 200 ms" in et.execution_note(rows)
    header, body = et.execution_table(rows)
    last = dict(zip(header, body[-1], strict=True))
    assert last["execution time"] == "200 ms" and last["outcome"].startswith("dropped at 4.60")
    assert (last["overruns"], last["skipped releases"]) == ("40", "60")
    assert last["latency p50 / max [ms]"] == "200.0 / 200.0"
    assert [r[2] for r in body[:1]] == ["0 ms"]


def test_a_controller_held_at_every_time_says_so():
    m = "empc_neso_ac"
    rows = [_row(m, v, True, exp="B") for v in (0.0, 0.5, 0.901, 1.0)]
    assert et.first_drop(rows, "B", m) is None
    note = et.execution_note(rows)
    assert "B, EMPC + NESO + AC: held at every time up to 1000 ms; at the paper's 901 ms it " \
           "held." in note


def test_the_explanations_test_sets_each_delay_as_a_latency_beside_skip():
    m = "mpc_neso_ac"
    rows = [_row(m, 0.0, True), _row(m, 0.13, False, dropped_at=4.67),
            {**_row(m, 0.13, True), "group": "latency", "max_slip_mm": 5.4}]
    note = et.latency_note(rows)
    assert "130 ms: dropped at 4.67 s under skip, held, 5.4 mm as a latency" in note
    lat = [j for j in et.execution_jobs() if j.group == "latency"]
    assert [j.value for j in lat] == list(et.LATENCIES)
    assert all(j.overrides == (f"components.mpc.latency={j.value}",
                               f"components.contact_qp.latency={j.value}") for j in lat)
