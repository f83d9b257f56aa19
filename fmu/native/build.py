"""Generate, compile and pack a native FMU: ``build_native_fmu(law, version, out_dir)``.

The law's casadi Function becomes ``law.c``/``law.h`` (casadi's code generator), the tables
``model.h`` (:mod:`.c_tables`); with the project's ``c/core.c`` and ``c/fmi2.c`` or
``c/fmi3.c`` and the standard FMI headers that fmpy ships they compile into one shared
library that needs only libc and libm. Each translation unit goes through the shared object
cache (:mod:`controller.ccache`): law.c, by far the largest, is the same for FMI 2 and 3 and
for every build of the same law, so it is compiled once per machine, and several FMUs built
together (:func:`build_native_fmus_of`) compile in parallel, one compiler per core. A
conic in the law returns its solver's answer even when the solver reports no optimum (as
casadi's virtual machine does with error_on_fail=False; casadi's generated code would fail
the call): the law judges the answer itself. The GUID (FMI 2) or instantiation token
(FMI 3) is a hash of all those sources, the compiler flags and the model description, so
equal content gives an equal token, and the archive is written reproducibly (sorted
entries, fixed timestamps and modes): the same law and toolchain give the same bytes.
Beside the binary and the model description the archive holds ``documentation/``: the
component's page and the licences of Duet and of the third-party code in the binary
(:func:`documentation`).
"""

from __future__ import annotations

import hashlib
import os
import shutil
import tempfile
import zipfile
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import fmpy

from controller import ccache
from controller.codegen import CFLAGS

from ..export.about import about, licence_files
from ..export.documentation import component_texts, index_html, stepping_text
from .c_tables import TOKEN_PLACEHOLDER, model_header
from .model_description import experiment, model_description
from .spec import NativeLaw

C_DIR = Path(__file__).parent / "c"
HEADERS = Path(fmpy.__file__).parent / "c-code"
#: on top of controller.codegen's flags (IEEE arithmetic as casadi's virtual machine does it)
COMPILE_FLAGS = ("-fvisibility=hidden",)
LINK_FLAGS = ("-Wl,-z,defs", "-Wl,--exclude-libs,ALL")
EXTRA_CFLAGS = COMPILE_FLAGS + LINK_FLAGS
PLATFORM = {2: "linux64", 3: "x86_64-linux"}
#: casadi's own headers and static solver libraries (a law with a daqp QP links daqp in)
CASADI_DIR = Path(ca.__file__).parent
STATIC_LIBS = {"#include <daqp/api.h>": "libdaqpstat.a"}
_DATE = (1980, 1, 1, 0, 0, 0)


def compiler() -> str:
    """The C compiler: ``$CC``, else gcc (RuntimeError when there is none)."""
    cc = shutil.which(os.environ.get("CC") or "gcc")
    if cc is None:
        raise RuntimeError("building a native FMU needs a C compiler ($CC or gcc)")
    return cc


def token_of(parts: list[bytes]) -> str:
    """A GUID-shaped SHA-256 digest of ``parts`` (each length-prefixed)."""
    h = hashlib.sha256()
    for p in parts:
        h.update(len(p).to_bytes(8, "little"))
        h.update(p)
    d = h.hexdigest()
    return f"{{{d[:8]}-{d[8:12]}-{d[12:16]}-{d[16:20]}-{d[20:32]}}}"


#: what casadi 3.8's generated conic does when its solver reports no optimum, whatever the
#: conic's error_on_fail says: return -1 (the whole step would fail)
CONIC_FAILURE = "  if (!d_qp.success) {\n    return -1;\n  }\n"


def _tolerate_conic_failures(path: Path) -> None:
    """Drop :data:`CONIC_FAILURE` from generated code: a conic returns the solver's last
    answer, as casadi's virtual machine does with error_on_fail=False, and the law decides
    from that answer whether it solved (fmu.native.qp_laws.kkt_ok)."""
    text = path.read_text()
    if CONIC_FAILURE in text:
        path.write_text(text.replace(CONIC_FAILURE, ""))


def documentation(law: NativeLaw, version: int, links_daqp: bool) -> dict[str, bytes]:
    """The FMU's ``documentation/``: index.html from the component's declarations (the
    law's own description for a law without a component, e.g. a chain) and the licences of
    Duet and of the third-party code in the binary: the FMI headers, CasADi's generated
    code, DAQP when the law solves a QP (fmu.export.about)."""
    from ..components import BUILTIN

    project = about()
    files = licence_files(project, ("casadi", f"fmi{version}") + (("daqp",) if links_daqp
                                                                   else ()))
    if law.name in BUILTIN:
        texts = component_texts(BUILTIN[law.name])
    else:
        period = None if law.period is None else law.period_value()
        texts = (law.description, "", stepping_text(
            law.period if isinstance(law.period, str) else None, period))
    page = index_html(law.name, texts, law.variables,
                      f"A native FMI {version}.0 co-simulation FMU (C, no Python: the "
                      "binary needs only libc and libm)", project,
                      {k: float(v) for k, v in experiment(law).items()},
                      sorted(Path(n).name for n in files))
    return {"documentation/index.html": page.encode(), **files}


