"""The components Duet builds as native FMUs, and ``duet build-fmus --native``.

``LAWS`` maps a component kind to the function (``module:function``) that returns its
:class:`~fmu.native.spec.NativeLaw`, made from the same casadi Functions the in-process
component steps with, so an FMU and the component cannot drift apart. The plant stays a
Python FMU (DART has no C export here).
"""

from __future__ import annotations

import importlib
from pathlib import Path

from .build import build_native_fmus_of
from .spec import NativeLaw

_ROOT = Path(__file__).resolve().parents[2]
DEFAULT_OUT = {2: _ROOT / "build" / "fmus" / "native-fmi2",
               3: _ROOT / "build" / "fmus" / "native-fmi3"}

#: kind -> "module:function" returning its NativeLaw
LAWS: dict[str, str] = {
    "reference": "fmu.native.laws:reference_law",
    "observer": "fmu.native.laws:observer_law",
    "admittance": "fmu.native.laws:admittance_law",
    "mpc": "fmu.native.qp_laws:mpc_law",
    "contact_qp": "fmu.native.qp_laws:contact_qp_law",
    "empc": "fmu.native.empc_law:empc_law",
}


def native_law(kind: str) -> NativeLaw:
    """The NativeLaw of a component kind (ValueError naming the kinds there are)."""
    if kind not in LAWS:
        raise ValueError(f"no native FMU of component kind {kind!r}; there are: "
                         f"{', '.join(LAWS) or 'none'}")
    module, _, func = LAWS[kind].partition(":")
    return getattr(importlib.import_module(module), func)()


def build_native_fmus(version=2, out: Path | None = None, kinds=None, force: bool = False,
                      log=print) -> list[Path]:
    """Build (or keep, when up to date) ``out/KIND.fmu`` for each kind; default all.
    ``version`` is 2, 3 or a sequence of both (then each in its default folder, ``out``
    None): everything is compiled in one parallel build (fmu.native.build)."""
    versions = [version] if isinstance(version, int) else list(version)
    for v in versions:
        if v not in (2, 3):
            raise ValueError(f"--fmi must be 2 or 3, got {v!r}")
    if out is not None and len(versions) > 1:
        raise ValueError("one output folder needs exactly one FMI version")
    kinds = list(kinds or LAWS)
    laws = [native_law(k) for k in kinds]  # every kind checked before anything is built
    for kind, law in zip(kinds, laws, strict=True):
        if law.name != kind:
            raise ValueError(f"native law of {kind!r} is named {law.name!r}: the FMU's file "
                             "must be named after its kind")
    items = [(law, v, Path(out or DEFAULT_OUT[v])) for v in versions for law in laws]
    stamps = [_stamp(d / f"{law.name}.fmu") for law, _v, d in items]
    paths = build_native_fmus_of(items, force=force)
    for path, stamp in zip(paths, stamps, strict=True):
        log(("kept " if stamp is not None and _stamp(path) == stamp else "built ") + str(path))
    return paths


def _stamp(path: Path) -> int | None:
    return path.stat().st_mtime_ns if path.exists() else None
