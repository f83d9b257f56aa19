"""controller.codegen: compiled laws equal casadi's interpreter, libraries are rebuilt exactly
when a function changes, and without a compiler the interpreter takes over."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from controller import build_laws, codegen, laws
from controller.casadi_call import BufferedFunction

RNG = np.random.default_rng(7)


def _inputs(f: ca.Function) -> list[np.ndarray]:
    """Plausible inputs by name: unit quaternions, positive gains, small signals."""
    out = []
    for i in range(f.n_in()):
        name, shape = f.name_in(i), (f.size1_in(i),) + ((f.size2_in(i),) * (f.size2_in(i) > 1))
        v = RNG.normal(scale=0.3, size=shape)
        if name == "box_pose":
            v[3:] /= np.linalg.norm(v[3:])
        elif name == "z":
            v = 0.05 * v  # errors around the fal functions' linear zone
        elif name in ("beta", "M", "velocity_limits", "speed", "mass", "box_mass", "delta"):
            v = 0.5 + np.abs(v)
        elif name == "B":
            v = 50 + 100 * np.abs(v)
        elif name in ("period",):
            v = np.full(shape, 1e-3)
        elif name in ("alpha",):
            v = np.array([0.5, 0.25])
        elif name in ("ts", "accel", "t0", "damping_max", "manipulability_threshold"):
            v = np.abs(v) + 0.05
        out.append(v)
    return out


@pytest.mark.parametrize("name", sorted(laws.FUNCTIONS))
def test_a_compiled_law_gives_exactly_the_interpreters_results(name):
    f = laws.symbolic(name)
    g = codegen.compiled(f)
    if codegen.compiler() is None:
        pytest.skip("no C compiler on this machine")
    assert g is not f  # a library was loaded
    a, b = BufferedFunction(f), BufferedFunction(g)
    for _ in range(50):
        x = _inputs(f)
        for ra, rb in zip(a(*x), b(*x), strict=True):
            np.testing.assert_array_equal(ra, rb)  # bit for bit: same IEEE operations


def test_a_library_is_built_once_and_again_when_the_function_changes(tmp_path, monkeypatch):
    if codegen.compiler() is None:
        pytest.skip("no C compiler on this machine")
    monkeypatch.setenv("DUET_CODEGEN_DIR", str(tmp_path))
    x = ca.SX.sym("x", 2)
    f1 = ca.Function("twice", [x], [2 * x])
    f2 = ca.Function("twice", [x], [3 * x])
    so1 = codegen.build(f1)
    stamp = so1.stat().st_mtime_ns
    assert codegen.build(f1) == so1 and so1.stat().st_mtime_ns == stamp  # kept
    so2 = codegen.build(f2)
    assert so2 != so1 and so2.exists()  # other sources, another library
    np.testing.assert_array_equal(np.array(codegen.compiled(f2)([1.0, 2.0])).ravel(), [3, 6])


def test_without_a_compiler_the_interpreter_runs(tmp_path, monkeypatch):
    monkeypatch.setenv("DUET_CODEGEN_DIR", str(tmp_path))  # an empty cache
    monkeypatch.setenv("PATH", str(tmp_path))
    monkeypatch.delenv("CC", raising=False)
    assert codegen.compiler() is None
    f = laws.symbolic("observer_step")
    assert codegen.compiled(f) is f
    assert build_laws.main() == 0


def test_interpreted_is_also_chosen_by_the_environment(monkeypatch):
    monkeypatch.setenv("DUET_CODEGEN", "interpreted")
    f = laws.symbolic("reference_sample")
    assert codegen.compiled(f) is f and laws.step_function("reference_sample") is f


def test_build_laws_says_what_it_built(tmp_path, monkeypatch, capsys):
    if codegen.compiler() is None:
        pytest.skip("no C compiler on this machine")
    monkeypatch.setenv("DUET_CODEGEN_DIR", str(tmp_path))
    assert build_laws.main() == 0
    first = capsys.readouterr().out
    assert all(f"{n}" in first for n in laws.FUNCTIONS) and first.count(" built ") == len(
        laws.FUNCTIONS)
    build_laws.main()
    again = capsys.readouterr().out
    assert f"(0 built, {len(laws.FUNCTIONS)} up to date)" in again and " built " not in again
