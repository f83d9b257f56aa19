"""FMU benchmark: what the FMU path costs, side by side in one process.

1. Per call (set inputs + doStep + get outputs) of each component of experiment A (mode
   mpc_neso_ac) on the inputs it was given in a short in-process run (recorded, then replayed
   in the same order), three sides alternated call by call, the first side rotating:
   the in-process component, its FMI 2 FMU through the orchestrator's adapter
   (fmu.importer.FMUComponent), and a trivial pythonfmu FMU with the same real inputs and
   outputs (same structured names) whose do_step does nothing, through the same adapter:
   the floor of pythonfmu + fmpy. FMU call overhead = FMU call - in-process call (medians);
   ``fmu_overhead_per_trivial`` = overhead / trivial call, largest over the 1 kHz
   components. A fourth side, ``floor_call_us``, is the same trivial FMU with pythonfmu's
   per-scalar dispatch replaced by one that takes and gives whole lists (set_real keeps
   nothing, get_real returns one list made at start): what pythonfmu's C++ wrapper, ctypes
   and the adapter cost with no Python work in the slave. The FMU's outputs are compared
   with the in-process ones, bit for bit.
2. The closed-loop tick: experiment A all in-process against all FMI 2 FMUs (and FMI 3 with
   ``--fmi3``), runs alternated, wall time per 1 ms tick.
3. Native FMUs (``--native DIR``, default build/fmus/native-fmi2, from ``duet build-fmus
   --native``): each one's call against its Python FMU's, both through the adapter,
   alternated call by call (``native_call_us``, ``native_per_python``), and experiment A
   with the native controller and the in-process plant against all in-process, the two
   masters alternated tick by tick (``native_closed_loop_per_inprocess``). The C host's
   own call times: ``bench/native_fmu.py``.

``python bench/fmu.py [--json] [--record S] [--seconds S] [--repeat N] [--fmus DIR2]
[--fmi3 DIR3]`` (FMUs from ``duet build-fmus``). ``--json`` prints one JSON object and
nothing else on stdout.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import sys
import tempfile
import time
from pathlib import Path

import _path  # noqa: F401  (must come first: keeps this folder from shadowing packages)

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))  # this tree's packages, not those of an installed checkout

import numpy as np  # noqa: E402

from fmu.components import BUILTIN  # noqa: E402
from fmu.export.slave import scalars  # noqa: E402
from fmu.importer import FMUComponent, exit_now  # noqa: E402
from orchestrator.config import load  # noqa: E402
from orchestrator.run import run  # noqa: E402

CONFIG = ROOT / "configs" / "experiment_a.toml"
KINDS = ("reference", "observer", "admittance", "plant", "mpc", "contact_qp")
FAST = ("reference", "observer", "admittance", "plant")  # the 1 kHz components

_TRIVIAL = '''"""A trivial FMU: {kind}'s real inputs and outputs, a do_step that does nothing."""

from pythonfmu import Fmi2Causality, Fmi2Slave, Real

_KEEP = [globals()]  # pythonfmu 0.7 drops a reference to this namespace per instance
INPUTS = {inputs!r}
OUTPUTS = {outputs!r}


