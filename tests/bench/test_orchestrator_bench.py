"""bench/orchestrator.py as a user runs it: this tree's master against a commit's (here
HEAD's, extracted with git archive), every row printed with both figures and their ratio
(timings, so their values are not asserted; that each is a positive number is)."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
ROW = re.compile(r"^(6 trivial components, untimed|6 trivial components, timed|master's own "
                 r"cost).*?(\d+\.\d)\s+(\d+\.\d)\s+(\d+\.\d\d)$", re.MULTILINE)


def test_orchestrator_bench_prints_both_masters_side_by_side():
    p = subprocess.run([sys.executable, str(ROOT / "bench" / "orchestrator.py"), "--against",
                        "HEAD", "--rounds", "1", "--seconds", "0.2", "--rtf-seconds", "0.2"],
                       capture_output=True, text=True, cwd=ROOT, timeout=600)
    assert p.returncode == 0, p.stderr
    rows = ROW.findall(p.stdout)
    assert [r[0] for r in rows] == ["6 trivial components, untimed",
                                    "6 trivial components, timed", "master's own cost"]
    for _label, before, now, ratio in rows:
        assert float(before) > 0 and float(now) > 0
        assert abs(float(ratio) - float(now) / float(before)) < 0.1  # (rounded figures)
    assert "real-time factor" in p.stdout and "box held: True" in p.stdout
