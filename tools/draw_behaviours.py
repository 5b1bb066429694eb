"""Draw the driver's behaviours and transitions from the transition table itself.

    python tools/draw_behaviours.py            # writes docs/figures/behaviours.png
    python tools/draw_behaviours.py --mermaid  # prints the Mermaid block of docs/behaviours.md

The figure is drawn from :data:`cosim.drivers.behaviours.table.TRANSITIONS` (one box per
behaviour on a circle, one arrow per pair of behaviours with the events that move along it, a
loop for the events that keep a behaviour), so it shows the table as it is now.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.patches import FancyArrowPatch  # noqa: E402

from cosim.drivers.behaviours.table import BEHAVIOURS, START, TRANSITIONS, mermaid  # noqa: E402

FIGURE = Path(__file__).resolve().parents[1] / "docs" / "figures" / "behaviours.png"
RADIUS = 3.0  # layout circle (figure units)
BOX = 0.55  # arrows stop this far from a behaviour's centre (figure units)
BEND = 0.25  # arc3 bend of the arrows: two arrows between one pair stay apart


def edges() -> dict[tuple[str, str], list[str]]:
    """The table's rows grouped by (source, target), the events of each in table order."""
    grouped: dict[tuple[str, str], list[str]] = {}
    for (source, event), target in TRANSITIONS.items():
        grouped.setdefault((source, target), []).append(event)
    return grouped


def layout() -> dict[str, tuple[float, float]]:
    """Behaviour centres on a circle, the start behaviour at the top, in table order."""
    names = list(BEHAVIOURS)
    names.remove(START)
    names.insert(0, START)
    step = 2.0 * math.pi / len(names)
    return {
        n: (RADIUS * math.cos(math.pi / 2 - i * step), RADIUS * math.sin(math.pi / 2 - i * step))
        for i, n in enumerate(names)
    }


def draw(out: Path) -> None:
    """Write the figure to ``out``."""
    at = layout()
    fig, ax = plt.subplots(figsize=(9.0, 8.0))
    for name, (x, y) in at.items():
        final = BEHAVIOURS[name].final
        ax.text(
            x, y, name, ha="center", va="center", fontsize=12, weight="bold", zorder=3,
            bbox={"boxstyle": "round,pad=0.5", "fc": "#f4cccc" if final else "#d9e8fb",
                  "ec": "#333333"},
        )  # fmt: skip
    for (source, target), events in edges().items():
        label = "\n".join(events)
        (x0, y0), (x1, y1) = at[source], at[target]
        if source == target:  # a loop outside the circle
            r = math.hypot(x0, y0)
            ux, uy = x0 / r, y0 / r
            ax.add_patch(
                FancyArrowPatch(
                    (x0 + BOX * ux - 0.3 * uy, y0 + BOX * uy + 0.3 * ux),
                    (x0 + BOX * ux + 0.3 * uy, y0 + BOX * uy - 0.3 * ux),
                    connectionstyle="arc3,rad=-1.6", arrowstyle="-|>", mutation_scale=14,
                    color="#555555",
                )
            )  # fmt: skip
            ax.text(x0 + 1.35 * ux, y0 + 1.35 * uy, label, ha="center", va="center", fontsize=8,
                    color="#555555")  # fmt: skip
            continue
        d = math.hypot(x1 - x0, y1 - y0)
        ux, uy = (x1 - x0) / d, (y1 - y0) / d
        start = (x0 + BOX * ux, y0 + BOX * uy)
        end = (x1 - BOX * ux, y1 - BOX * uy)
        ax.add_patch(
            FancyArrowPatch(start, end, connectionstyle=f"arc3,rad={BEND}", arrowstyle="-|>",
                            mutation_scale=16, color="#1f4e79", zorder=2)
        )  # fmt: skip
        # the label on the arrow's middle: that of arc3's quadratic curve
        dx, dy = end[0] - start[0], end[1] - start[1]
        mx = (start[0] + end[0]) / 2 + 0.5 * BEND * dy
        my = (start[1] + end[1]) / 2 - 0.5 * BEND * dx
        ax.text(mx, my, label, ha="center", va="center", fontsize=8, color="#1f4e79",
                bbox={"fc": "white", "ec": "none", "alpha": 0.8, "pad": 1})  # fmt: skip
    ax.set_xlim(-RADIUS - 2.0, RADIUS + 2.0)
    ax.set_ylim(-RADIUS - 2.0, RADIUS + 2.0)
    ax.set_aspect("equal")
    ax.axis("off")
    ax.set_title(
        "The paper driver's behaviours (cosim/drivers/behaviours/table.py)\n"
        f"a run starts in {START} (in give_up where no route exists); give_up is final",
        fontsize=11,
    )
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110, bbox_inches="tight")
    plt.close(fig)


def main(argv: list[str]) -> int:
    """Draw the figure, or print the Mermaid block."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--mermaid", action="store_true", help="print the Mermaid block")
    parser.add_argument("--out", type=Path, default=FIGURE, help="the PNG to write")
    args = parser.parse_args(argv)
    if args.mermaid:
        print(mermaid())
        return 0
    draw(args.out)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
