"""Real-time pacing (orchestrator.observers.Pacing) driven by a scripted clock: every tick's
lateness against its closed form, the statistics against numpy on those values, the factor
scaling the deadlines, the spin window; and the command line's flags. No test reads the
wall clock."""

import json
import math

import numpy as np
import pytest

from fmu.component import Component, Variable
from fmu.system.master import Master, Slot
from fmu.system.observer import Observer
from orchestrator.cli import _parser, _realtime, main
from orchestrator.observers import Pacing, RealTime

from .test_config import EXP_A

H = 1e-3  # s, the base step of the scripted runs
T0 = 100.0  # s, the scripted clock's reading when the run starts


class Clock:
    """A wall clock that moves only when read (``read`` s per reading), slept
    (the time asked plus ``overshoot``) or worked on (:class:`Busy`); it logs each."""

    def __init__(self, read: float = 0.0, overshoot: float = 0.0):
        self.t, self.read, self.overshoot = T0, read, overshoot
        self.log: list[tuple] = []

    def __call__(self) -> float:
        t = self.t
        self.log.append(("read", t))
        self.t += self.read
        return t

    def sleep(self, d: float) -> None:
        self.log.append(("sleep", self.t, d))
        self.t += d + self.overshoot


class Busy(Component):
    """Takes ``compute(k)`` seconds of the scripted clock in its k-th step and notes the
    clock when the step began (the tick's real start)."""

    variables = (Variable("y", "output"),)

    def __init__(self, clock: Clock, compute):
        super().__init__()
        self.clock, self.compute = clock, compute

    def initialize(self):
        self.starts = []

    def do_step(self, t, h):
        k = len(self.starts)
        self.starts.append(self.clock.t)
        self.clock.log.append(("step", self.clock.t))
        self.clock.t += self.compute(k)

    def get_outputs(self):
        return {"y": np.zeros(1)}


def paced(ticks: int, compute, clock: Clock, pace: RealTime | None = None, before=()):
    """Run ``ticks`` ticks of one Busy component at 1 kHz, paced on ``clock``; returns
    (ticks run, the component, the pacing)."""
    busy = Busy(clock, compute)
    m = Master(H, [Slot("busy", busy, 1)], [])
    m.initialize()
    pacing = Pacing(ticks, pace or RealTime(), clock=clock, sleep=clock.sleep)
    done = m.run(ticks, [*before, pacing])
    return done, busy, pacing


def lower_quantile(values, q):
    return float(np.quantile(values, q, method="lower"))


def test_every_ticks_lateness_is_recorded_and_matches_its_closed_form():
    """Ticks of c = 200 us, sleeps that overshoot by o = 50 us: an on-time tick starts
    o late; after a tick of h + a (o + a + c < h) the next starts o + a late without a
    sleep (behind); after one of 2.5 ms the next two start o + 1.5 ms (more than a base
    step: late) and o + 0.5 ms + c late, the one after o again."""
    c, o, n = 200e-6, 50e-6, 3000
    extra = {99: 30e-6, 700: 600e-6, 1500: 100e-6, 2998: 10e-6}  # a at tick j
    slow = 1000

    def compute(k):
        return 2.5e-3 if k == slow else H + extra[k] if k in extra else c

    done, busy, pacing = paced(n, compute, Clock(overshoot=o))
    expected = np.full(n, o)
    expected[0] = 0.0  # the first tick is due when the run starts
    behind = [j + 1 for j in extra] + [slow + 1, slow + 2]
    for j, a in extra.items():
        expected[j + 1] = o + a
    expected[slow + 1] = o + 1.5e-3
    expected[slow + 2] = o + 0.5e-3 + c
    starts = np.array(busy.starts) - (T0 + np.arange(n) * H)
    np.testing.assert_allclose(starts, expected, rtol=0, atol=1e-9)
    r = pacing.report()
    assert done == n and r["ticks"] == n  # one lateness per tick run
    assert pacing.lateness.total == pytest.approx(expected.sum(), abs=1e-9)
    us = expected * 1e6
    for key, q in (("p50", 0.5), ("p99", 0.99)):
        assert r["lateness_us"][key] == pytest.approx(lower_quantile(us, q), rel=0.012)
    assert r["lateness_us"]["max"] == pytest.approx(us.max(), abs=1e-6)
    assert r["late_ticks"] == np.count_nonzero(expected > H) == 1
    assert r["behind_ticks"] == len(behind)
    assert r["jitter_us_median"] == pytest.approx(lower_quantile(us[behind], 0.5), rel=0.012)
    assert r["jitter_us_max"] == pytest.approx(us[behind].max(), abs=1e-6)
    assert (r["factor"], r["spin_us"]) == (1.0, 0.0)


