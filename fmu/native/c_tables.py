"""The generated C header ``model.h`` of a native FMU: its variables and the wiring of the
law's casadi Function to the instance's memory (what ``c/core.c`` includes)."""

from __future__ import annotations

import math

from .layout import first_store, initial_state, scalars, state_offsets
from .spec import NativeLaw

TOKEN_PLACEHOLDER = "@DUET_TOKEN@"
_TYPES = {"real": "DUET_REAL", "integer": "DUET_INTEGER", "boolean": "DUET_BOOLEAN",
          "string": "DUET_STRING"}
_CAUSALITY = {"parameter": "DUET_PARAMETER", "input": "DUET_INPUT", "output": "DUET_OUTPUT"}


def c_string(text: str) -> str:
    """``text`` as a C string literal (non-ASCII and specials as octal escapes)."""
    out = []
    for b in text.encode("utf-8"):
        ch = chr(b)
        out.append(ch if 32 <= b < 127 and ch not in '"\\?' else f"\\{b:03o}")
    return '"' + "".join(out) + '"'


def _num(x: float) -> str:
    if not math.isfinite(x):
        raise ValueError(f"start value {x!r} is not finite")
    return repr(float(x))


def _array(ctype: str, name: str, values: list[str]) -> str:
    body = ", ".join(values) if values else "0"
    return f"static const {ctype} {name}[{max(len(values), 1)}] = {{{body}}};"


def _variables(law: NativeLaw) -> list[str]:
    lines, rows = [], []
    for s in scalars(law):
        choices, n = "NULL", 0
        if s.type == "string":
            opts = law.choices[s.variable]
            lines.append(f"static const char *const DUET_CHOICES_{s.vr}[] = "
                         f"{{{', '.join(c_string(o) for o in opts)}}};")
            choices, n = f"DUET_CHOICES_{s.vr}", len(opts)
        rows.append(f"    {{{_TYPES[s.type]}, {_CAUSALITY[s.causality]}, "
                    f"{int(s.variability == 'tunable')}, {s.store}, {c_string(s.name)}, "
                    f"{choices}, {n}}},")
    return [*lines, "static const duet_var DUET_VARS[DUET_NV] = {", *rows, "};"]


def _codes(law: NativeLaw, s) -> int:
    if s.type == "string":
        return law.choices[s.variable].index(s.start)
    return int(s.start)


def _wiring(law: NativeLaw) -> tuple[list[str], list[str], list[str], list[str], int, int,
                                     int]:
    """(bind lines, convert lines, scatter lines, output names, cvt size, out size, where
    the guard flags start in out)."""
    f, offsets = law.step, state_offsets(law)
    bind, convert, scatter, names = [], [], [], []
    k, times = 0, []
    for i, n in enumerate(f.name_in()):
        kind, target = law.roles[n]
        if kind == "state":
            bind.append(f"    arg[{i}] = x + {offsets[target]};  /* {n}: state {target} */")
        elif kind == "time":
            times.append(i)
        else:
            b, cv = _param_arg(law, i, target, k, "cvt")
            bind.append(b)
            if cv:
                convert.append(cv)
                k += 1
    for i in times:  # the time's slot is the last of cvt (core.c writes it: DUET_TIME_CVT)
        bind.append(f"    arg[{i}] = cvt + {k};  /* {f.name_in(i)}: the time */")
    k += bool(times)
    o = guard_at = 0
    for j, n in enumerate(f.name_out()):
        if n not in law.outputs:
            bind.append(f"    res[{j}] = 0;  /* {n}: not used */")
            continue
        kind, target = law.outputs[n]
        if kind == "guard":  # checked by core.c before the scatter, never copied
            bind.append(f"    res[{j}] = out + {o};  /* {n}: the input guards */")
            names += [f"guard {e + 1}" for e in range(len(law.guards))]
            guard_at = o
            o += len(law.guards)
            continue
        size = law.state_sizes()[target] if kind == "state" else law.variable(target).size
        bind.append(f"    res[{j}] = out + {o};  /* {n}: {kind} {target} */")
        dest = f"x + {offsets[target]}" if kind == "state" \
            else f"r + {first_store(law, target)}"
        scatter.append(f"    memcpy({dest}, out + {o}, {size} * sizeof(double));")
        names += [f"{kind} {target}" + (f"[{e + 1}]" if size > 1 else "") for e in range(size)]
        o += size
    return bind, convert, scatter, names, k, o, guard_at


