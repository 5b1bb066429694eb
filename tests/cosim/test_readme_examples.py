"""The code examples of the README and of ``docs/*.md`` run as written (SUMO where they use it).

The README's two library examples are checked in detail; every ```python block of the docs runs
in a fresh namespace. The API sketches of ``docs/interfaces.md`` (signatures with placeholders,
not programs) are listed in ``SKETCHES``: their imports run, so every name they list exists.
(The ```bash block of the README's "Using it" section is run by the CLI's tests.)
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

from cosim.world.observation import OUTCOMES

ROOT = Path(__file__).resolve().parents[2]
README = ROOT / "README.md"
DOCS = ROOT / "docs"
SECTION = "## Use it as a library"
PYTHON_BLOCK = re.compile(r"^```python\n(.*?)^```", flags=re.DOTALL | re.MULTILINE)

# (page, first line) of each API sketch in the docs: placeholders such as ``mask`` or
# ``goals (n,3)`` stand for values, so only the block's imports run.
SKETCHES = {
    (
        "interfaces.md",
        "from planner import OccupancyGrid, solve_field, orientation_marks, NoPathError, "
        "PlannerError, METHODS",
    ),
    (
        "interfaces.md",
        "from planner import RoutePlanner, RouteConfig, CarRoute, Band, manoeuvre_marks",
    ),
    (
        "interfaces.md",
        "from planner import (CarShape, SearchConfig, Manoeuvre, plan_manoeuvre, FootprintChecker,",
    ),
}

pytestmark = pytest.mark.sumo


def library_examples() -> list[str]:
    """The ```python blocks of the README's library section, in order."""
    text = README.read_text(encoding="utf-8")
    start = text.index(SECTION)
    end = text.find("\n## ", start + len(SECTION))
    section = text[start : end if end >= 0 else len(text)]
    return PYTHON_BLOCK.findall(section)


def docs_blocks() -> list[tuple[str, int, str]]:
    """(page, index on the page, code) of every ```python block of ``docs/*.md``."""
    blocks = []
    for page in sorted(DOCS.glob("*.md")):
        for k, code in enumerate(PYTHON_BLOCK.findall(page.read_text(encoding="utf-8")), 1):
            blocks.append((page.name, k, code))
    return blocks


def is_sketch(page: str, code: str) -> bool:
    return (page, code.splitlines()[0].rstrip()) in SKETCHES


def import_statements(code: str) -> list[str]:
    """The block's top-level ``import`` / ``from ... import`` statements, each whole (a
    parenthesised list of names may run over several lines)."""
    statements, current, depth = [], [], 0
    for line in code.splitlines():
        if not current and not line.startswith(("import ", "from ")):
            continue
        current.append(line.split("#", 1)[0])
        depth += line.count("(") - line.count(")")
        if depth <= 0:
            statements.append("\n".join(current))
            current, depth = [], 0
    return statements


def test_the_section_has_the_driver_and_the_gymnasium_example() -> None:
    blocks = library_examples()
    assert len(blocks) == 2
    assert "def act(self, obs)" in blocks[0] and "run_scenario(" in blocks[0]
    assert 'gym.make("parkcosim/Parking-v0"' in blocks[1]


def test_the_custom_driver_example_runs_a_whole_co_simulation(capsys) -> None:
    namespace: dict[str, object] = {"__name__": "readme_driver"}
    exec(compile(library_examples()[0], "README.md (driver)", "exec"), namespace)
    raw = namespace["raw"]
    summary = raw.summary  # type: ignore[attr-defined]
    assert summary["driver"] == "GoalSeeker"
    assert summary["outcome"] in OUTCOMES
    assert summary["steps"] > 10  # it drove, it did not fail at the start
    assert len(raw.steps) == summary["steps"]  # type: ignore[attr-defined]
    assert summary["outcome"] in capsys.readouterr().out


def test_the_gymnasium_example_steps_the_env_and_closes_it(capsys) -> None:
    namespace: dict[str, object] = {"__name__": "readme_gym"}
    exec(compile(library_examples()[1], "README.md (gymnasium)", "exec"), namespace)
    env = namespace["env"]
    obs = namespace["obs"]
    assert env.observation_space.contains(obs)  # type: ignore[attr-defined]
    assert "outcome" in namespace["info"]  # type: ignore[operator]
    # 200 random steps on e2 end at least one episode (the random ego soon hits something)
    assert "after" in capsys.readouterr().out
    assert env.unwrapped._sims == {}  # type: ignore[attr-defined]  # close() closed SUMO


def test_every_listed_sketch_is_still_in_the_docs() -> None:
    found = {(page, code.splitlines()[0].rstrip()) for page, _, code in docs_blocks()}
    assert SKETCHES <= found, f"sketches no longer in the docs: {sorted(SKETCHES - found)}"


def test_the_import_reader_keeps_a_parenthesised_list_whole() -> None:
    code = "from a import (b,\n    c)  # two\nx = 1\nimport d\n"
    assert import_statements(code) == ["from a import (b,\n    c)  ", "import d"]


@pytest.mark.parametrize(
    ("page", "index", "code"),
    docs_blocks(),
    ids=[f"{page}:{k}" for page, k, _ in docs_blocks()],
)
def test_the_docs_example_runs(page: str, index: int, code: str, capsys) -> None:
    where = f"docs/{page} (python block {index})"
    if is_sketch(page, code):
        statements = import_statements(code)
        assert statements, f"{where}: a sketch without imports checks nothing"
        for statement in statements:
            ast.parse(statement)  # a statement as written
            exec(compile(statement, where, "exec"), {"__name__": "docs_sketch"})
        return
    namespace: dict[str, object] = {"__name__": "docs_example"}
    exec(compile(code, where, "exec"), namespace)
    if "print(" in code:
        assert capsys.readouterr().out.strip(), f"{where} printed nothing"


def test_the_metrics_page_holds_the_table_the_code_generates() -> None:
    from cosim.runs.analysis import metric_docs_markdown

    page = (DOCS / "metrics.md").read_text(encoding="utf-8")
    assert metric_docs_markdown() in page, "regenerate docs/metrics.md from METRIC_DOCS"
