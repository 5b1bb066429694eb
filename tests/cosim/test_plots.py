"""The navigation figure's road users: one style per kind of the tracks, parked cars apart, and
the legend outside the lot (no SUMO: hand-built tracks)."""

from __future__ import annotations

import matplotlib.pyplot as plt
import pandas as pd
import pytest

from cosim.runs import plots


def tracks(kinds: list[str] | None) -> pd.DataFrame:
    """Two moving road users over three steps and one parked car, the recorder's columns."""
    rows = []
    for step in range(3):
        rows.append((step, 0.1 * step, "car_0", 5.0 + step, 2.0, 0.0, 1.0, False))
        rows.append((step, 0.1 * step, "p_0", 1.0, 1.0 + 0.1 * step, 1.57, 1.0, False))
    rows.append((0, 0.0, "parked_0", 9.0, 9.0, 0.0, 0.0, True))
    frame = pd.DataFrame(rows, columns=["step", "t", "id", "x", "y", "psi", "speed", "parked"])
    if kinds is not None:
        by_id = {"car_0": kinds[0], "p_0": kinds[1], "parked_0": "car"}
        frame["kind"] = frame["id"].map(by_id)
    return frame


@pytest.fixture
def ax():
    fig, ax = plt.subplots()
    yield ax
    plt.close(fig)


def test_without_a_kind_column_every_moving_user_is_a_car(ax) -> None:
    plots._road_users(ax, tracks(None))
    assert len(ax.lines) == 2  # one track per moving user, the parked car has none
    labels = [c.get_label() for c in ax.collections]
    assert labels == [plots.ROAD_USER_STYLES["car"][1]]  # both bodies in the car style
    assert len(ax.collections[0].get_paths()) == 2


def test_each_kind_gets_its_own_style_and_legend_entry(ax) -> None:
    plots._road_users(ax, tracks(["car", "person"]))
    labels = sorted(c.get_label() for c in ax.collections)
    assert labels == sorted(plots.ROAD_USER_STYLES[k][1] for k in ("car", "person"))
    colours = {tuple(c.get_facecolor()[0][:3]) for c in ax.collections}
    assert len(colours) == 2  # a person is not drawn as a car


def test_the_legend_lies_below_the_axes(ax) -> None:
    ax.plot([0, 1], [0, 1], label="a line")
    plots._legend_outside(ax)
    fig = ax.figure
    fig.canvas.draw()
    legend = ax.get_legend().get_window_extent()
    assert legend.y1 < ax.get_window_extent().y0  # wholly under the plotting area
