"""The parked cars the adapter keeps instead of reading them from SUMO every step.

A car standing in a parking area does not move until SUMO ends its parking, so
:class:`cosim.world.adapter.SumoAdapter` reads it once and keeps its row here; it is read again
only after SUMO reports the end of its parking, and kept again only after SUMO reports a new start
(``tests/cosim/test_parked_read_once.py``).
"""

from __future__ import annotations

import numpy as np

PARKED_COLUMNS = (
    6  # a kept parked car: centre x, y [m], heading [rad], speed [m/s], length, width [m]
)


class ParkedRows:
    """Rows of the kept parked cars, by id, with free rows reused."""

    def __init__(self) -> None:
        self._slot: dict[str, int] = {}  # parked car id -> its row in _rows
        self._rows_list: list[tuple[float, ...]] = []
        self._rows = np.empty((0, PARKED_COLUMNS))
        self._stale = False  # _rows_list has rows _rows lacks
        self._free: list[int] = []  # rows of cars no longer kept, for reuse
        self._released: set[str] = set()  # parking ended, no new start reported yet

    def __contains__(self, vid: object) -> bool:
        return vid in self._slot

    @property
    def kept(self) -> frozenset[str]:
        """Ids of the cars kept now."""
        return frozenset(self._slot)

    def may_keep(self, vid: str) -> bool:
        """Whether ``vid``, seen parking, may be kept (no end of its parking is pending)."""
        return vid not in self._released

    def rows_of(
        self, ids: tuple[str, ...], every: tuple[str, ...]
    ) -> tuple[np.ndarray, np.ndarray]:
        """Rows (n, PARKED_COLUMNS) for ``ids`` filled where the car is kept, and that mask;
        kept cars no longer in SUMO's ``every`` are forgotten (a new car may take the id)."""
        n = len(ids)
        slot = np.fromiter((self._slot.get(v, -1) for v in ids), dtype=np.intp, count=n)
        if int((slot >= 0).sum()) != len(self._slot):  # a kept car skipped, or gone from SUMO
            for vid in set(self._slot).difference(every):
                self.forget(vid)
        rows = np.empty((n, PARKED_COLUMNS))
        if self._stale:
            self._rows = np.array(self._rows_list, dtype=float).reshape(-1, PARKED_COLUMNS)
            self._stale = False
        cached = slot >= 0
        rows[cached] = self._rows[slot[cached]]
        return rows, cached

    def keep(self, vid: str, row: tuple[float, ...]) -> None:
        """Keep ``row`` as parked car ``vid``'s."""
        if self._free:
            k = self._free.pop()
        else:
            k = len(self._rows_list)
            self._rows_list.append(row)
        self._rows_list[k] = row
        self._stale = True
        self._slot[vid] = k

    def forget(self, vid: str) -> None:
        """Drop the kept row of ``vid`` (if any); it is read from SUMO again."""
        k = self._slot.pop(vid, None)
        if k is not None:
            self._free.append(k)

    def parking_ended(self, vid: str) -> None:
        """SUMO ended ``vid``'s parking: read it again, keep it only after a new start."""
        self.forget(vid)
        self._released.add(vid)

    def parking_started(self, vid: str) -> None:
        """SUMO started ``vid``'s parking: it may be kept again."""
        self._released.discard(vid)

    def removed(self, vid: str) -> None:
        """``vid`` is taken out of the simulation."""
        self.forget(vid)
        self._released.discard(vid)