class StopAt(Observer):
    """Ends the run after tick ``n``."""

    def __init__(self, n: int):
        self.n = n

    def tick_done(self, master) -> bool:
        return master.tick == self.n


def test_a_run_stopped_by_an_observer_records_the_ticks_it_ran():
    stop = StopAt(37)
    done, busy, pacing = paced(100, lambda k: 100e-6, Clock(), before=[stop])
    assert done == 37 == len(busy.starts) == pacing.report()["ticks"]


@pytest.mark.parametrize("factor", [0.5, 2.0, 8.0])
def test_the_factor_scales_the_deadlines_and_the_real_time_factors(factor):
    """No work and exact sleeps: tick k starts at t_0 + k h / X; the run's last tick ends
    when it starts, (n - 1) h / X after t_0 (total n X / (n - 1)); over the last second,
    1000 ticks end 1000 h / X apart (rolling X)."""
    n = 1500
    done, busy, pacing = paced(n, lambda k: 0.0, Clock(), RealTime(factor))
    np.testing.assert_allclose(busy.starts, T0 + np.arange(n) * H / factor, rtol=0,
                               atol=1e-9)
    r = pacing.report()
    assert r["rtf_total"] == pytest.approx(n * factor / (n - 1), rel=1e-9)
    assert r["rtf_rolling"] == pytest.approx(factor, rel=1e-9)
    assert r["rtf_window_s"] == pytest.approx(1.0)
    assert r["lateness_us"] == {"p50": 0.0, "p99": 0.0, "max": 0.0}
    assert r["late_ticks"] == r["behind_ticks"] == 0


def test_a_rolling_factor_sees_the_last_second_only():
    """2000 ticks: the first 1000 take 2.5 ms each, the others 0.5 ms, all behind (tick
    1000 starts at 2.5 s, 1.5 s late, and the run never catches up). Total: 2 s of
    simulated time in 3 s; rolling: the last 1000 ticks, 1 s in the 0.5 s from the end of
    tick 999 to the end of tick 1999 (catching up: twice real time)."""
    n = 2000
    done, busy, pacing = paced(n, lambda k: 2.5e-3 if k < 1000 else 0.5e-3, Clock())
    r = pacing.report()
    assert r["rtf_total"] == pytest.approx(2.0 / 3.0, rel=1e-9)
    assert r["rtf_rolling"] == pytest.approx(1.0 / 0.5, rel=1e-9)
    assert r["behind_ticks"] == r["late_ticks"] == n - 1  # tick k > 0: 1.5 k ms late


def test_a_run_shorter_than_the_window_rolls_over_all_of_it():
    done, busy, pacing = paced(300, lambda k: 0.0, Clock())
    r = pacing.report()
    assert r["rtf_window_s"] == pytest.approx(0.3)
    assert r["rtf_rolling"] == pytest.approx(r["rtf_total"], rel=1e-12)


def _waits(log):
    """The events between one tick's step and the next's: [(events), ...]."""
    waits, cur = [], []
    for e in log:
        if e[0] == "step":
            waits.append(cur)
            cur = []
        else:
            cur.append(e)
    return waits[1:]  # the first wait precedes tick 0


def test_spinning_reads_the_clock_only_inside_the_window():
    """Spin window s = 300 us, clock readings 1 us apart, sleeps 20 us long; ticks of
    100 us, and of 800 us every tenth (ending inside the next tick's window). A wait
    sleeps once, to d_k - s, only when more than s is left; every other reading falls in
    [d_k - s, d_k) but the last, which ends the wait within one reading of d_k."""
    s, r, o = 300e-6, 1e-6, 20e-6
    clock = Clock(read=r, overshoot=o)
    n = 200

    def compute(k):
        return 800e-6 if k % 10 == 5 else 100e-6

    done, busy, pacing = paced(n, compute, clock, RealTime(1.0, s * 1e6))
    for k, wait in enumerate(_waits(clock.log), start=1):
        d = T0 + k * H
        end, rest = wait[0], wait[1:]
        assert end[0] == "read"
        sleeps = [e for e in rest if e[0] == "sleep"]
        if d - end[1] > s:
            assert len(sleeps) == 1 and sleeps[0][1] + sleeps[0][2] == pytest.approx(d - s)
            assert rest[0][0] == "sleep"
            rest = rest[1:]
        else:
            assert sleeps == []  # the tick ended inside the window: spin only
        times = [e[1] for e in rest]
        assert all(d - s - 1e-12 <= t < d for t in times[:-1]) and times
        assert d <= times[-1] < d + r + 1e-12
    lat = np.array(busy.starts[1:]) - r - (T0 + np.arange(1, n) * H)  # the reading took r
    assert lat.min() >= -1e-12 and lat.max() < r + 1e-12
    assert pacing.report()["lateness_us"]["max"] < 1.0 + 1e-6


