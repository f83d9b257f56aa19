"""What every Duet FMU says about who made it: the model description's author, version,
copyright, licence and generation tool, and the licence files in ``documentation/licenses/``.

One source: the project's ``pyproject.toml`` (name, version, ``license``, ``authors`` when
it has them; the installed distribution's metadata when the sources have no pyproject
beside them). Duet's licence is what pyproject says (``MIT``); the project ships no licence
text of its own, so ``duet.txt`` names the licence by its SPDX identifier and says where
that statement comes from. Each third-party licence is the file its installed package
carries, copied as it is (:func:`notice`): DAQP's in every native FMU that links it, the FMI
standard's for the headers a native binary is compiled against, CasADi's for the generated
code of the laws, pythonfmu's (or pythonfmu3's) for the wrapper a Python FMU is built on.
"""

from __future__ import annotations

import importlib.metadata
import importlib.util
import tomllib
from dataclasses import dataclass
from pathlib import Path

_PYPROJECT = Path(__file__).resolve().parents[2] / "pyproject.toml"
#: where an FMU keeps its licence files (FMI 3.0 Sec. 2.5; FMI 2 has no rule, the same is used)
LICENSE_DIR = "documentation/licenses"


@dataclass(frozen=True)
class About:
    """The project's name, version, licence (SPDX) and authors."""

    name: str
    version: str
    license: str
    authors: str

    def attributes(self) -> dict[str, str]:
        """The model description's author, version, copyright and license attributes."""
        return {"author": self.authors, "version": self.version,
                "copyright": f"Copyright (c) {self.authors}",
                "license": f"{self.license} (see {LICENSE_DIR}/duet.txt)"}

    def tool(self, layer: str) -> str:
        """The generationTool attribute: Duet, its version and the layer that wrote the FMU."""
        return f"Duet {self.version} ({layer})"

    def licence_text(self) -> str:
        """``duet.txt``: Duet's licence as the project states it (module docstring)."""
        return (f"{self.name} {self.version}: the Duet co-simulation of a dual-arm robot "
                f"controller stack.\n\nLicence: {self.license} (SPDX identifier), as the "
                "project's pyproject.toml states it. The project ships no licence text of "
                f"its own; the {self.license} licence's text is the one published under "
                f"that identifier at https://spdx.org/licenses/{self.license}.html.\n"
                f"Authors: {self.authors}.\n")


def about(pyproject: Path = _PYPROJECT) -> About:
    """The project's :class:`About` (module docstring for where it comes from)."""
    if pyproject.is_file():
        p = tomllib.loads(pyproject.read_text())["project"]
        names = ", ".join(a.get("name") or a.get("email", "") for a in p.get("authors", ()))
        return About(p["name"], p["version"], str(p.get("license", "not stated")),
                     names or f"the {p['name']} project")
    meta = importlib.metadata.metadata("duet")
    return About(meta["Name"], meta["Version"], meta.get("License-Expression")
                 or meta.get("License") or "not stated",
                 meta.get("Author") or f"the {meta['Name']} project")


def _package_dir(name: str) -> Path:
    spec = importlib.util.find_spec(name)
    if spec is None or not spec.submodule_search_locations:
        raise RuntimeError(f"the licence of {name} is read from its installed package, "
                           "which this Python does not have")
    return Path(next(iter(spec.submodule_search_locations)))


def _dist_licence(dist: str) -> bytes:
    """The licence file an installed distribution carries (its first LICENSE*)."""
    files = importlib.metadata.files(dist) or ()
    for f in files:
        if Path(str(f)).name.upper().startswith(("LICENSE", "LICENCE", "COPYING")):
            return Path(f.locate()).read_bytes()
    raise RuntimeError(f"the installed {dist} carries no licence file")


def _casadi_licence(folder: str, name: str) -> bytes:
    return (_package_dir("casadi") / "include" / "licenses" / folder / name).read_bytes()


def _cppfmu_notice() -> bytes:
    """cppfmu's notice: the leading comment of its header, as pythonfmu3 ships its sources
    (the wrapper binaries of pythonfmu and pythonfmu3 are built on cppfmu)."""
    header = _package_dir("pythonfmu3") / "pythonfmu-export/src/cppfmu/cppfmu_common.hpp"
    text = header.read_text() if header.is_file() else ""
    if not text.startswith("/*"):
        return (b"cppfmu (SINTEF Ocean) is under the Mozilla Public License 2.0, as the "
                b"headers of its sources state.\n")
    return (text[:text.index("*/") + 2] + "\n").encode()


#: third-party code an FMU may hold -> (what it is in the FMU, how to read its licence)
NOTICES = {
    "daqp": ("DAQP, the QP solver linked statically into the binary (casadi's build of it)",
             lambda: _casadi_licence("daqp-external", "LICENSE")),
    "casadi": ("CasADi, whose code generator wrote the C code of the laws (the compiled "
               "libraries, the native binaries)",
               lambda: _casadi_licence("casadi", "LICENSE/LICENSE.txt")),
    "fmi2": ("the FMI 2.0 standard's C headers the binary is compiled against",
             lambda: _casadi_licence("FMI-Standard-2.0.2", "LICENSE.txt")),
    "fmi3": ("the FMI 3.0 standard's C headers the binary is compiled against",
             lambda: _casadi_licence("FMI-Standard-3.0", "LICENSE.txt")),
    "pythonfmu": ("pythonfmu, the wrapper binary and package the FMU runs Python through",
                  lambda: _dist_licence("pythonfmu")),
    "pythonfmu3": ("pythonfmu3, the wrapper binary and package the FMU runs Python through",
                   lambda: _dist_licence("pythonfmu3")),
    "cppfmu": ("cppfmu, the C++ FMI layer compiled into the wrapper binary (and, FMI 3, "
               "its sources in sources/)", _cppfmu_notice),
}


def licence_files(project: About, third_party: tuple[str, ...]) -> dict[str, bytes]:
    """The archive members of ``documentation/licenses/``: ``duet.txt``, one
    ``NAME.txt`` per third-party code the FMU holds (keys of :data:`NOTICES`), and
    ``README.txt`` saying which file covers what."""
    lines = [f"duet.txt: {project.name} itself (the FMU's own code and sources)"]
    out = {f"{LICENSE_DIR}/duet.txt": project.licence_text().encode()}
    for name in third_party:
        what, read = NOTICES[name]
        out[f"{LICENSE_DIR}/{name}.txt"] = read()
        lines.append(f"{name}.txt: {what}")
    out[f"{LICENSE_DIR}/README.txt"] = ("The licences of what this FMU holds:\n\n"
                                        + "\n".join(lines) + "\n").encode()
    return out