def _sources(law: NativeLaw, version: int, work: Path) -> tuple[list[str], str, dict]:
    """Write the C sources into ``work``; (their file names, the model description, the
    documentation's archive members)."""
    cg = ca.CodeGenerator("law.c", {"with_header": True, "with_export": False,
                                    "verbose": False})
    cg.add(law.step)
    if law.check is not None:
        cg.add(law.check)
    cg.generate(str(work) + os.sep)
    _tolerate_conic_failures(work / "law.c")
    for name in ("core.c", "core.h", f"fmi{version}.c"):
        shutil.copyfile(C_DIR / name, work / name)
    header = model_header(law, version)
    xml = model_description(law, version)
    docs = documentation(law, version, bool(_libraries(work)))
    files = ["law.c", "law.h", "core.c", "core.h", f"fmi{version}.c"]
    parts = [(work / f).read_bytes() for f in files]
    parts += [header.encode(), xml.encode(), " ".join(CFLAGS + EXTRA_CFLAGS).encode()]
    parts += [docs[k] for k in sorted(docs)]
    token = token_of(parts)
    (work / "model.h").write_text(header.replace(TOKEN_PLACEHOLDER, token))
    return ([f for f in files if f.endswith(".c")], xml.replace(TOKEN_PLACEHOLDER, token),
            docs)


def _libraries(work: Path) -> list[str]:
    """casadi's static solver libraries the generated law needs (by the headers it includes)."""
    text = (work / "law.c").read_text()
    return [str(CASADI_DIR / lib) for inc, lib in STATIC_LIBS.items() if inc in text]


def _units(sources: list[str], work: Path) -> list[ccache.Source]:
    """The translation units of one FMU: law.c (the same for FMI 2 and 3 and for every
    build of the law: compiled once, controller.ccache) and the small FMI layer."""
    flags = (*CFLAGS, *COMPILE_FLAGS, "-I.", f"-I{HEADERS}", f"-I{CASADI_DIR / 'include'}")
    return [ccache.Source(work / f, flags, work) for f in sources]


def _link(law: NativeLaw, objects: list[Path], work: Path) -> Path:
    return ccache.link(objects, work / f"{law.name}.so", compiler(), LINK_FLAGS,
                       _libraries(work))


def _pack(entries: dict[str, bytes], target: Path) -> None:
    tmp = target.with_name(target.name + ".tmp")
    with zipfile.ZipFile(tmp, "w") as z:
        for name in sorted(entries):
            info = zipfile.ZipInfo(name, date_time=_DATE)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.create_system = 3
            info.external_attr = (0o755 if name.endswith(".so") else 0o644) << 16
            z.writestr(info, entries[name], compresslevel=9)
    os.replace(tmp, target)


def _same_model(target: Path, xml: str) -> bool:
    """Whether ``target`` is an FMU whose model description is ``xml`` (same token: same
    sources, flags and description)."""
    try:
        with zipfile.ZipFile(target) as z:
            return z.read("modelDescription.xml").decode() == xml
    except (OSError, KeyError, zipfile.BadZipFile):
        return False


@dataclass
class _Job:
    """One native FMU to compile: its law, FMI version, target and sources in ``work``."""

    law: NativeLaw
    version: int
    target: Path
    work: Path
    sources: list[str]
    xml: str
    docs: dict


def build_native_fmu(law: NativeLaw, version: int, out_dir, force: bool = True) -> Path:
    """Build ``out_dir/<law.name>.fmu``, a native FMI ``version`` (2 or 3) co-simulation FMU
    (``force=False``: an FMU already there with the same token is kept, not recompiled)."""
    return build_native_fmus_of([(law, version, out_dir)], force)[0]


def build_native_fmus_of(items, force: bool = True) -> list[Path]:
    """:func:`build_native_fmu` of each ``(law, version, out_dir)``: the compilations of
    all of them in parallel, each translation unit compiled once (controller.ccache)."""
    for _law, version, _out in items:
        if version not in (2, 3):
            raise ValueError(f"FMI version must be 2 or 3, got {version!r}")
    targets, jobs = [], []
    with tempfile.TemporaryDirectory(prefix="duet_native_") as tmp:
        for i, (law, version, out_dir) in enumerate(items):
            out = Path(out_dir)
            out.mkdir(parents=True, exist_ok=True)
            work = Path(tmp) / str(i)
            work.mkdir()
            sources, xml, docs = _sources(law, version, work)
            targets.append(out / f"{law.name}.fmu")
            if force or not _same_model(targets[-1], xml):
                jobs.append(_Job(law, version, targets[-1], work, sources, xml, docs))
        units = [_units(j.sources, j.work) for j in jobs]
        objs = iter(ccache.objects([u for us in units for u in us], compiler()))
        for j, us in zip(jobs, units, strict=True):
            so = _link(j.law, [next(objs) for _ in us], j.work)
            _pack({"modelDescription.xml": j.xml.encode(),
                   f"binaries/{PLATFORM[j.version]}/{j.law.name}.so": so.read_bytes(),
                   **j.docs}, j.target)
    return targets
