"""The components Duet builds as native FMUs, and ``duet build-fmus --native``.

``LAWS`` maps a component kind to the function (``module:function``) that returns its
:class:`~fmu.native.spec.NativeLaw`, made from the same casadi Functions the in-process
component steps with, so an FMU and the component cannot drift apart. The plant stays a
Python FMU (DART has no C export here).
"""

from __future__ import annotations

import importlib
from pathlib import Path

from .build import build_native_fmu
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
}


def native_law(kind: str) -> NativeLaw:
    """The NativeLaw of a component kind (ValueError naming the kinds there are)."""
    if kind not in LAWS:
        raise ValueError(f"no native FMU of component kind {kind!r}; there are: "
                         f"{', '.join(LAWS) or 'none'}")
    module, _, func = LAWS[kind].partition(":")
    return getattr(importlib.import_module(module), func)()


def build_native_fmus(version: int = 2, out: Path | None = None, kinds=None,
                      force: bool = False, log=print) -> list[Path]:
    """Build (or keep, when up to date) ``out/KIND.fmu`` for each kind; default all."""
    if version not in (2, 3):
        raise ValueError(f"--fmi must be 2 or 3, got {version!r}")
    kinds = list(kinds or LAWS)
    laws = [native_law(k) for k in kinds]  # every kind checked before anything is built
    out = Path(out or DEFAULT_OUT[version])
    paths = []
    for kind, law in zip(kinds, laws, strict=True):
        if law.name != kind:
            raise ValueError(f"native law of {kind!r} is named {law.name!r}: the FMU's file "
                             "must be named after its kind")
        target = out / f"{kind}.fmu"
        stamp = target.stat().st_mtime_ns if target.exists() else None
        path = build_native_fmu(law, version, out, force=force)
        log(("kept " if stamp is not None and path.stat().st_mtime_ns == stamp
             else "built ") + str(path))
        paths.append(path)
    return paths