def _param_arg(law: NativeLaw, i: int, target: str, k: int, cvt: str) -> tuple[str, str | None]:
    """(binding of arg[i] to the variable ``target``, a conversion line or None)."""
    if law.variable(target).type == "real":
        return f"    arg[{i}] = r + {first_store(law, target)};  /* {target} */", None
    return (f"    arg[{i}] = {cvt} + {k};  /* {target}, as a real */",
            f"    {cvt}[{k}] = (double)n[{first_store(law, target)}];")


def _check_lines(law: NativeLaw) -> list[str]:
    """The parameter check's part of model.h (DUET_HAS_CHECK 0 when the law has none)."""
    g = law.check
    if g is None:
        return ["#define DUET_HAS_CHECK 0", "#define DUET_CHECK_NCVT 1",
                "#define DUET_CHECK_NOUT 1"]
    shows = law.check_shows or ("",) * g.n_out()
    shown = [(first_store(law, v), law.variable(v).size) if v else (-1, 0) for v in shows]
    bind, convert, k = [], [], 0
    for i, n in enumerate(g.name_in()):
        b, cv = _param_arg(law, i, n, k, "cvt")
        bind.append(b)
        if cv:
            convert.append(cv)
            k += 1
    bind += [f"    res[{j}] = out + {j};" for j in range(g.n_out())]
    return [
        "#define DUET_HAS_CHECK 1", f"#define DUET_CHECK {g.name()}",
        f"#define DUET_CHECK_N_IN {g.n_in()}", f"#define DUET_CHECK_N_OUT {g.n_out()}",
        f"#define DUET_CHECK_NCVT {max(k, 1)}", f"#define DUET_CHECK_NOUT {g.n_out()}",
        _array("long long", "DUET_CHECK_NNZ_IN",
               [str(g.sparsity_in(i).numel()) for i in range(g.n_in())]),
        _array("long long", "DUET_CHECK_NNZ_OUT", ["1"] * g.n_out()),
        _array("char *const", "DUET_CHECK_MESSAGES", [c_string(m) for m in law.check_messages]),
        _array("int", "DUET_CHECK_STORE", [str(k) for k, _ in shown]),
        _array("int", "DUET_CHECK_SIZE", [str(n) for _, n in shown]),
        "static void duet_check_bind(const double **arg, double **res, double *r, double *cvt,",
        "                            double *out) {",
        "    (void)r, (void)cvt;", *bind, "}",
        "static void duet_check_convert(double *cvt, const int32_t *n) {",
        "    (void)cvt, (void)n;", *convert, "}",
    ]


def _guard_lines(law: NativeLaw, guard_at: int) -> list[str]:
    """The input guards' part of model.h: where their flags are in out (``guard_at``), their
    messages, and the first store and size of the input each one shows (-1, 0: none)."""
    if not law.guards:
        return ["#define DUET_N_GUARDS 0", "#define DUET_GUARD_OUT 0",
                "static const char *const DUET_GUARD_MESSAGES[1] = {0};",
                "static const int DUET_GUARD_STORE[1] = {0};",
                "static const int DUET_GUARD_SIZE[1] = {0};"]
    shown = [(first_store(law, v), law.variable(v).size) if v else (-1, 0)
             for _m, v in law.guards]
    return [f"#define DUET_N_GUARDS {len(law.guards)}", f"#define DUET_GUARD_OUT {guard_at}",
            _array("char *const", "DUET_GUARD_MESSAGES", [c_string(m) for m, _ in law.guards]),
            _array("int", "DUET_GUARD_STORE", [str(k) for k, _ in shown]),
            _array("int", "DUET_GUARD_SIZE", [str(n) for _, n in shown])]


