"""No function in ``cosim/`` over ``MAX_FUNCTION`` lines, no class over ``MAX_CLASS`` lines
(counted from the ``def``/``class`` line to the last line of the body, docstring included)."""

from __future__ import annotations

import ast
from pathlib import Path

COSIM = Path(__file__).resolve().parents[2] / "cosim"
MAX_FUNCTION = 60  # lines
MAX_CLASS = 300  # lines


def too_long(path: Path) -> list[str]:
    """The functions and classes of the module ``path`` over the limits, as text."""
    tree = ast.parse(path.read_text(), filename=str(path))
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
            limit = MAX_CLASS if isinstance(node, ast.ClassDef) else MAX_FUNCTION
            lines = (node.end_lineno or node.lineno) - node.lineno + 1
            if lines > limit:
                found.append(f"{path}:{node.lineno} {node.name}: {lines} lines (> {limit})")
    return found


def modules() -> list[Path]:
    """The modules of ``cosim/``."""
    return sorted(COSIM.rglob("*.py"))


def test_no_function_or_class_in_cosim_is_too_long() -> None:
    found = [line for path in modules() for line in too_long(path)]
    assert not found, "split these:\n" + "\n".join(found)


def test_the_size_check_sees_a_long_function(tmp_path: Path) -> None:
    body = "\n".join(f"    x{i} = {i}" for i in range(MAX_FUNCTION))
    module = tmp_path / "long.py"
    module.write_text(f"def long():\n{body}\n\n\ndef short():\n    return 1\n")
    assert [line.split()[1] for line in too_long(module)] == ["long:"]
