"""The adapter reads a parked car once and again only after SUMO ends its parking: in every step
its reading equals what SUMO's single getters return (real SUMO, e2's lot and its crossing car,
and a parked car whose parking SUMO ends by ``resume``)."""

from __future__ import annotations

import math
import tempfile

import numpy as np
import pytest

from cosim.world.adapter import EGO_ID, SumoAdapter, Traffic
from sumo_net import builtin_scenario
from sumo_net.build import build, warmup_time


def getters(adapter: SumoAdapter) -> Traffic:
    """Every vehicle but the ego read with SUMO's single getters, the adapter's conventions."""
    api = adapter.api.vehicle
    ids = tuple(v for v in api.getIDList() if v != EGO_ID)
    rows, parked = [], []
    for vid in ids:
        length, width = api.getLength(vid), api.getWidth(vid)
        fx, fy = api.getPosition(vid)
        psi = math.radians(90.0 - api.getAngle(vid))
        c = (fx - 0.5 * length * math.cos(psi), fy - 0.5 * length * math.sin(psi))
        rows.append((c[0], c[1], psi, api.getSpeed(vid), length, width))
        parked.append(bool(api.isStoppedParking(vid)))
    a = np.array(rows, dtype=float).reshape(-1, 6)
    return Traffic(ids, a[:, :2], a[:, 2], a[:, 3], a[:, 4], a[:, 5], np.array(parked, bool))


def assert_same(got: Traffic, want: Traffic) -> None:
    assert got.ids == want.ids
    for name in ("centres", "headings", "speeds", "lengths", "widths", "parked"):
        np.testing.assert_array_equal(getattr(got, name), getattr(want, name), err_msg=name)


@pytest.mark.sumo
def test_parked_cars_are_read_once_and_again_after_their_parking_ends():
    scenario = builtin_scenario("e2")
    parked_ids = {f"parked_{b}" for b in scenario.occupied}
    with tempfile.TemporaryDirectory() as d:
        built = build(scenario, d)
        with SumoAdapter(built.sumocfg_file) as adapter:
            adapter.warm_up(parked_ids, warmup_time(scenario) + 30.0)
            api = adapter.api
            leaver = sorted(parked_ids)[0]
            moving_seen = left = 0
            for k in range(400):
                if k == 50:
                    api.vehicle.resume(leaver)  # SUMO ends its parking: it drives off
                got = adapter.traffic()
                assert_same(got, getters(adapter))
                kept = set(adapter._parked.kept)
                assert kept <= parked_ids
                # kept cars have no subscription (from the next step on): SUMO does not gather
                # their values every step
                if k > 0:
                    assert not kept & set(api.vehicle.getAllSubscriptionResults())
                if k < 50:
                    assert leaver in kept
                moving_seen += int((~got.parked).sum())
                if k > 60 and leaver in got.ids:
                    i = got.ids.index(leaver)
                    left += int(not got.parked[i])
                    assert leaver not in kept
                adapter.step()
            assert len(kept) >= len(parked_ids) - 1
    assert moving_seen > 0  # the crossing car was read while it moved
    assert left > 0  # the car that left was read as moving after its parking ended
