"""``docs/behaviours.md`` and its figure show the transition table as it is now: the Mermaid block
is the one the table prints, and the PNG is the one ``tools/draw_behaviours.py`` draws."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import matplotlib.image as mpimg
import numpy as np

from cosim.drivers.behaviours.table import TRANSITIONS, mermaid

REPO = Path(__file__).resolve().parents[3]
DOC = REPO / "docs" / "behaviours.md"
FIGURE = REPO / "docs" / "figures" / "behaviours.png"
BLOCK = re.compile(
    r"<!-- behaviours:mermaid:start -->\n```mermaid\n(.*?)\n```\n<!-- behaviours:mermaid:end -->",
    re.S,
)
FIX = "run `python tools/draw_behaviours.py` and paste `--mermaid`'s output into the block"


def test_the_docs_mermaid_block_is_the_tables() -> None:
    found = BLOCK.findall(DOC.read_text())
    assert len(found) == 1, "docs/behaviours.md needs exactly one marked Mermaid block"
    assert found[0] == mermaid(), f"docs/behaviours.md shows another table: {FIX}"


def test_the_mermaid_block_has_every_row() -> None:
    text = mermaid()
    for (source, event), target in TRANSITIONS.items():
        assert f"    {source} --> {target}: {event}" in text


def test_the_figure_is_the_one_the_table_draws(tmp_path: Path) -> None:
    out = tmp_path / "behaviours.png"
    subprocess.run(
        [sys.executable, str(REPO / "tools" / "draw_behaviours.py"), "--out", str(out)],
        check=True,
        capture_output=True,
        cwd=REPO,
    )
    drawn, shipped = mpimg.imread(out), mpimg.imread(FIGURE)
    assert drawn.shape == shipped.shape and np.array_equal(drawn, shipped), FIX
