"""The two code examples in the README's "Use it as a library" section run as written (SUMO)."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from cosim.world.observation import OUTCOMES

README = Path(__file__).resolve().parents[2] / "README.md"
SECTION = "## Use it as a library"

pytestmark = pytest.mark.sumo


def library_examples() -> list[str]:
    """The ```python blocks of the README's library section, in order."""
    text = README.read_text(encoding="utf-8")
    start = text.index(SECTION)
    end = text.find("\n## ", start + len(SECTION))
    section = text[start : end if end >= 0 else len(text)]
    return re.findall(r"```python\n(.*?)```", section, flags=re.DOTALL)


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
