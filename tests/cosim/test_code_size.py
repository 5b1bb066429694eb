"""No function in ``cosim/`` over ``MAX_FUNCTION`` lines, no class over ``MAX_CLASS`` lines
(counted from the ``def``/``class`` line to the last line of the body, docstring included)."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

COSIM = Path(__file__).resolve().parents[2] / "cosim"
MAX_FUNCTION = 60  # lines
MAX_CLASS = 300  # lines
# TODO(lead): cosim/world's ParkingSim is over MAX_CLASS while the world is being split; drop
# "world" from here once it is not, so the check covers all of cosim/.
NOT_YET = ("world",)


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


def modules(*skip: str) -> list[Path]:
    """The modules of ``cosim/``, less those in the top-level packages ``skip``."""
    return [p for p in sorted(COSIM.rglob("*.py")) if p.relative_to(COSIM).parts[0] not in skip]


def test_no_function_or_class_in_cosim_is_too_long() -> None:
    found = [line for path in modules(*NOT_YET) for line in too_long(path)]
    assert not found, "split these:\n" + "\n".join(found)


def test_the_size_check_sees_a_long_function(tmp_path: Path) -> None:
    body = "\n".join(f"    x{i} = {i}" for i in range(MAX_FUNCTION))
    module = tmp_path / "long.py"
    module.write_text(f"def long():\n{body}\n\n\ndef short():\n    return 1\n")
    assert [line.split()[1] for line in too_long(module)] == ["long:"]


@pytest.mark.parametrize("package", NOT_YET)
def test_the_packages_not_yet_checked_exist(package: str) -> None:
    assert (COSIM / package).is_dir()  # a renamed package must leave this list
