"""Run an exported system with libcosim (libcosimpy), the independent master, for the tests
that compare its runs with Duet's.

``run_osp(path, stop_time, base_step, signals, record_every)`` loads
``OspSystemStructure.xml`` from a folder, or an SSP archive (``.ssp``, whose own annotation
gives the algorithm), steps libcosim's fixed-step algorithm ``record_every`` base steps at a
time to ``stop_time`` (None: the system's own, OSP ``EndTime`` or the SSD default
experiment's ``stopTime``, as ``duet export`` writes them) and returns the
recorded real scalars (``"simulator.scalar"`` -> array, with ``"time"``), from
t = record_every base steps on (libcosim initializes on its first step). libcosim keeps
time in integer nanoseconds; the times returned are those nanoseconds / 1e9.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np


def system_stop_time(folder: str | Path) -> float | None:
    """The stop time an exported system states (None when it states none)."""
    import xml.etree.ElementTree as ET
    import zipfile

    if str(folder).endswith(".ssp"):
        with zipfile.ZipFile(folder) as z:
            root = ET.fromstring(z.read("SystemStructure.ssd"))
        found = [e.get("stopTime") for e in root if e.tag.endswith("}DefaultExperiment")]
    else:
        root = ET.parse(Path(folder) / "OspSystemStructure.xml").getroot()
        found = [e.text for e in root if e.tag.endswith("}EndTime")]
    return float(found[0]) if found and found[0] is not None else None


def run_osp(folder: str | Path, stop_time: float | None, base_step: float, signals: list[str],
            record_every: int = 1) -> dict[str, np.ndarray]:
    """Run the OSP system in ``folder`` (or the SSP archive ``folder``) to ``stop_time``."""
    if stop_time is None:
        stop_time = system_stop_time(folder)
        if stop_time is None:
            raise ValueError(f"{folder}: the system states no stop time; give one")
    from libcosimpy._internal import get_last_error_message
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    log_output_level(CosimLogLevel.ERROR)
    try:
        if str(folder).endswith(".ssp"):
            ex = CosimExecution.from_ssp_file(str(folder))
        else:
            ex = CosimExecution.from_osp_config_file(str(folder))
    except AssertionError:  # libcosimpy reports a failed load this way
        raise RuntimeError(f"libcosim could not load {folder}: "
                           f"{get_last_error_message()}") from None
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    refs = {}
    for sig in signals:
        sim, scalar = sig.split(".", 1)
        idx = ex.slave_index_from_instance_name(sim)
        names = {v.name.decode(): v.reference for v in ex.slave_variables(idx)}
        if scalar not in names:
            raise KeyError(f"libcosim: {sim} has no variable {scalar!r}")
        refs[sig] = (idx, names[scalar])
    base_ns = round(base_step * 1e9)
    n_rec = round(stop_time / base_step) // record_every
    # libcosim initializes on the first step, so the first sample is after record_every.
    out = {"time": np.zeros(n_rec), **{s: np.zeros(n_rec) for s in signals}}
    for k in range(n_rec):
        t_ns = (k + 1) * record_every * base_ns
        if not ex.simulate_until(t_ns):
            raise RuntimeError(f"libcosim stopped before t = {t_ns / 1e9} s")
        out["time"][k] = t_ns / 1e9
        for sig, (idx, vr) in refs.items():
            out[sig][k] = obs.last_real_values(idx, [vr])[0]
    return out
