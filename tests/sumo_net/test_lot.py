"""LotSpec validation and the bay geometry for 90, 60 and 45 degree bays."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sumo_net import LotSpec, ScenarioError, analytic_geometry, parked_footprints
from sumo_net.geometry import points_in_polygon, rasterise

ANGLES = [math.pi / 2, math.pi / 3, math.pi / 4]


@pytest.mark.parametrize(
    ("kwargs", "key"),
    [
        ({"rows": 0}, "lot.rows"),
        ({"rows": 2.5}, "lot.rows"),
        ({"bays_per_row": 0}, "lot.bays_per_row"),
        ({"bay_width": 1.9}, "lot.bay_width"),
        ({"bay_length": 4.0}, "lot.bay_length"),
        ({"aisle_width": float("nan")}, "lot.aisle_width"),
        ({"bay_angle": math.radians(30)}, "lot.bay_angle"),
        ({"bay_angle": 2.0}, "lot.bay_angle"),
        ({"entrance": "north"}, "lot.entrance"),
        ({"exit": 3}, "lot.exit"),
    ],
)
def test_lotspec_rejects_bad_values(kwargs: dict, key: str) -> None:
    args = {"rows": 3, "bays_per_row": 10} | kwargs
    with pytest.raises(ScenarioError, match=key.replace(".", r"\.")) as info:
        LotSpec(**args)
    assert "allowed" in str(info.value)


def test_lotspec_defaults_and_derived() -> None:
    spec = LotSpec(rows=3, bays_per_row=10)
    assert (spec.bay_width, spec.bay_length, spec.aisle_width) == (2.5, 5.0, 6.5)
    assert spec.bay_angle == pytest.approx(math.pi / 2)
    assert spec.n_aisles == 2
    assert spec.pitch == pytest.approx(2.5)
    assert spec.row_depth == pytest.approx(5.0)
    assert len(spec.bay_ids) == 30 and spec.bay_ids[0] == "r0b0" and spec.bay_ids[-1] == "r2b9"
    with pytest.raises(ScenarioError, match="out of range"):
        spec.check_bay("r3b0", "ego.goal_bay")


@pytest.mark.parametrize("angle", ANGLES)
def test_bays_do_not_overlap_and_lie_inside_boundary(angle: float) -> None:
    spec = LotSpec(rows=4, bays_per_row=8, bay_angle=angle)
    geom = analytic_geometry(spec)
    assert len(geom.bays) == 32
    res = 0.05
    shape = (int(math.ceil(geom.bounds[3] / res)) + 1, int(math.ceil(geom.bounds[2] / res)) + 1)
    counts = np.zeros(shape, dtype=int)
    for bay in geom.bays:
        counts += rasterise([bay.polygon], shape, (0.0, 0.0), res)
        # every corner (pulled 1 mm towards the centre) inside the lot outline
        inner = bay.polygon + 1e-3 * (bay.centre - bay.polygon)
        assert points_in_polygon(inner, geom.boundary).all(), bay.id
        # bay sides: width x length
        sides = np.linalg.norm(np.diff(np.vstack([bay.polygon, bay.polygon[:1]]), axis=0), axis=1)
        assert sorted(sides.round(6)) == sorted([2.5, 2.5, 5.0, 5.0])
    assert counts.max() == 1  # no cell in two bays
    assert counts.sum() == pytest.approx(32 * 2.5 * 5.0 / res**2, rel=0.01)


@pytest.mark.parametrize("angle", ANGLES)
def test_bays_open_onto_their_aisle(angle: float) -> None:
    spec = LotSpec(rows=3, bays_per_row=6, bay_angle=angle)
    geom = analytic_geometry(spec)
    lay = spec.layout
    for bay in geom.bays:
        ya = lay.aisle_y[bay.aisle]
        # heading points from the aisle into the bay, at the bay angle to the aisle
        assert np.sign(bay.centre[1] - ya) == np.sign(math.sin(bay.heading))
        assert abs(math.sin(bay.heading)) == pytest.approx(math.sin(angle))
        # the entry, stepped 1.5 m back out of the bay, is in the aisle strip
        p = bay.entry - 1.5 * bay.direction
        assert abs(p[1] - ya) < spec.aisle_width / 2
        assert geom.contains(p[None, :])[0]
        # the parked car fits inside the bay
        fp = parked_footprints(geom, [bay.id])[0]
        assert points_in_polygon(fp + 1e-6 * (bay.centre - fp), bay.polygon).all()
        # lane of a bay below its aisle is the eastbound one
        assert bay.lane == (f"a{bay.aisle}e_0" if bay.row % 2 == 0 else f"a{bay.aisle}w_0")


def test_space_matches_sumo_conventions() -> None:
    geom = analytic_geometry(LotSpec(rows=2, bays_per_row=3))
    south = geom.bay("r0b1")  # car points south: SUMO space angle 0
    assert south.heading == pytest.approx(-math.pi / 2)
    assert south.space[2] == pytest.approx(0.0)
    north = geom.bay("r1b1")
    assert north.space[2] == pytest.approx(180.0)
    # front bumper = centre + half a car length along the heading
    assert np.allclose(north.space[:2], north.centre + 2.25 * north.direction)


def test_network_plan_and_routes() -> None:
    spec = LotSpec(rows=4, bays_per_row=6, entrance="west", exit="east")
    lay = spec.layout
    ids = {e.id for e in lay.edges}
    assert {"in", "out", "a0e", "a0w", "a1e", "a1w", "cw0n", "cw0s", "ce0n", "ce0s"} == ids
    assert lay.route("in", "out") == ("in", "a0e", "ce0n", "out")
    assert "a0w" not in lay.successors["a0e"]  # no U-turns
    shared = LotSpec(rows=2, bays_per_row=6, entrance="east", exit="east").layout
    assert "gate" in shared.nodes
    assert shared.route("in", "out") == ("in", "a0w", "a0e", "out")  # U-turn at the dead end
