"""A batch's rows, one per job, and the one vocabulary of their ``status``.

A row is a dictionary, its keys in this order: the job's own fields (what identifies it to
the reader: a sweep point's index, mode, values and seed; a reproduction run's name and
group), ``worker`` (``host:pid`` of the process that ran it), what the job reads of its run
(a sweep's metrics, the report's figures), then ``status``, ``error`` (empty when completed),
``traceback`` when Python raised, and ``wall_s`` (the job's wall time, s).

A key the job's fields already hold keeps its place when filled in (a sweep puts
``worker`` and its metrics among its fields, so that every row, run or failed, has the same
columns in the same order).
"""

from __future__ import annotations

import math

#: a row's status is one of the run summary's (orchestrator.run_notes): completed (the run
#: ended as the job expected), failed (it did not: a component failed, a timeout, a worker
#: that died, ...), interrupted (a signal stopped it; in this process the batch stops too)
from ..run_notes import COMPLETED, FAILED, INTERRUPTED, STATUSES  # noqa: F401


def failed_row(fields: dict, error: str) -> dict:
    """The row of a job that left no row of its own (its worker died): failed, ``error``."""
    return {**fields, "worker": fields.get("worker", ""), "status": FAILED, "error": error,
            "wall_s": math.nan}


def counts(rows) -> dict[str, int]:
    """How many rows have each status (every status of the vocabulary, 0 when none)."""
    n = dict.fromkeys(STATUSES, 0)
    for r in rows:
        n[r["status"]] = n.get(r["status"], 0) + 1
    return n
