"""Build one FMI co-simulation FMU per component: ``duet build-fmus [--fmi 2|3] [--out DIR]``.

Each FMU is pythonfmu's (FMI 2) or pythonfmu3's (FMI 3) binary wrapper around a generated
short script that names the component; the script's class derives from the version's
adapter of the one generic slave. Resources carry the Duet packages (``controller``,
``plant_dart``, ``fmu``: sources and URDFs) under one package of the FMU's own,
``duet_<hash>`` (:mod:`fmu.export.bundle`), the compiled laws its component uses in that
package's ``build/casadi`` (:mod:`fmu.export.libraries`), ``requirements.txt`` with the PyPI
distributions they import, and ``duet_bundle.json`` with the fingerprint of the sources, the
libraries (name and SHA-256) and casadi's version. An FMU is up to date, and not rebuilt,
when its fingerprint matches the current sources, casadi's version is the same and each of
its libraries is in the cache with the same bytes.

Builds are reproducible (:func:`reproducible_archive`): the same sources and the same
pythonfmu give the same bytes, GUID included.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import sys
import tempfile
import zipfile
from pathlib import Path

from controller.ccache import parallel

from ..component import EXPERIMENT_STOP, JSON_PARAMETER
from ..components import BUILTIN
from ..components.chain import member_kinds
from .about import about, licence_files
from .bundle import (
    LIBRARY_DIR,
    MANIFEST,
    PACKAGES,
    PLANT_REQUIREMENTS,
    REQUIREMENTS,
    fingerprint_of,
    package_files,
    package_name,
    package_roots,
    relative_imports,
    requirements,
)
from .documentation import component_texts, index_html
from .host import BUILDING
from .libraries import probe
from .user import USER_PACKAGE

#: the components the design card lists as FMUs (constant_wrenches and grip, the reflex
#: beyond the paper, are built on request: duet build-fmus --kind grip --fmi 2)
KINDS = ("plant", "reference", "observer", "mpc", "contact_qp", "empc", "admittance",
         "estimator")
#: the chains the modes' timing needs in an export (fmu.components.chain), built with them
CHAINS = ("chain__mpc__contact_qp", "chain__empc")
DEFAULT_OUT = {2: Path("build/fmus/fmi2"), 3: Path("build/fmus/fmi3")}
BUNDLE_INFO = "duet_bundle.json"

_SCRIPT = '''"""Duet component {kind!r} as an FMI {version}.0 co-simulation FMU (written by duet
build-fmus; the behaviour is fmu.export.slave's, the law is in the bundled packages, all
under the package {package} of this FMU's own)."""

import os as _os
import sys as _sys

from {lib} import {base}

_HERE = _os.path.dirname(_os.path.abspath(__file__))
_OLD = _sys.modules.get({package!r})
if _OLD is not None and _os.path.dirname(_os.path.abspath(_OLD.__path__[0])) != _HERE:
    # loaded from another extraction of this FMU (its host may have deleted it): reload
    for _name in [n for n in _sys.modules if n == {package!r} or n.startswith({package!r} + ".")]:
        del _sys.modules[_name]

try:
    from {package}.fmu.export.fmi{version} import {adapter}  # noqa: E402
    from {package}.fmu.export.slave import hold_namespace  # noqa: E402
{user_import}except ImportError as _exc:  # a package it needs is missing: said at instantiation
    _MISSING = (f"{kind}: this FMU cannot import {{_exc.name or 'a package'}} ({{_exc}}); the "
                "host's Python needs the packages of the FMU's resources/requirements.txt")

    class {adapter}:  # in place of the adapter: an instance that only reports it
        def __init__(self, **kwargs):
            raise ImportError(_MISSING)  # the wrapper logs it and fails the instantiation

        def do_step(self, current_time, step_size):
            return False
{user_missing}else:
    hold_namespace(globals())  # works around a reference-count bug of the wrapper


class {kind}({adapter}, {base}):
    component_kind = {kind!r}
{user_class}    bundle_fingerprint = {fingerprint!r}
    about = {about!r}
'''


def _stage_packages(dest: Path) -> str:
    """Copy the Duet packages into ``dest`` with relative imports (see
    :mod:`fmu.export.bundle`); returns the fingerprint of the copies."""
    for root in package_roots():
        for f in package_files(root):
            rel = f.relative_to(root.parent)
            target = dest / rel
            target.parent.mkdir(parents=True, exist_ok=True)
            if f.suffix == ".py":
                target.write_text(relative_imports(f.read_text(), rel))
            else:
                shutil.copyfile(f, target)
    (dest / "__init__.py").write_text('"""Duet\'s packages as bundled into one FMU."""\n')
    return fingerprint_of([dest / n for n in PACKAGES])


def bundle_info(fmu_path: Path) -> dict | None:
    """What an FMU was built from (``duet_bundle.json``; None when it is not a Duet FMU)."""
    try:
        with zipfile.ZipFile(fmu_path) as z:
            return json.loads(z.read(f"resources/{BUNDLE_INFO}"))
    except (OSError, KeyError, ValueError, zipfile.BadZipFile):
        return None


def bundled_fingerprint(fmu_path: Path) -> str | None:
    """The fingerprint an FMU was built with (None when it is not a Duet FMU)."""
    return (bundle_info(fmu_path) or {}).get("fingerprint")


def _sha256(path: Path) -> str | None:
    """A file's SHA-256 (None when it is missing)."""
    return hashlib.sha256(path.read_bytes()).hexdigest() if path.is_file() else None


def up_to_date(target: Path, fp: str) -> bool:
    """Whether ``target`` was built from these sources and libraries (module docstring)."""
    import casadi

    from controller.codegen import cache_dir

    info = bundle_info(target) if target.exists() else None
    if not info or info.get("fingerprint") != fp or info.get("casadi") != casadi.__version__:
        return False
    libs = info.get("libraries")
    return isinstance(libs, dict) and all(
        _sha256(cache_dir() / f"{name}.so") == sha for name, sha in libs.items())


#: (kind, sources' fingerprint, cache folder) -> what probe found (one probe per process)
_PROBED: dict[tuple, dict] = {}


def _libraries_of(kind: str, libraries, fp: str) -> dict[str, Path]:
    """``libraries(kind)`` as paths; the default probe runs once per kind and sources in a
    process (again when a library it found has gone)."""
    if libraries is not probe:
        return {n: Path(p) for n, p in libraries(kind).items()}
    from controller.codegen import cache_dir

    key = (kind, fp, str(cache_dir()))
    libs = _PROBED.get(key)
    if libs is None or not all(p.is_file() for p in libs.values()):
        libs = _PROBED[key] = probe(kind)
    return dict(libs)


def _carry_libraries(package: Path, libraries: dict[str, Path]) -> list[Path]:
    """Copy the libraries into the bundle's ``build/casadi`` with their manifest."""
    folder = package / LIBRARY_DIR
    folder.mkdir(parents=True, exist_ok=True)
    out = []
    for name in sorted(libraries):
        out.append(folder / f"{name}.so")
        shutil.copyfile(libraries[name], out[-1])
    (folder / MANIFEST).write_text("".join(f"{p.name}\n" for p in out))
    return out


def build_fmus(version: int = 2, out: Path | None = None, kinds=KINDS + CHAINS, force: bool = False,
               log=print, libraries=probe, user: Path | None = None) -> list[Path]:
    """Build (or keep, when up to date) ``NAME.fmu`` for each kind in ``out``;
    ``libraries(kind)`` names the compiled libraries (name -> file) the FMU of ``kind``
    carries (default: those its component loads, :func:`fmu.export.libraries.probe`).

    ``user``: a Python file of one's own that defines one component class (``duet describe
    --template`` writes one): its FMU ``STEM.fmu`` is built instead, packaged as Duet's are,
    the file bundled as ``fmu.components.user.STEM`` (:mod:`fmu.export.user`)."""
    import casadi

    if version not in (2, 3):
        raise ValueError(f"--fmi must be 2 or 3, got {version!r}")
    user_cls = None
    if user is not None:
        from .user import check_user_file

        user, user_cls = check_user_file(Path(user))
        kinds = (user.stem,)
        if libraries is probe:
            libraries = lambda _kind: probe(str(user))  # noqa: E731 - the file's own loads
    for k in kinds:
        if k not in BUILTIN and user is None:
            raise ValueError(f"no component kind {k!r}; known: {', '.join(BUILTIN)}")
    out = Path(out or DEFAULT_OUT[version])
    out.mkdir(parents=True, exist_ok=True)
    roots = package_roots()
    fp = fingerprint_of(roots)
    if user is not None:  # the file is part of what the FMU is built from
        fp = hashlib.sha256(fp.encode() + user.read_bytes()).hexdigest()[:16]
    pyproject = roots[0].parent / "pyproject.toml"
    project = about(pyproject)
    if version == 2:
        from pythonfmu import FmuBuilder
        lib, base, adapter = "pythonfmu", "Fmi2Slave", "Fmi2Adapter"
    else:
        from pythonfmu3 import FmuBuilder
        lib, base, adapter = "pythonfmu3", "Fmi3Slave", "Fmi3Adapter"
    built = []
    with tempfile.TemporaryDirectory(prefix="duet_build_") as tmp:
        tmp = Path(tmp)
        staged = tmp / "src"
        _stage_packages(staged)
        if user is not None:
            from .user import stage_user_file

            stage_user_file(user, staged)
        todo = [k for k in kinds if force or not up_to_date(out / f"{k}.fmu", fp)]
        # the probes are fresh Pythons: one per core at a time
        found = dict(zip(todo, parallel(lambda k: _libraries_of(k, libraries, fp), todo),
                         strict=True))
        for kind in kinds:
            target = out / f"{kind}.fmu"
            if kind not in found:
                built.append(target)
                continue
            libs = found[kind]
            work = tmp / f"fmi{version}_{kind}"
            bundle = work / "bundle"  # renamed to its package once the fingerprint is known
            shutil.copytree(staged, bundle)
            carried = _carry_libraries(bundle, libs)
            bundle_fp = fingerprint_of([bundle / n for n in PACKAGES], carried)
            package = package_name(bundle_fp, kind, version)
            bundle.rename(work / package)
            carried = [work / package / LIBRARY_DIR / p.name for p in carried]
            # The script's module name is the FMU's own too (pythonfmu imports it by name).
            script = work / f"{package}_fmi{version}_{kind}.py"
            user_import = user_class = user_missing = ""
            if user is not None:  # the user's module, bundled beside Duet's components
                user_import = (f"    from {package}.{USER_PACKAGE}.{user.stem} import "
                               f"{user_cls.__name__} as _Component  # noqa: E402\n")
                user_class = "    component_class = _Component\n"
                user_missing = "    _Component = None\n"
            script.write_text(_SCRIPT.format(kind=kind, version=version, lib=lib, base=base,
                                             adapter=adapter, fingerprint=bundle_fp,
                                             package=package, user_import=user_import,
                                             user_class=user_class, user_missing=user_missing,
                                             about=project.attributes()))
            members = member_kinds(kind) or (kind,)
            reqs = REQUIREMENTS + (PLANT_REQUIREMENTS if "plant" in members else ())
            (work / "requirements.txt").write_text(
                "\n".join(requirements(reqs, pyproject))
                + "\n")
            (work / BUNDLE_INFO).write_text(json.dumps(
                {"component": kind, "fmi": version, "fingerprint": fp, "package": package,
                 "packages": PACKAGES, "casadi": casadi.__version__,
                 "libraries": {p.stem: _sha256(p) for p in carried}}, sort_keys=True))
            os.environ[BUILDING] = "1"
            try:
                tmp_fmu = FmuBuilder.build_FMU(script, dest=work / "out",
                                               project_files=[work / package,
                                                              work / "requirements.txt",
                                                              work / BUNDLE_INFO])
            finally:
                del os.environ[BUILDING]
                # The builder imported the script and its package from the work folder:
                # leave this process's modules as they were.
                for name in [n for n in sys.modules if n == script.stem or n == package
                             or n.startswith(package + ".")]:
                    del sys.modules[name]
            cls = user_cls or BUILTIN[kind]
            reproducible_archive(Path(tmp_fmu), target, version,
                                 documentation(kind, cls, version, project, bool(carried)))
            log(f"built {target}")
            built.append(target)
    return built


#: one timestamp for every member (the zip format's earliest), so builds compare by bytes
_ZIP_TIME = (1980, 1, 1, 0, 0, 0)
_TOKEN = {2: "guid", 3: "instantiationToken"}


def documentation(kind: str, cls, version: int, project, with_laws: bool) -> dict[str, bytes]:
    """The FMU's ``documentation/``: index.html (fmu.export.documentation) and the licence
    files of Duet, of the wrapper it is built on and, when it carries compiled laws, of
    the code generator that wrote them (fmu.export.about)."""
    wrapper = "pythonfmu" if version == 2 else "pythonfmu3"
    files = licence_files(project, (wrapper, "cppfmu") + (("casadi",) if with_laws else ()))
    page = index_html(
        kind, component_texts(cls), (*cls.variables, JSON_PARAMETER),
        f"A Python FMI {version}.0 co-simulation FMU (on {wrapper}: the host needs CPython "
        "3.11 with the packages of resources/requirements.txt)", project,
        {"startTime": 0.0, "stopTime": EXPERIMENT_STOP, "stepSize": cls.default_period},
        sorted(Path(n).name for n in files))
    return {"documentation/index.html": page.encode(), **files}


def reproducible_archive(src: Path, dest: Path, version: int,
                         extra: dict[str, bytes] | None = None) -> None:
    """Rewrite pythonfmu's archive ``src``, with the members ``extra`` added (the
    documentation), as ``dest``: members sorted by name, deflated, with one fixed timestamp
    and mode; no generation time in the model description; and the GUID (FMI 2) or
    instantiation token (FMI 3) a UUID derived from the archive's content instead of
    pythonfmu's uuid1 (pythonfmu's wrappers do not compare it: only the importer checks
    that the model description and the instance agree)."""
    import re
    import uuid

    with zipfile.ZipFile(src) as z:
        members = {i.filename: z.read(i) for i in z.infolist() if not i.is_dir()}
    members.update(extra or {})
    md = members["modelDescription.xml"].decode()
    attr = _TOKEN[version]
    md = re.sub(r'\s+generationDateAndTime="[^"]*"', "", md, count=1)
    md, n = re.subn(attr + r'="[^"]*"', f'{attr}="{{GUID}}"', md, count=1)
    if n != 1:
        raise ValueError(f"{src}: no {attr} in the model description")
    h = hashlib.sha256()
    for name in sorted(members):
        h.update(name.encode() + b"\0")
        h.update(md.encode() if name == "modelDescription.xml" else members[name])
    token = "{" + str(uuid.UUID(bytes=h.digest()[:16], version=5)) + "}"
    members["modelDescription.xml"] = md.replace("{GUID}", token).encode()
    tmp = dest.with_name(dest.name + ".part")
    with zipfile.ZipFile(tmp, "w") as z:
        for name in sorted(members):
            info = zipfile.ZipInfo(name, date_time=_ZIP_TIME)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.create_system = 3  # unix, so the mode below is read
            exe = name.startswith("binaries/") or name.endswith(".so")
            info.external_attr = (0o755 if exe else 0o644) << 16
            z.writestr(info, members[name], compresslevel=9)
    os.replace(tmp, dest)
