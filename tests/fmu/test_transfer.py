"""Value transfer of the FMUs (issue 14): the importer's one set of all inputs and one get of
all outputs per step, any other selection of value references scalar by scalar; outputs
through the adapter bit for bit those of the in-process component, in arrays that stay
as they were given."""

import numpy as np
import pytest

from fixtures.fmi_host import Host
from fmu.components import BUILTIN
from fmu.importer import FMUComponent


def _inputs(comp, k: int) -> dict:
    """Each input's start plus a small wave (a pose's quaternion left as it is)."""
    out = {}
    for i, v in enumerate(comp.of("input")):
        x = v.start_value() + 1e-2 * np.sin(0.05 * k + 0.7 * i + np.arange(v.size))
        if v.name.startswith("box_pose"):
            x[3:] = v.start_value()[3:]
        out[v.name] = x
    return out


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("kind", ["reference", "observer", "admittance"])
def test_the_fmu_gives_the_in_process_outputs_bit_for_bit_and_never_rewrites_them(
        fmus, version, kind):
    comp = BUILTIN[kind]()
    fmu = FMUComponent(fmus[version] / f"{kind}.fmu", kind)
    for c in (comp, fmu):
        c.setup({})
        c.initialize()
    h, kept = 1e-3, []
    for k in range(40):
        inputs = _inputs(comp, k)
        for c in (comp, fmu):
            c.set_inputs(inputs)
            c.do_step(k * h, h)
        mine = {n: np.array(x) for n, x in comp.get_outputs().items()}
        theirs = fmu.get_outputs()
        assert sorted(theirs) == sorted(mine)
        for n in mine:
            assert theirs[n].tobytes() == mine[n].tobytes(), (k, n)
        kept.append((mine, theirs))
    fmu.terminate()
    for mine, theirs in kept:  # a later step wrote into no array an earlier one gave
        assert all(theirs[n].tobytes() == mine[n].tobytes() for n in mine)


def _in_quaternion(name: str) -> bool:
    return name.startswith("box_pose[") and int(name[9:-1]) > 3


def _set_reals(host: Host, names: list, values: list) -> None:
    vrs = [host.vr[n] for n in names]
    (host.fmu.setReal if host.version == 2 else host.fmu.setFloat64)(vrs, values)


@pytest.mark.parametrize("version", [2, 3])
def test_inputs_set_one_by_one_or_all_at_once_step_alike_and_any_get_reads_its_scalars(
        fmus, version):
    """From a bare fmpy host: instance A takes the inputs in one call in the model
    description's order (the slave's whole-list path), B one scalar at a time backwards;
    both give the same outputs. A get of outputs, inputs and a parameter, shuffled, reads
    each scalar where the whole-list get and the set put it."""
    path = fmus[version] / "observer.fmu"
    a, b = Host(path, "a"), Host(path, "b")
    for host in (a, b):
        host.initialize()
    ins = [v.name for v in a.md.modelVariables if v.causality == "input"]
    outs = [v.name for v in a.md.modelVariables if v.causality == "output"]
    rng = np.random.default_rng(5)
    for k in range(5):
        values = [float(v.start) + (0.0 if _in_quaternion(v.name) else 1e-2 * np.sin(k + i))
                  for i, v in enumerate(a.md.modelVariables) if v.causality == "input"]
        _set_reals(a, ins, values)
        for n, x in reversed(list(zip(ins, values, strict=True))):
            _set_reals(b, [n], [x])
        for host in (a, b):
            host.step(k * 1e-3, 1e-3)
        full = a.get(outs)
        assert full == b.get(outs)
        known = dict(zip(outs, full, strict=True)) | dict(zip(ins, values, strict=True))
        known["release_height"] = 0.005
        names = list(known)
        rng.shuffle(names)
        assert a.get(names) == [known[n] for n in names]
    for host in (a, b):
        host.free()