class {cls}(Fmi2Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.v = [0.0] * (len(INPUTS) + len(OUTPUTS))
        for vr, name in enumerate(INPUTS + OUTPUTS):
            kw = dict(getter=lambda vr=vr: self.v[vr])
            if vr < len(INPUTS):
                kw["setter"] = lambda x, vr=vr: self.v.__setitem__(vr, x)
            self.register_variable(Real(name, causality=Fmi2Causality.input
                                        if vr < len(INPUTS) else Fmi2Causality.output, **kw))

    def do_step(self, current_time, step_size):
        return True
{floor}'''

_FLOOR = '''
    def set_real(self, vrs, values):
        pass

    def get_real(self, vrs):
        return self.v[len(INPUTS):]
'''


def trivial_fmu(kind: str, folder: Path, floor: bool = False) -> Path:
    """Build the trivial pythonfmu FMU of ``kind`` (or its floor variant, module docstring)
    into ``folder``."""
    from pythonfmu import FmuBuilder

    sc = scalars(kind)
    cls = f"{'floor' if floor else 'trivial'}_{kind}"
    script = folder / f"{cls}.py"
    script.write_text(_TRIVIAL.format(
        kind=kind, cls=cls, inputs=[s.name for s in sc if s.causality == "input"],
        outputs=[s.name for s in sc if s.causality == "output"],
        floor=_FLOOR if floor else ""))
    with contextlib.redirect_stdout(io.StringIO()):
        path = FmuBuilder.build_FMU(script, dest=folder)
    sys.modules.pop(cls, None)  # the builder imported the script
    return Path(path)


def record(seconds: float) -> dict:
    """Each component's parameters and its (t, h, inputs) per step in experiment A."""
    rec = {k: {"params": None, "calls": []} for k in KINDS}
    saved = {}
    for kind in KINDS:
        cls = BUILTIN[kind]
        saved[kind] = (cls.setup, cls.do_step)
        cls.setup = _recording_setup(cls.setup, rec[kind])
        cls.do_step = _recording_step(cls.do_step, rec[kind])
    try:
        experiment(seconds, None)
    finally:
        for kind, (setup, step) in saved.items():
            BUILTIN[kind].setup, BUILTIN[kind].do_step = setup, step
    return rec


def _recording_setup(setup, into: dict):
    """``setup`` that also keeps the parameters it was given."""
    def wrapped(self, parameters=None):
        into["params"] = dict(parameters or {})
        return setup(self, parameters)
    return wrapped


def _recording_step(step, into: dict):
    """``do_step`` that also keeps (t, h, a copy of the inputs)."""
    def wrapped(self, t, h):
        into["calls"].append((t, h, {k: np.array(v, float) for k, v in self.inputs.items()}))
        return step(self, t, h)
    return wrapped


def one_call(comp, t: float, h: float, inputs: dict) -> tuple[float, dict]:
    """Wall time (s) of set_inputs + do_step + get_outputs, and the outputs."""
    t0 = time.perf_counter()
    comp.set_inputs(inputs)
    comp.do_step(t, h)
    out = comp.get_outputs()
    return time.perf_counter() - t0, out


def side_by_side(kind: str, rec: dict, fmu_path: Path, trivial: Path, floor: Path) -> dict:
    """Per-call times (us) of the four sides, alternated call by call (module docstring)."""
    sides = (BUILTIN[kind](), FMUComponent(fmu_path, kind),
             FMUComponent(trivial, f"trivial_{kind}"), FMUComponent(floor, f"floor_{kind}"))
    for c, p in zip(sides, (rec["params"], rec["params"], {}, {}), strict=True):
        c.setup(p)
        c.initialize()
    n = len(sides)
    times = np.empty((len(rec["calls"]), n))
    identical = True
    for k, (t, h, inputs) in enumerate(rec["calls"]):
        outs = [None] * n
        for j in range(n):
            i = (k + j) % n
            times[k, i], outs[i] = one_call(sides[i], t, h, inputs)
        identical &= all(np.array_equal(outs[0][n], outs[1][n], equal_nan=True)
                         for n in outs[0])
    for c in sides:
        c.terminate()
    med = np.median(times, axis=0) * 1e6
    return {"inprocess": med[0], "fmu": med[1], "trivial": med[2], "floor": med[3],
            "calls": len(times),
            "identical": bool(identical),
            "overhead": float(np.median(times[:, 1] - times[:, 0]) * 1e6)}


def experiment(seconds: float, fmu_dir: Path | None) -> dict:
    """Experiment A for ``seconds`` (all in-process, or all FMUs of ``fmu_dir``)."""
    cfg = load(CONFIG, overrides=[f"simulation.stop_time={seconds}"], fmu_dir=fmu_dir)
    with tempfile.TemporaryDirectory() as d:
        return run(cfg, d, progress=False)


def closed_loop(seconds: float, dirs: dict, repeat: int) -> dict:
    """Wall time per tick (us, median over ``repeat`` alternated runs) of each side."""
    ticks = round(seconds / 1e-3)
    walls: dict[str, list] = {"in-process": [], **{v: [] for v in dirs}}
    for _ in range(repeat):
        walls["in-process"].append(experiment(seconds, None)["wall_s"])
        for v, d in dirs.items():
            walls[v].append(experiment(seconds, d)["wall_s"])
    return {k: float(np.median(w)) / ticks * 1e6 for k, w in walls.items()}


def native_vs_python(kind: str, rec: dict, python_fmu: Path, native_fmu: Path) -> dict:
    """Per-call times (us) of a component's Python FMU and its native FMU, both through the
    adapter, alternated call by call on the recorded inputs; outputs compared."""
    sides = (FMUComponent(python_fmu, kind), FMUComponent(native_fmu, f"native_{kind}"))
    for c in sides:
        c.setup(rec["params"])
        c.initialize()
    times = np.empty((len(rec["calls"]), 2))
    worst = 0.0
    for k, (t, h, inputs) in enumerate(rec["calls"]):
        outs = [None, None]
        for j in range(2):
            i = (k + j) % 2
            times[k, i], outs[i] = one_call(sides[i], t, h, inputs)
        worst = max([worst] + [float(np.max(np.abs(outs[0][n] - outs[1][n]), initial=0.0))
                               for n in outs[0]])
    for c in sides:
        c.terminate()
    med = np.median(times, axis=0) * 1e6
    return {"python": float(med[0]), "native": float(med[1]), "max_difference": worst}


def native_closed_loop(seconds: float, native_dir: Path) -> dict:
    """Experiment A in-process and with the native controller (plant in-process), the two
    masters alternated tick by tick: median tick (us) of each."""
    from orchestrator.run import build_master

    masters = []
    for d in (None, native_dir):
        cfg = load(CONFIG, overrides=[f"simulation.stop_time={seconds}"], fmu_dir=d)
        m = build_master(cfg)
        m.initialize()
        masters.append(m)
    n = round(seconds / 1e-3)
    ticks = np.empty((n, 2))
    for k in range(n):
        for j, m in enumerate(masters):
            t0 = time.perf_counter()
            m.step_tick()
            ticks[k, j] = time.perf_counter() - t0
    held = [bool(m.visible("plant", "dropped")[0] == 0) for m in masters]
    for m in masters:
        m.terminate()
    med = np.median(ticks, axis=0) * 1e6
    return {"inprocess_tick_us": float(med[0]), "native_tick_us": float(med[1]),
            "held": held}


def native_figures(args, rec: dict) -> dict:
    """The native FMUs' figures (issue 15): call times against the Python FMUs and the
    closed loop with the native controller."""
    kinds = [k for k in KINDS if (args.native / f"{k}.fmu").exists()]
    if not kinds:
        return {}
    rows = {k: native_vs_python(k, rec[k], args.fmus / f"{k}.fmu", args.native / f"{k}.fmu")
            for k in kinds}
    loop = native_closed_loop(args.seconds, args.native)
    return {
        "native_call_us": {k: r["native"] for k, r in rows.items()},
        "python_fmu_call_us": {k: r["python"] for k, r in rows.items()},
        "native_per_python": {k: r["native"] / r["python"] for k, r in rows.items()},
        "native_max_difference": {k: r["max_difference"] for k, r in rows.items()},
        "native_closed_loop": loop,
        "native_closed_loop_per_inprocess": loop["native_tick_us"] / loop["inprocess_tick_us"],
    }


def figures(args) -> dict:
    """Every figure of the benchmark (module docstring)."""
    dirs = {"FMI 2": args.fmus, **({"FMI 3": args.fmi3} if args.fmi3 else {})}
    rec = record(args.record)
    rows = {}
    with tempfile.TemporaryDirectory(prefix="duet_bench_") as tmp:
        for kind in KINDS:
            folder = Path(tmp) / kind
            folder.mkdir()
            rows[kind] = side_by_side(kind, rec[kind], args.fmus / f"{kind}.fmu",
                                      trivial_fmu(kind, folder),
                                      trivial_fmu(kind, folder, floor=True))
        tick = closed_loop(args.seconds, dirs, args.repeat)
    over = {k: r["overhead"] for k, r in rows.items()}
    triv = {k: r["trivial"] for k, r in rows.items()}
    return {
        "fmu_call_overhead_us": over,
        "trivial_pythonfmu_call_us": triv,
        "fmu_overhead_per_trivial": max(over[k] / triv[k] for k in FAST),
        "floor_call_us": {k: r["floor"] for k, r in rows.items()},
        "fmu_overhead_per_floor": max(over[k] / rows[k]["floor"] for k in FAST),
        "inprocess_call_us": {k: r["inprocess"] for k, r in rows.items()},
        "fmu_call_us": {k: r["fmu"] for k, r in rows.items()},
        "calls": {k: r["calls"] for k, r in rows.items()},
        "identical_outputs": {k: r["identical"] for k, r in rows.items()},
        "closed_loop_tick_us": tick,
        "closed_loop_tick_ratio": {v: tick[v] / tick["in-process"] for v in dirs},
        **native_figures(args, rec),
    }


def table(f: dict, args) -> None:
    """The figures as a readable table."""
    print(f"per call: set inputs + doStep + get outputs (us, medians; FMI 2; inputs of "
          f"{args.record:g} s of experiment A, sides alternated call by call)")
    print(f"{'component':<12}{'calls':>6}{'in-proc':>9}{'FMU':>9}{'overhead':>10}"
          f"{'trivial':>9}{'ovh/triv':>10}{'floor':>7}{'ovh/floor':>10}  same outputs")
    for k in KINDS:
        o, t = f["fmu_call_overhead_us"][k], f["trivial_pythonfmu_call_us"][k]
        fl = f["floor_call_us"][k]
        print(f"{k:<12}{f['calls'][k]:>6}{f['inprocess_call_us'][k]:>9.1f}"
              f"{f['fmu_call_us'][k]:>9.1f}{o:>10.1f}{t:>9.1f}{o / t:>10.2f}{fl:>7.1f}"
              f"{o / fl:>10.2f}  {'bit for bit' if f['identical_outputs'][k] else 'NO'}")
    print(f"largest over the 1 kHz components: overhead / trivial "
          f"{f['fmu_overhead_per_trivial']:.2f}, overhead / floor "
          f"{f['fmu_overhead_per_floor']:.2f}")
    print(f"\nclosed-loop tick, experiment A for {args.seconds:g} s, median of {args.repeat} "
          "alternated runs (us / tick)")
    base = f["closed_loop_tick_us"]["in-process"]
    for k, v in f["closed_loop_tick_us"].items():
        print(f"{k:<12}{v:>9.0f}{v / base:>8.2f}x")
    if "native_call_us" in f:
        print("\nnative FMUs (C, FMI 2) against the Python FMUs, both through the adapter, "
              "alternated call by call (us, medians)")
        print(f"{'component':<12}{'Python FMU':>11}{'native':>9}{'ratio':>8}{'max diff':>10}")
        for k, v in f["native_call_us"].items():
            print(f"{k:<12}{f['python_fmu_call_us'][k]:>11.1f}{v:>9.1f}"
                  f"{f['native_per_python'][k]:>8.2f}{f['native_max_difference'][k]:>10.1e}")
        loop = f["native_closed_loop"]
        print(f"experiment A, native controller + in-process plant against all in-process, "
              f"alternated tick by tick: {loop['native_tick_us']:.0f} / "
              f"{loop['inprocess_tick_us']:.0f} us = "
              f"{f['native_closed_loop_per_inprocess']:.2f}x (target <= 1.2)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true", help="print one JSON object only")
    ap.add_argument("--record", type=float, default=2.0,
                    help="simulated seconds of experiment A whose inputs are replayed")
    ap.add_argument("--seconds", type=float, default=2.0, help="simulated time of each "
                    "closed-loop run")
    ap.add_argument("--repeat", type=int, default=3, help="closed-loop runs per side")
    ap.add_argument("--fmus", type=Path, default=ROOT / "build/fmus/fmi2",
                    help="folder of the FMI 2 FMUs")
    ap.add_argument("--fmi3", type=Path, help="folder of FMI 3 FMUs for the closed loop too")
    ap.add_argument("--native", type=Path, default=ROOT / "build/fmus/native-fmi2",
                    help="folder of the native FMI 2 FMUs (duet build-fmus --native)")
    args = ap.parse_args()
    if args.json:
        with contextlib.redirect_stdout(sys.stderr):
            f = figures(args)
        print(json.dumps(f, sort_keys=True))
    else:
        table(figures(args), args)


if __name__ == "__main__":
    main()
    exit_now(0)  # past pythonfmu's exit-time finalizer (fmu.importer)