def test_without_spin_a_wait_only_sleeps():
    clock = Clock(read=1e-6)
    paced(50, lambda k: 100e-6, clock)
    for wait in _waits(clock.log):
        assert [e[0] for e in wait] == ["read", "sleep", "read"]


def _args(*flags):
    return _parser().parse_args(["run", str(EXP_A), *flags])


def test_the_realtime_flags_parse():
    assert _realtime(_args()) is False
    assert _realtime(_args("--realtime")) == RealTime(1.0, 0.0)
    assert _realtime(_args("--realtime", "--realtime-factor", "2", "--spin-us", "300")) \
        == RealTime(2.0, 300.0)
    assert _realtime(_args("--realtime", "--realtime-factor", "0.25")).factor == 0.25


@pytest.mark.parametrize("flags, fragment", [
    (["--realtime", "--realtime-factor", "0"], "--realtime-factor: expected a number in [1e-06"),
    (["--realtime", "--realtime-factor", "1e-300"], "--realtime-factor: expected"),
    (["--realtime", "--realtime-factor", "-2"], "--realtime-factor: expected"),
    (["--realtime", "--realtime-factor", "nan"], "--realtime-factor: expected"),
    (["--realtime", "--realtime-factor", "fast"], "got 'fast'"),
    (["--realtime", "--spin-us", "-1"], "--spin-us: expected a number of microseconds"),
    (["--realtime", "--spin-us", "inf"], "--spin-us: expected"),
    (["--realtime-factor", "2"], "--realtime-factor needs --realtime"),
    (["--spin-us", "100"], "--spin-us needs --realtime"),
])
def test_bad_realtime_flags_are_refused_in_one_line(flags, fragment, capsys, tmp_path):
    out = tmp_path / "out"
    code = main(["run", str(EXP_A), *flags, "--out", str(out), "--no-progress"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and fragment in err[0], err
    assert not out.exists()


def test_a_short_paced_run_stores_and_prints_the_figures(tmp_path, capsys):
    out = tmp_path / "r"
    code = main(["run", str(EXP_A), "--mode", "ac", "--set", "simulation.stop_time=0.2",
                 "--realtime", "--realtime-factor", "4", "--spin-us", "100", "--out",
                 str(out), "--no-progress", "--no-plots"])
    assert code == 0
    r = json.loads((out / "summary.json").read_text())["realtime"]
    assert r["ticks"] == 200 and (r["factor"], r["spin_us"]) == (4.0, 100.0)
    assert set(r["lateness_us"]) == {"p50", "p99", "max"}
    assert all(math.isfinite(v) and v >= 0 for v in r["lateness_us"].values())
    assert {"late_ticks", "behind_ticks", "jitter_us_median", "jitter_us_p99",
            "jitter_us_max", "rtf_total", "rtf_rolling", "rtf_window_s"} <= set(r)
    line = next(ln for ln in capsys.readouterr().out.splitlines()
                if ln.startswith("real time"))
    assert "lateness p50" in line and "total" in line and "over the last" in line


def test_every_realtime_key_is_explained():
    from orchestrator.run_notes import REALTIME

    done, busy, pacing = paced(10, lambda k: 0.0, Clock())
    assert set(pacing.report()) == set(REALTIME)


def test_the_run_page_shows_a_paced_runs_figures_by_name(tmp_path):
    from orchestrator.plots import plot_run
    from orchestrator.run_notes import REALTIME

    out = tmp_path / "r"
    assert main(["run", str(EXP_A), "--mode", "ac", "--set", "simulation.stop_time=0.05",
                 "--realtime", "--realtime-factor", "4", "--out", str(out),
                 "--no-progress", "--no-plots"]) == 0
    plot_run(out)
    page = (out / "index.html").read_text()
    assert "Real time (--realtime)" in page
    for key, (name, _) in REALTIME.items():
        assert f"<code>{key}</code>" in page and name in page
