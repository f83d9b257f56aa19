"""The architecture's rules that code can break (docs/architecture.md): imports go down the
layers only, a benchmark never imports a test, and a run's module stays short."""

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
#: package -> the packages it may import (docs/architecture.md, "Layers")
MAY_IMPORT = {"controller": set(), "sensors": set(), "plant_dart": {"sensors"},
              "fmu": {"controller", "plant_dart", "sensors"},
              "orchestrator": {"controller", "plant_dart", "sensors", "fmu"}}
OURS = set(MAY_IMPORT) | {"tests", "bench", "tools", "fixtures"}


def _imports(path: Path) -> set[str]:
    """The top-level packages of Duet a module imports (absolute imports only)."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            found |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            found.add(node.module.split(".")[0])
    return found & OURS


@pytest.mark.parametrize("package", sorted(MAY_IMPORT))
def test_a_package_imports_only_the_layers_below_it(package):
    wrong = {str(p.relative_to(ROOT)): sorted(_imports(p) - MAY_IMPORT[package] - {package})
             for p in (ROOT / package).rglob("*.py")}
    assert {k: v for k, v in wrong.items() if v} == {}


def test_no_benchmark_imports_a_test_and_no_test_a_benchmark():
    """What both need is in fixtures/ (the FMI hosts, small native laws, recorded inputs)."""
    assert [str(p.relative_to(ROOT)) for p in (ROOT / "bench").glob("*.py")
            if "tests" in _imports(p)] == []
    assert [str(p.relative_to(ROOT)) for p in (ROOT / "tests").rglob("*.py")
            if "bench" in _imports(p)] == []
    assert [str(p.relative_to(ROOT)) for p in (ROOT / "fixtures").rglob("*.py")
            if _imports(p) & {"tests", "bench"}] == []


def test_no_function_of_the_run_module_is_over_40_lines():
    tree = ast.parse((ROOT / "orchestrator" / "run.py").read_text())
    long = [(f.name, f.end_lineno - f.lineno + 1) for f in ast.walk(tree)
            if isinstance(f, ast.FunctionDef) and f.end_lineno - f.lineno + 1 > 40]
    assert long == []
