"""The structure docs/architecture.md describes, held against the code: imports go one way and
form no cycle, modules and functions stay small (or their docstring says why), the vocabulary
is shared, and formatting is left to the formatter."""

from __future__ import annotations

import ast
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = {  # as scripts/import_graph.py
    "planners": ROOT / "planners",
    "app": ROOT / "app",
    "hexapose_client": ROOT / "sdk" / "hexapose_client",
}
MAX_MODULE_LINES = 400
MAX_FUNCTION_LINES = 80
WHY = "kept in one piece"  # a docstring that says why a long function stays one


sys.path.insert(0, str(ROOT / "scripts"))
import import_graph  # noqa: E402  (the script that draws docs/architecture.svg)

MODULES = import_graph.modules()
GRAPH = import_graph.graph()


def _is_package(name: str) -> bool:
    return import_graph.is_package(name, MODULES)


def test_the_import_graph_has_no_cycle() -> None:
    """A package's ``__init__`` re-exporting its own modules is not a cycle of its modules; every
    other loop is."""
    edges = {
        a: {b for b in bs if not (_is_package(b) and a.startswith(b + "."))}
        for a, bs in GRAPH.items()
    }
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(n: str) -> None:
        state[n] = 1
        stack.append(n)
        for m in sorted(edges[n]):
            if state.get(m) == 1:
                raise AssertionError("import cycle: " + " -> ".join(stack[stack.index(m) :] + [m]))
            if m not in state:
                visit(m)
        stack.pop()
        state[n] = 2

    for n in sorted(edges):
        if n not in state:
            visit(n)


def test_imports_go_one_way() -> None:
    """app → planners, never back; the SDK imports neither (nor FastAPI)."""
    for name, deps in GRAPH.items():
        if name.startswith("planners"):
            assert not {d for d in deps if d.startswith(("app", "hexapose_client"))}, name
        if name.startswith("hexapose_client"):
            assert not {d for d in deps if d.startswith(("app", "planners"))}, name
    for path in PACKAGES["hexapose_client"].rglob("*.py"):
        assert not re.search(r"^\s*(from|import) (fastapi|numpy|planners)", path.read_text(), re.M)


@pytest.mark.parametrize("pkg", ["planners", "app"])
def test_modules_and_functions_stay_small(pkg: str) -> None:
    long_modules, long_functions = [], []
    for name, path in MODULES.items():
        if not name.startswith(pkg):
            continue
        text = path.read_text()
        tree = ast.parse(text)
        doc = ast.get_docstring(tree) or ""
        if len(text.splitlines()) > MAX_MODULE_LINES and WHY not in doc:
            long_modules.append(f"{name} ({len(text.splitlines())} lines)")
        for node in ast.walk(tree):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                n = (node.end_lineno or node.lineno) - node.lineno + 1
                if n > MAX_FUNCTION_LINES and WHY not in (ast.get_docstring(node) or ""):
                    long_functions.append(f"{name}.{node.name} ({n} lines)")
    assert not long_modules and not long_functions, (long_modules, long_functions)


def test_no_assert_as_a_runtime_check() -> None:
    for name, path in MODULES.items():
        tree = ast.parse(path.read_text())
        where = [n.lineno for n in ast.walk(tree) if isinstance(n, ast.Assert)]
        assert not where, f"{name}: assert at lines {where}"


def test_formatting_is_left_to_the_formatter() -> None:
    """``# fmt: skip`` only where a numeric table needs its alignment: fewer than 20."""
    files = [
        p
        for p in ROOT.rglob("*.py")
        if not any(s.startswith(".") for s in p.relative_to(ROOT).parts)
    ]
    marks = sum(p.read_text().count("# fmt: skip") for p in files)
    assert marks < 20, marks


def test_one_vocabulary_of_checks_and_statuses() -> None:
    """Every check of the verifier has a unit in the CLI's report and a section in
    docs/verifier.md; one Status type in the core."""
    from app.cli.report import UNITS
    from planners.report import CHECKS

    assert set(UNITS) == set(CHECKS)
    verifier_doc = (ROOT / "docs" / "verifier.md").read_text()
    missing = [c.value for c in CHECKS if f"| {c.value} |" not in verifier_doc]
    assert not missing, missing
    statuses = [
        name
        for name, path in MODULES.items()
        if name.startswith("planners")
        and re.search(r"^class Status\b|^Status = ", path.read_text(), re.M)
    ]
    assert statuses == ["planners.planning"], statuses


def test_the_core_raises_its_own_exceptions() -> None:
    """Malformed input raises the core's FieldError (a ValueError naming the field), whose root is
    HexaposeError; plain ValueError stays only inside pydantic validators of the robot model."""
    from planners.errors import FieldError, HexaposeError, SampleCapError, UnknownNameError

    assert issubclass(FieldError, HexaposeError) and issubclass(FieldError, ValueError)
    assert issubclass(SampleCapError, FieldError) and issubclass(UnknownNameError, HexaposeError)
    plain = []
    for name, path in MODULES.items():
        if name.startswith("planners") and name != "planners.robot":
            for k, line in enumerate(path.read_text().splitlines(), 1):
                if re.search(r"raise (ValueError|KeyError)\(", line):
                    plain.append(f"{name}:{k}")
    assert not plain, plain


def test_the_dependency_picture_is_the_code_s() -> None:
    """docs/architecture.svg is regenerated from the imports by scripts/import_graph.py."""
    out = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "import_graph.py"), "--check"],
        capture_output=True,
        text=True,
    )
    assert out.returncode == 0, out.stderr
