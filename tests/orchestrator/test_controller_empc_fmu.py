"""controller_empc.fmu under libcosim: experiment A with the plant's Python FMU and the whole
EMPC controller (reference, observer, EMPC, admittance) as one native FMU gives Duet's
in-process run of mode empc_neso_ac (2 s: squeeze, lift, the first second of transport).
The native EMPC differs from the in-process one at rounding level (its readings within
3.6e-9 N on recorded inputs: README), so the bound is looser than controller.fmu's 1e-9."""

from __future__ import annotations

from pathlib import Path

import pytest

from fmu.native.controller import build_controller_fmus
from orchestrator.config import load
from orchestrator.run import run

from ..conftest import locked, shared_folder
from .controller_system import PLANT, write_system
from .libcosim_run import run_osp
from .test_controller_fmu import _signals, worst_relative

EXPERIMENT_A = Path(__file__).resolve().parents[2] / "configs" / "experiment_a.toml"
STOP = 2.0
MODE = "empc_neso_ac"
RELATIVE = 5e-9  # of each plant signal vector's peak; observed: 6.6e-10 (box_twist)


@pytest.fixture(scope="module")
def both(fmus, tmp_path_factory):
    """(Duet's in-process run: names, values; libcosim's: {name: values})."""
    root = shared_folder(tmp_path_factory, "controller_empc_fmu")
    with locked(root):
        fmu = build_controller_fmus(2, root / "fmi2", log=lambda *_: None,
                                    names=("controller_empc",))[0]
    cfg = load(EXPERIMENT_A, MODE, [f"simulation.stop_time={STOP}"])
    out = tmp_path_factory.mktemp("duet_empc")
    run(cfg, out, progress=False)
    names, values = _signals(out)
    folder = tmp_path_factory.mktemp("osp_empc")
    write_system(cfg, fmus[2] / "plant.fmu", fmu, folder)
    watched = [n for n in names if n.startswith(f"{PLANT}.")]
    got = run_osp(folder, None, 0.001, watched, record_every=10)
    return names, values, got


def test_the_plant_under_libcosim_follows_duets_in_process_empc_run(both):
    names, values, got = both
    assert got["time"][-1] == STOP
    worst, where, n = worst_relative(names, values, got)
    assert n >= 70 and worst <= RELATIVE, (where, worst)
    assert got["plant.dropped"][-1] == 0 and got["plant.box_pos[3]"][-1] > 0.31
