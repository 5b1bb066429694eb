"""A walker keeps ``KEEP_CLEAR`` from a standing ego's body with its own body, whatever way it
walks up to it: its square body reaches ``PERSON_REACH`` (the half diagonal) from its centre
at a slant, not ``PERSON_SIZE / 2``. Real SUMO, the ego standing still."""

from __future__ import annotations

import pytest

from cosim.world.pedestrians import KEEP_CLEAR
from tests.cosim.test_pedestrians import lot, observer, watch


@pytest.mark.parametrize("slant", [0.0, 1.5, 3.0])  # [m] sideways over the walk
def test_a_walker_keeps_its_clearance_from_a_standing_ego_at_any_heading(slant: float) -> None:
    sc = lot([], "")
    assert sc.lot is not None
    ya = sc.lot.layout.aisle_y[0]
    x0 = 12.0  # [m] the ego's rear axle; its body spans about x0 - 1 .. x0 + 3.7
    walk = (
        '[[pedestrian]]\nkind = "crossing"\nstart = 0.0\n'
        f"where = {{ x = {x0 + 1.3 - slant}, y = {ya - 3.0} }}\n"
        f"to = {{ x = {x0 + 1.3 + slant}, y = {ya + 3.0} }}\n"
    )
    sc = observer(lot([], walk), x0, ya, 0.0)
    seen, _, _ = watch(sc, 8.0)
    clearances = [o.person_clearance for o in seen if o.person_clearance is not None]
    assert clearances and min(clearances) >= KEEP_CLEAR - 1e-6
