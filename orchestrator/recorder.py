"""Recording a run's signals so that whatever was computed survives a crash or a kill.

While the run goes, rows go to ``signals.arrows`` in the run folder: an Arrow IPC stream
(the schema, then one record batch per flush), each message written with a single
``os.write`` so that a killed process leaves whole messages behind (a full disk can still
leave a torn last message, which :func:`read_recording` skips). A flush happens every
``FLUSH_ROWS`` rows and at least every ``FLUSH_SECONDS`` of wall time. :meth:`Recorder.close`
assembles ``signals.parquet`` from the stream (written to a temporary name, then renamed)
and removes the stream; a run that never got there leaves the stream, which pyarrow reads
as it is: ``pyarrow.ipc.open_stream(path).read_all()``.
"""

from __future__ import annotations

import os
import re
import time
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from fmu.component import Variable, scalar_names, scalar_units

FLUSH_ROWS = 2000
FLUSH_SECONDS = 1.0
STREAM = "signals.arrows"
TABLE = "signals.parquet"


class Recorder:
    """Rows of ``time`` plus every scalar of the recorded signals, streamed to disk. Each
    column carries its unit as field metadata ``unit`` (``1``: dimensionless)."""

    def __init__(self, out: Path, signals: list[tuple[str, Variable]]):
        self.out = Path(out)
        self.signals = signals
        fields = [pa.field("time", pa.float64(), metadata={"unit": "s"})]
        for comp, var in signals:
            for n, u in zip(scalar_names(var), scalar_units(var), strict=True):
                fields.append(pa.field(f"{comp}.{n}", pa.float64(), metadata={"unit": u}))
        self.schema = pa.schema(fields)
        self.rows: list[np.ndarray] = []
        self.stream = self.out / STREAM
        self._fd = os.open(self.stream, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        os.write(self._fd, self.schema.serialize().to_pybytes())
        self._last_flush = time.monotonic()

    def add(self, t: float, master) -> None:
        vals = [np.array([t])] + [master.visible(c, v.name) for c, v in self.signals]
        self.rows.append(np.concatenate(vals))
        if len(self.rows) >= FLUSH_ROWS or time.monotonic() - self._last_flush >= FLUSH_SECONDS:
            self.flush()

    def flush(self) -> None:
        self._last_flush = time.monotonic()
        if not self.rows or self._fd is None:
            return
        block = np.vstack(self.rows)
        batch = pa.record_batch([pa.array(block[:, k]) for k in range(block.shape[1])],
                                schema=self.schema)
        os.write(self._fd, batch.serialize().to_pybytes())
        self.rows = []

    def close(self) -> Path:
        """Flush, assemble signals.parquet from the stream, remove the stream."""
        if self._fd is not None:
            self.flush()
            os.close(self._fd)
            self._fd = None
        table = read_stream(self.stream)
        tmp = self.out / (TABLE + ".tmp")
        pq.write_table(table, tmp)
        os.replace(tmp, self.out / TABLE)
        self.stream.unlink()
        return self.out / TABLE


def _wanted(names, signals) -> list[str] | None:
    """The columns of ``names`` that are ``time`` or one of ``signals`` (``comp.out``, as
    recorded or as its scalars ``comp.out[i]``); None: all."""
    if signals is None:
        return None
    want = set(signals)
    return [n for n in names if n == "time" or n in want or n.split("[")[0] in want]


def read_stream(path: Path, signals=None) -> pa.Table:
    """The whole record batches of an Arrow IPC stream (a torn last message is skipped),
    only the columns of ``signals`` when given (see :func:`read_recording`)."""
    batches = []
    with pa.ipc.open_stream(path) as reader:
        schema = reader.schema
        cols = _wanted(schema.names, signals)
        if cols is not None:
            schema = pa.schema([schema.field(c) for c in cols], metadata=schema.metadata)
        try:
            for b in reader:
                batches.append(b if cols is None else b.select(cols))
        except (pa.ArrowInvalid, OSError):
            pass  # a message cut short (full disk): keep what came before it
    return pa.Table.from_batches(batches, schema=schema)


def read_recording(run_dir: str | Path, signals=None) -> pa.Table:
    """A run's signals: signals.parquet, or the stream of a run that did not finish.

    ``signals`` (names ``comp.out``): read only ``time`` and those (their scalars' columns),
    so a plot of a few signals of a long run does not load the whole table.
    """
    run = Path(run_dir)
    if (run / TABLE).exists():
        return pq.read_table(run / TABLE, columns=_wanted(pq.read_schema(run / TABLE).names,
                                                          signals))
    if (run / STREAM).exists():
        return read_stream(run / STREAM, signals)
    raise FileNotFoundError(f"{run}: no {TABLE} or {STREAM} (is this a duet run folder?)")


def units(table: pa.Table) -> list[str]:
    """Each column's unit (from the field metadata; ``?`` where a file has none)."""
    return [(f.metadata or {}).get(b"unit", b"?").decode() for f in table.schema]


def write_csv(table: pa.Table, path: Path) -> None:
    """The signals as CSV with headers ``name [unit]``."""
    import pyarrow.csv as pacsv

    named = table.rename_columns([f"{n} [{u}]" for n, u in zip(table.column_names,
                                                             units(table), strict=True)])
    pacsv.write_csv(named, path)


def mat_name(name: str) -> str:
    """A column name as a valid MATLAB variable: ``plant.ft_l[1]`` -> ``plant_ft_l_1``."""
    v = re.sub(r"[^A-Za-z0-9_]", "_", name.replace("]", "")).strip("_")
    v = re.sub(r"_+", "_", v)
    if not v or not v[0].isalpha():
        v = "s_" + v
    return v[:63]  # MATLAB's namelengthmax


def write_mat(table: pa.Table, path: Path) -> None:
    """signals.mat (scipy.io.savemat): one column vector per signal, plus ``duet_names``,
    ``mat_names`` and ``units`` (cell arrays) that map the MATLAB names to Duet's."""
    from scipy.io import savemat

    names = [mat_name(n) for n in table.column_names]
    if len(set(names)) != len(names):
        raise ValueError("two signals map to one MATLAB name; record fewer signals")
    data = {m: table.column(n).to_numpy()[:, None] for m, n in
            zip(names, table.column_names, strict=True)}
    data["duet_names"] = np.array(table.column_names, dtype=object)[:, None]
    data["mat_names"] = np.array(names, dtype=object)[:, None]
    data["units"] = np.array(units(table), dtype=object)[:, None]
    savemat(path, data, do_compression=True)
