"""The one signal-handling helper (orchestrator.signals): noted, raised, ignored for a
worker, and the alarm of a job's timeout. Each case runs in a child process whose signals
start at their defaults (under nohup the suite's SIGHUP arrives ignored, and an ignored
signal stays ignored, as it should)."""

import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from orchestrator import signals

ROOT = Path(__file__).resolve().parents[2]


def _default_signals():
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        signal.signal(sig, signal.SIG_DFL)


def _child(code: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True,
                          text=True, timeout=60, preexec_fn=_default_signals)


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM, signal.SIGHUP])
def test_a_noted_signal_is_only_listed_and_the_handler_before_comes_back(sig):
    done = _child(f"""
import os, signal
from orchestrator.signals import noting
before, noted = signal.getsignal({int(sig)}), []
with noting(noted):
    os.kill(os.getpid(), {int(sig)})
    os.kill(os.getpid(), {int(sig)})
print(noted, signal.getsignal({int(sig)}) is before, flush=True)
os.kill(os.getpid(), {int(sig)})  # Python's own handling again: the process ends
print("not reached")
""")
    assert done.stdout.split("\n")[0] == f"[{int(sig)}, {int(sig)}] True"
    assert "not reached" not in done.stdout
    # killed by the signal (SIGINT: Python's KeyboardInterrupt, which exits the same way)
    assert done.returncode == -int(sig)


def test_a_raised_signal_is_interrupted_with_the_shells_exit_code():
    done = _child("""
import os, signal
from orchestrator.signals import Interrupted, exit_code, raising
try:
    with raising():
        os.kill(os.getpid(), signal.SIGTERM)
except Interrupted as exc:
    print(exc, exc.signum, exit_code(exc.signum))
""")
    assert done.stdout.split() == ["SIGTERM", "15", "143"]  # 128 + 15, as a shell reports


def test_an_ignored_signal_stays_ignored():
    done = _child("""
import os, signal
from orchestrator.signals import noting
signal.signal(signal.SIGHUP, signal.SIG_IGN)
noted = []
with noting(noted):
    os.kill(os.getpid(), signal.SIGHUP)
print(noted)
""")
    assert done.stdout.strip() == "[]" and done.returncode == 0


def test_a_worker_leaves_ctrl_c_and_hang_up_to_its_parent():
    done = _child("""
import os, signal
from orchestrator.signals import leave_to_parent
leave_to_parent()
os.kill(os.getpid(), signal.SIGINT)
os.kill(os.getpid(), signal.SIGHUP)
print("alive")
os.kill(os.getpid(), signal.SIGTERM)
""")
    assert done.stdout.strip() == "alive" and done.returncode == -signal.SIGTERM


class Late(Exception):
    pass


def test_the_alarm_ends_a_block_that_would_never_end_and_leaves_no_timer():
    before = signal.getsignal(signal.SIGALRM)
    with pytest.raises(Late), signals.alarm(0.2, Late):
        while True:
            time.sleep(0.01)
    with signals.alarm(60.0, Late):
        pass  # a block that ends in time: no exception
    assert signal.getitimer(signal.ITIMER_REAL) == (0.0, 0.0)  # and the timer is off after it
    assert signal.getsignal(signal.SIGALRM) is before
    with signals.alarm(None, Late):
        assert signal.getitimer(signal.ITIMER_REAL) == (0.0, 0.0)  # no timeout: no timer


def test_signal_names_and_numbers_are_the_systems():
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        assert signals.signal_name(int(sig)) == sig.name
        assert signals.signal_number(sig.name) == int(sig)
