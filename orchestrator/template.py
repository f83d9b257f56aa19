"""``duet describe --template KIND --out DIR``: a component of one's own to put in KIND's place.

It writes ``DIR/my_KIND.py``, a :class:`fmu.component.Component` with KIND's variables
exactly as KIND declares them (names, causalities, sizes, units, starts, so that every
connection and every parameter a configuration gives KIND fits it) and a ``do_step`` to
fill; the outputs start at KIND's declared starts. ``duet build-fmus --component`` makes it
an FMU packaged as Duet's own (:mod:`fmu.export.user`), which ``components.NAME.fmu`` then
runs in KIND's place.
"""

from __future__ import annotations

from pathlib import Path

from fmu.component import Variable
from fmu.components import BUILTIN

_HEAD = '''"""My component in place of Duet's {kind!r}: its variables as {kind} declares them.

Fill in do_step, then build it into an FMU and run it in {kind}'s place:

    {build}
    {use}
"""

import numpy as np

from fmu.component import Component, Variable


class {cls}(Component):
    """{doc}"""

    default_period = {period!r}  # s, {kind}'s
    variables = (
{variables}    )

    def initialize(self) -> None:
        # the outputs before the first step (what the others read at t = 0): {kind}'s
        # declared starts; compute them here when they depend on the parameters
        self._out = {{v.name: v.start_value() for v in self.of("output")}}

    def do_step(self, t: float, h: float) -> None:
        """Advance from t to t + h; the outputs are those at t + h.

{reads}        """
        raise NotImplementedError("{cls}.do_step: fill it in (see the docstring)")

    def get_outputs(self) -> dict:
        return self._out

    def law_state(self) -> dict:
        return {{}}  # what the next step depends on beyond the outputs (for FMU states)

    def set_law_state(self, state: dict) -> None:
        pass
'''


def _declaration(v: Variable) -> str:
    args = [repr(v.name), repr(v.causality), str(v.size), repr(v.unit), repr(v.description)]
    if not (isinstance(v.start, tuple) and not v.start):
        args.append(f"start={v.start!r}")
    if v.type != "real":
        args.append(f"type={v.type!r}")
    if v.units:
        args.append(f"units={v.units!r}")
    if v.tunable:
        args.append("tunable=True")
    if v.bounds:
        ends = ", ".join('float("inf")' if x == float("inf") else repr(x) for x in v.bounds)
        args.append(f"bounds=({ends})")
    return f"        Variable({', '.join(args)}),\n"


def _reads(cls) -> str:
    lines = []
    for v in cls.variables:
        if v.causality == "input":
            lines.append(f"        self.inputs[{v.name!r}]: {v.size} values [{v.unit}], "
                         f"{v.description}")
    for v in cls.variables:
        if v.causality == "parameter":
            lines.append(f"        self.param({v.name!r}): [{v.unit}] {v.description}")
    for v in cls.variables:
        if v.causality == "output":
            lines.append(f"        self._out[{v.name!r}] = np.array of {v.size} [{v.unit}], "
                         f"{v.description}")
    return "".join(f"{ln}\n" for ln in lines)


def where_used(kind: str) -> tuple[str | None, str]:
    """A mode that has a component of ``kind`` and that component's name: experiment A's
    own mode when it has one (mode None), else the first that does."""
    from orchestrator.config import known_modes
    from orchestrator.describe import describe_mode

    own = "mpc_neso_ac"  # configs/experiment_a.toml's
    for mode in [own] + [m for m in known_modes() if m != own]:
        for c in describe_mode(mode)["components"]:
            if c["kind"] == kind:
                return (None if mode == own else mode), c["name"]
    return None, kind


def template_text(kind: str, out_dir: str) -> tuple[str, str, str]:
    """The file's text, the command that builds its FMU and one that runs it."""
    if kind not in BUILTIN:
        raise ValueError(f"{kind!r} is not a component kind; known: {', '.join(BUILTIN)}")
    cls = BUILTIN[kind]
    stem = f"my_{kind}"
    folder = Path(out_dir)
    build = f"duet build-fmus --component {folder / f'{stem}.py'} --fmi 2 --out {folder}"
    mode, name = where_used(kind)
    use = ("duet run configs/experiment_a.toml" + (f" --mode {mode}" if mode else "")
           + f" --set 'components.{name}.fmu=\"{folder / f'{stem}.fmu'}\"'"
           + f" --out runs/{stem}")
    text = _HEAD.format(kind=kind, cls="My" + "".join(p.title() for p in kind.split("_")),
                        build=build, use=use,
                        doc=f"In place of {kind}: fill in do_step.",
                        period=float(cls.default_period),
                        variables="".join(_declaration(v) for v in cls.variables),
                        reads=_reads(cls))
    return text, build, use


def write_template(kind: str, out_dir: str) -> tuple[Path, str, str]:
    """Write ``out_dir/my_KIND.py`` (refusing to replace a file there); returns its path,
    the build command and a run command."""
    text, build, use = template_text(kind, out_dir)
    path = Path(out_dir) / f"my_{kind}.py"
    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        with open(path, "x", encoding="utf-8") as f:  # never over a user's file
            f.write(text)
    except FileExistsError:
        raise ValueError(f"{path} exists already (it is not replaced; remove it or choose "
                         "another --out)") from None
    return path, build, use