#: the FMI functions of the FMU state as each version spells them (in messages)
STATE_CALLS = {
    2: {"GET": "fmi2GetFMUstate", "SET": "fmi2SetFMUstate",
        "SERIALIZE": "fmi2SerializeFMUstate", "DESERIALIZE": "fmi2DeSerializeFMUstate"},
    3: {"GET": "fmi3GetFMUState", "SET": "fmi3SetFMUState",
        "SERIALIZE": "fmi3SerializeFMUState", "DESERIALIZE": "fmi3DeserializeFMUState"},
}


def model_header(law: NativeLaw, version: int) -> str:
    """The text of ``model.h`` (with :data:`TOKEN_PLACEHOLDER` for the token)."""
    sc = scalars(law)
    reals = [s for s in sc if s.type == "real"]
    ints = [s for s in sc if s.type != "real"]
    x0 = initial_state(law)
    f = law.step
    bind, convert, scatter, names, ncvt, nout, guard_at = _wiring(law)
    if law.period is None:
        period = "#define DUET_PERIOD_STORE -1\n#define DUET_PERIOD_CONST 0.0"
    elif isinstance(law.period, str):
        period = (f"#define DUET_PERIOD_STORE {first_store(law, law.period)}\n"
                  "#define DUET_PERIOD_CONST 0.0")
    else:
        period = f"#define DUET_PERIOD_STORE -1\n#define DUET_PERIOD_CONST {_num(law.period)}"
    timed = any(kind == "time" for kind, _ in law.roles.values())
    nnz_in = [str(f.sparsity_in(i).numel()) for i in range(f.n_in())]
    nnz_out = [str(f.sparsity_out(i).numel()) for i in range(f.n_out())]
    lines = [
        f"/* model.h of the native FMU {law.name} (FMI {version}), generated by fmu.native. */",
        f"#define DUET_MODEL_NAME {c_string(law.name)}",
        f"#define DUET_TOKEN {c_string(TOKEN_PLACEHOLDER)}",
        f"#define DUET_LAW {f.name()}",
        f"#define DUET_NV {len(sc)}",
        f"#define DUET_NR {max(len(reals), 1)}",
        f"#define DUET_NN {max(len(ints), 1)}",
        f"#define DUET_NX {max(len(x0), 1)}",
        f"#define DUET_NCVT {max(ncvt, 1)}",
        f"#define DUET_NOUT {max(nout, 1)}",
        f"#define DUET_N_IN {f.n_in()}",
        f"#define DUET_N_OUT {f.n_out()}",
        f"#define DUET_TIME_VR {len(sc) if version == 3 else -1}",
        *(f"#define DUET_{k}_STATE {c_string(v)}" for k, v in STATE_CALLS[version].items()),
        period,
        f"#define DUET_HAS_PERIOD {int(law.period is not None)}",
        f"#define DUET_STATELESS {int(not law.initial_state)}",
        f"#define DUET_TIME_CVT {ncvt - 1 if timed else -1}",
        *_check_lines(law),
        *_guard_lines(law, guard_at),
        _array("long long", "DUET_NNZ_IN", nnz_in),
        _array("long long", "DUET_NNZ_OUT", nnz_out),
        _array("double", "DUET_R_START", [_num(s.start) for s in reals]),
        _array("int", "DUET_N_START", [str(_codes(law, s)) for s in ints]),
        _array("double", "DUET_X_START", [_num(v) for v in x0]),
        _array("char *const", "DUET_OUT_NAMES", [c_string(n) for n in names]),
        *_variables(law),
        "",
        "static void duet_bind(const double **arg, double **res, double *r, double *x,",
        "                      double *cvt, double *out) {",
        "    (void)r, (void)x, (void)cvt, (void)out;",
        *bind,
        "}",
        "",
        "static void duet_convert(double *cvt, const int32_t *n) {",
        "    (void)cvt, (void)n;",
        *convert,
        "}",
        "",
        "/* -1, or the index in out of the first value that is not finite (nothing copied) */",
        "static int duet_scatter(const double *out, double *r, double *x) {",
        "    int i;",
        "    (void)r, (void)x;",
        f"    for (i = 0; i < {nout}; i++)",
        "        if (!isfinite(out[i])) return i;",
        *scatter,
        "    return -1;",
        "}",
        "",
    ]
    return "\n".join(lines)
