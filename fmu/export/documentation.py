"""``documentation/index.html`` of a Duet FMU, written from the component's own declarations.

The page says what the component does (its class docstring, then its module's), which paper
its equations are numbered after, every variable (causality, unit, start, meaning; the
parameters' intervals and which are tunable), how a host steps it (its period, or that it has
none) and the default experiment, and lists the licence files beside it. The Python and the
native FMU of one component get the same page but for the line that says which FMU it is.
"""

from __future__ import annotations

import html
import inspect
import sys

from ..component import Variable, scalar_names, scalar_units
from .about import LICENSE_DIR, About

#: the papers the laws come from (their equation numbers are the components' "eq. N")
PAPERS = {
    "transport": "M. Lei, M. Selvaggio, T. Wang, F. Ruggiero, C. Zhou, C. Yao, Y. Zheng: "
                 "Dual-arm Object Transportation via Model Predictive Control and External "
                 "Disturbance Estimation",
    "estimation": "Estimation of an object's physical parameter by force sensors of a "
                  "dual-arm robot, Journal of Mechanics Engineering and Automation 7(3), "
                  "120-131 (2017)",
}
#: the component kinds whose equations are the estimation paper's (the others': transport)
_ESTIMATION = ("estimator",)


def _esc(text) -> str:
    return html.escape(str(text), quote=True)


def _start_text(var: Variable) -> str:
    """A variable's start as a reader writes it ("" for an output)."""
    if var.causality == "output":
        return ""
    if var.type != "real":
        return repr(var.default())
    v = [repr(float(x)) for x in var.start_value()]
    return v[0] if len(v) == 1 else "(" + ", ".join(v) + ")"


def _row(var: Variable) -> str:
    names = scalar_names(var)
    units = sorted(set(scalar_units(var)), key=scalar_units(var).index)
    scalars = names[0] if len(names) == 1 else f"{names[0]} .. {names[-1]}"
    notes = [n for n in ("tunable" if var.tunable else "", var.bounds_text()) if n]
    return ("<tr>" + "".join(f"<td>{_esc(c)}</td>" for c in (
        var.name, scalars, var.causality, var.type, ", ".join(units), _start_text(var),
        "; ".join(notes), var.description)) + "</tr>")


def _table(variables, causality: str) -> str:
    rows = [_row(v) for v in variables if v.causality == causality]
    if not rows:
        return "<p>None.</p>"
    head = "".join(f"<th>{h}</th>" for h in ("name", "FMI scalars", "causality", "type",
                                              "unit", "start", "notes", "meaning"))
    return f"<table><tr>{head}</tr>\n" + "\n".join(rows) + "\n</table>"


def stepping_text(parameter: str | None, period: float | None) -> str:
    """How a host steps a component whose law runs at ``period`` (s; None: it has none),
    the value of its ``parameter`` (None: fixed), by fmu.component's rules."""
    if period is None:
        return ("It has no period of its own: doStep(t, h) hands it the communication step h "
                "as it is (what it accepts is said above).")
    what = f"the parameter <code>{_esc(parameter)}</code>, default" if parameter else "fixed at"
    return (f"Its law runs at the period P ({what} {period!r} s): doStep(t, h) takes h / P "
            "internal steps with the inputs held, and refuses an h that is not a whole "
            "multiple of P within 1 ns.")


def component_texts(cls) -> tuple[str, str, str]:
    """(the class docstring, its module's docstring, :func:`stepping_text`) of a component
    class."""
    module = sys.modules.get(cls.__module__)
    period = None
    if cls.period_parameter is not None:
        period = next(v for v in cls.variables if v.name == cls.period_parameter).default()
    return (inspect.getdoc(cls) or "", (inspect.getdoc(module) or "") if module else "",
            stepping_text(cls.period_parameter, period))


def index_html(kind: str, texts: tuple[str, str, str], variables, flavour: str,
               project: About, experiment: dict, licences: list[str]) -> str:
    """The page of component ``kind``: ``texts`` as :func:`component_texts` gives them,
    ``variables`` as the FMU declares them, ``flavour`` saying which FMU it is,
    ``experiment`` its DefaultExperiment (startTime, stopTime, stepSize) and ``licences``
    the licence files' names."""
    summary, details, stepping = texts
    paper = PAPERS["estimation" if kind in _ESTIMATION else "transport"]
    exp = ", ".join(f"{k} = {v!r} s" for k, v in experiment.items())
    files = "".join(f"<li><a href=\"licenses/{_esc(n)}\">{_esc(n)}</a></li>" for n in licences)
    parts = [
        "<!DOCTYPE html>", '<html lang="en"><head><meta charset="utf-8">',
        f"<title>{_esc(kind)}: {_esc(project.name)} {_esc(project.version)}</title>",
        "<style>body{font-family:sans-serif;max-width:70em;margin:auto}"
        "table{border-collapse:collapse}td,th{border:1px solid #999;padding:2px 6px;"
        "vertical-align:top}pre{white-space:pre-wrap}</style></head><body>",
        f"<h1>{_esc(kind)}</h1>", f"<p>{_esc(flavour)}, made by {_esc(project.name)} "
        f"{_esc(project.version)} (licence {_esc(project.license)}).</p>",
        "<h2>What it does</h2>", f"<pre>{_esc(summary)}</pre>",
        f"<pre>{_esc(details)}</pre>" if details else "",
        "<h2>References</h2>", f"<p>Equation numbers (eq. N) are those of: {_esc(paper)}.</p>",
        "<h2>Inputs</h2>", _table(variables, "input"),
        "<h2>Outputs</h2>", _table(variables, "output"),
        "<h2>Parameters</h2>", _table(variables, "parameter"),
        "<p>A vector is one scalar per entry with structured names (<code>x[1]</code> ..); "
        "units are SI (UnitDefinitions in the model description); outputs are computed in "
        "doStep and held until the next one. Fixed parameters are set before "
        "exitInitializationMode, tunable ones also between steps (they take effect at the "
        "next step).</p>",
        "<h2>How to step it</h2>", f"<p>{stepping}</p>",
        f"<p>Default experiment: {_esc(exp)}.</p>",
        "<h2>Licences</h2>", f"<p>In <code>{LICENSE_DIR}/</code>:</p><ul>{files}</ul>",
        "</body></html>", ""]
    return "\n".join(p for p in parts if p)
