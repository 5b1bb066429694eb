"""Car-park layout: `LotSpec`, bays, the road network plan and the analytic lot geometry.

Layout (x east, y north, metres). Bay rows run along x. Row ``2k`` lies below aisle ``k`` and
row ``2k+1`` above it (facing rows share an aisle; rows ``2k+1`` and ``2k+2`` stand back to
back). A two-way connector road runs along the west and the east end of the rows and joins the
aisles. The access road (entrance) joins aisle 0 from the entrance side; the exit road leaves
from the top aisle on the exit side. Angled bays lean in the direction of travel away from the
entrance, so a car arriving from the entrance turns into them by ``bay_angle`` only.

Edge ids (each edge has exactly one lane, ``<edge>_0``):

- ``a{k}e`` / ``a{k}w``: aisle ``k`` eastbound (node ``w{k}`` → ``e{k}``) / westbound.
- ``cw{k}n`` / ``cw{k}s``: west connector between aisles ``k`` and ``k+1``, north/southbound;
  ``ce{k}n`` / ``ce{k}s`` the same on the east side.
- ``in``: access road, gate → aisle 0; ``out``: top aisle → gate. When entrance and exit are the
  same road (same side, one aisle) they are its two directions (node ``gate``); otherwise each is
  a one-way road of full aisle width (nodes ``gate_in``, ``gate_out``).

A bay below its aisle is served by lane ``a{k}e_0`` (the southern lane), one above by
``a{k}w_0``; its SUMO parkingArea is ``pa_{bay_id}``.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from functools import cached_property, lru_cache

import numpy as np

from sumo_net.errors import ScenarioError

EGO_LENGTH = 4.5  # [m] ego / parked / traffic car length
EGO_WIDTH = 1.8  # [m] car width
EGO_REAR_OVERHANG = 0.9  # [m] rear bumper to rear axle
GATE_LENGTH = 12.0  # [m] access road between the gate and the lot
ROW_GAP = 1.5  # [m] between a connector road and the first / last bay of a row
LOT_SPEED = 5.0  # [m/s] speed limit on every edge
START_OFFSET = 3.5  # [m] rear axle of the named start "entrance" behind the gate
ISLAND_WIDTH = 1.0  # [m] kerbed island between back-to-back rows (LotSpec.islands)
SIDES = ("west", "east")
BAY_ID_RE = re.compile(r"^r(\d+)b(\d+)$")


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a, dtype=float)
    a.setflags(write=False)
    return a


@dataclass(frozen=True)
class Pose:
    """A planar pose: rear-axle centre ``x``, ``y`` [m] and heading ``psi`` [rad] from +x, CCW."""

    x: float
    y: float
    psi: float

    def __post_init__(self) -> None:
        for name in ("x", "y", "psi"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
                raise ScenarioError(f"Pose.{name} = {v!r} is not a finite number; give metres/rad")
            object.__setattr__(self, name, float(v))


@dataclass(frozen=True, eq=False)
class Bay:
    """One parking bay (a rectangle bay_width x bay_length, rotated by the bay angle)."""

    id: str
    row: int
    index: int
    polygon: np.ndarray  # (4, 2) corners, counter-clockwise [m]
    centre: np.ndarray  # (2,) [m]
    heading: float  # [rad] heading of a car parked nose-in (from the aisle into the bay)
    entry: np.ndarray  # (2,) middle of the aisle-side edge [m]
    parking_area: str  # SUMO parkingArea id
    lane: str  # SUMO lane id of the aisle lane serving the bay
    space: tuple[float, float, float]  # (x [m], y [m], SUMO space angle [deg])

    @property
    def aisle(self) -> int:
        """Index of the aisle this bay opens onto."""
        return self.row // 2

    @property
    def direction(self) -> np.ndarray:
        """Unit vector from the aisle into the bay (the parked car's heading)."""
        return np.array([math.cos(self.heading), math.sin(self.heading)])

    def parked_pose(
        self,
        length: float = EGO_LENGTH,
        rear_overhang: float = EGO_REAR_OVERHANG,
        reverse: bool = False,
    ) -> Pose:
        """Rear-axle pose of a car of ``length`` [m] centred in the bay.

        Nose-in (heading ``self.heading``) by default; ``reverse=True``: backed in, facing the
        aisle (heading ``self.heading + pi``, wrapped to (-pi, pi]).
        """
        sign = -1.0 if reverse else 1.0
        c = self.centre - sign * (length / 2.0 - rear_overhang) * self.direction
        psi = self.heading
        if reverse:
            psi = math.atan2(-math.sin(psi), -math.cos(psi))
        return Pose(float(c[0]), float(c[1]), psi)


def _space(centre: np.ndarray, heading: float) -> tuple[float, float, float]:
    """SUMO <space> of a nose-in car centred at ``centre``: front-bumper point and angle [deg].

    SUMO puts the parked car's front bumper at (x, y) and reports ``getAngle() = (180 - a) % 360``;
    the navigational angle of heading psi is ``(90 - deg psi) % 360``, so ``a = (90 + deg psi)``.
    """
    front = centre + EGO_LENGTH / 2.0 * np.array([math.cos(heading), math.sin(heading)])
    angle = (90.0 + math.degrees(heading)) % 360.0
    return (round(float(front[0]), 6), round(float(front[1]), 6), round(angle, 6))


@dataclass(frozen=True)
class LotSpec:
    """Car-park parameters; everything else (bays, roads, boundary) is derived from them."""

    rows: int
    bays_per_row: int
    bay_width: float = 2.5  # [m] measured across the bay, perpendicular to its axis
    bay_length: float = 5.0  # [m] along the bay axis
    aisle_width: float = 6.5  # [m] also the width of connector and access roads
    bay_angle: float = math.pi / 2  # [rad] between bay axis and aisle; pi/2 = perpendicular
    entrance: str = "west"  # side of the access road: "west" or "east"
    exit: str = "east"  # side of the exit road: "west" or "east"
    islands: bool = False  # a kerbed island ISLAND_WIDTH wide between back-to-back rows

    def __post_init__(self) -> None:
        def num(name: str, lo: float, hi: float, unit: str) -> None:
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
                raise ScenarioError(
                    f"lot.{name} = {v!r} is not a number; allowed {lo}..{hi} {unit}"
                )
            if not lo <= v <= hi:
                raise ScenarioError(
                    f"lot.{name} = {v!r} is out of range; allowed {lo}..{hi} {unit}"
                )
            object.__setattr__(self, name, float(v))

        for name, lo, hi in (("rows", 1, 12), ("bays_per_row", 1, 60)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
                raise ScenarioError(f"lot.{name} = {v!r} is invalid; allowed integers {lo}..{hi}")
        num("bay_width", 2.2, 4.0, "m (a 1.8 m wide car must fit)")
        num("bay_length", 4.8, 8.0, "m (a 4.5 m long car must fit)")
        num("aisle_width", 5.0, 12.0, "m")
        lo_a, hi_a = math.pi / 4, math.pi / 2
        ang = self.bay_angle
        if (
            isinstance(ang, bool)
            or not isinstance(ang, int | float)
            or not lo_a - 1e-9 <= ang <= hi_a + 1e-9
        ):
            raise ScenarioError(
                f"lot.bay_angle = {ang!r} rad is out of range; allowed {lo_a:.6f}..{hi_a:.6f} rad "
                "(45..90 degrees; in TOML you may write bay_angle_deg)"
            )
        object.__setattr__(self, "bay_angle", float(min(max(ang, lo_a), hi_a)))
        for name in ("entrance", "exit"):
            if getattr(self, name) not in SIDES:
                raise ScenarioError(f"lot.{name} = {getattr(self, name)!r}; allowed {SIDES}")
        if not isinstance(self.islands, bool):
            raise ScenarioError(f"lot.islands = {self.islands!r}; allowed true or false")

    # -- derived quantities -------------------------------------------------------------------
    @property
    def n_aisles(self) -> int:
        """Number of aisles (one per pair of facing rows)."""
        return (self.rows + 1) // 2

    @property
    def pitch(self) -> float:
        """Distance between neighbouring bays along the aisle [m]."""
        return self.bay_width / math.sin(self.bay_angle)

    @property
    def row_depth(self) -> float:
        """Depth of a row perpendicular to the aisle [m]."""
        th = self.bay_angle
        return self.bay_length * math.sin(th) + self.bay_width * abs(math.cos(th))

    @property
    def n_bays(self) -> int:
        """Total number of bays."""
        return self.rows * self.bays_per_row

    @property
    def bay_ids(self) -> tuple[str, ...]:
        """All bay ids, row by row."""
        return tuple(f"r{r}b{i}" for r in range(self.rows) for i in range(self.bays_per_row))

    @property
    def shared_gate(self) -> bool:
        """True when entrance and exit are the two directions of one access road."""
        return self.entrance == self.exit and self.n_aisles == 1

    def check_bay(self, bay: object, key: str) -> str:
        """Return ``bay`` if it names a bay of this lot, else raise ScenarioError about ``key``."""
        allowed = (
            f"allowed 'r{{row}}b{{index}}' with row 0..{self.rows - 1} and "
            f"index 0..{self.bays_per_row - 1}"
        )
        if not isinstance(bay, str):
            raise ScenarioError(f"{key} = {bay!r} is not a bay id; {allowed}")
        m = BAY_ID_RE.match(bay)
        if m is None:
            raise ScenarioError(f"{key} = {bay!r} is not a bay id; {allowed}")
        r, i = int(m.group(1)), int(m.group(2))
        if r >= self.rows or i >= self.bays_per_row or bay != f"r{r}b{i}":
            raise ScenarioError(f"{key} = {bay!r} is out of range; {allowed}")
        return bay

    @cached_property
    def layout(self) -> Layout:
        """The derived layout (bays, nodes, edges, roads, boundary)."""
        return _layout(self)


@dataclass(frozen=True)
class EdgePlan:
    """One planned SUMO edge."""

    id: str
    src: str
    dst: str
    two_way: bool  # True: one of a pair; lane width aisle/2 right of the node line


@dataclass(frozen=True, eq=False)
class Layout:
    """Everything derived from a LotSpec before netconvert runs."""

    bays: tuple[Bay, ...]
    aprons: tuple[np.ndarray, ...]  # triangles between the aisle edge and angled bay fronts
    nodes: dict[str, tuple[float, float]]
    edges: tuple[EdgePlan, ...]
    roads: tuple[np.ndarray, ...]  # analytic road rectangles (aisles, connectors, access)
    boundary: np.ndarray  # (k, 2) lot outline, counter-clockwise
    islands: tuple[
        np.ndarray, ...
    ]  # (4, 2) kerbed islands between back-to-back rows (not drivable)
    lanes: dict[str, np.ndarray]  # analytic lane centre lines per edge id
    aisle_y: tuple[float, ...]  # centre line y of each aisle [m]
    x_west: float  # x of the west connector centre line [m]
    x_east: float  # x of the east connector centre line [m]
    entrance_pose: Pose
    successors: dict[str, tuple[str, ...]] = field(default_factory=dict)

    def edge(self, edge_id: str) -> EdgePlan:
        """The planned edge ``edge_id`` (KeyError if none)."""
        return self._edges[edge_id]

    @cached_property
    def _edges(self) -> dict[str, EdgePlan]:
        return {e.id: e for e in self.edges}

    def route(self, src: str, dst: str) -> tuple[str, ...]:
        """Shortest route (by edge count) from edge ``src`` to edge ``dst``; () if none."""
        prev: dict[str, str | None] = {src: None}
        frontier = [src]
        while frontier:
            nxt: list[str] = []
            for e in frontier:
                if e == dst:
                    out = [e]
                    p = prev[e]
                    while p is not None:
                        out.append(p)
                        p = prev[p]
                    return tuple(reversed(out))
                for s in self.successors.get(e, ()):
                    if s not in prev:
                        prev[s] = e
                        nxt.append(s)
            frontier = nxt
        return ()


def _ccw(poly: np.ndarray) -> np.ndarray:
    x, y = poly[:, 0], poly[:, 1]
    area = 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))
    return poly if area >= 0 else poly[::-1].copy()


def _rect(x0: float, y0: float, x1: float, y1: float) -> np.ndarray:
    return _readonly(np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]]))


def _row_shapes(spec: LotSpec, below: bool, d: float) -> tuple[list[np.ndarray], list]:
    """Bay rectangles and aprons of one row at x0 = 0 on aisle edge y = 0.

    ``below``: the row lies below its aisle (bays point to -y). ``d``: +1 if bays lean east.
    Returns the corner arrays (c1 first, on the aisle line) and the apron triangles.
    """
    th, w, length = spec.bay_angle, spec.bay_width, spec.bay_length
    c, s = math.cos(th), math.sin(th)
    if abs(c) < 1e-12:
        c = 0.0
    u = np.array([d * c, -s if below else s])
    rot = np.array([-u[1], u[0]])
    if c == 0.0:  # perpendicular bays: n points east
        n = rot if rot[0] > 0 else -rot
    else:  # n points away from the aisle, like u
        n = rot if (rot[1] < 0) == below else -rot
    sx = 1.0 if n[0] > 0 else -1.0
    bays, aprons = [], []
    for i in range(spec.bays_per_row):
        c1 = np.array([i * spec.pitch, 0.0])
        bays.append(np.array([c1, c1 + w * n, c1 + w * n + length * u, c1 + length * u]))
        if c > 1e-9:
            aprons.append(np.array([c1, c1 + w * n, c1 + np.array([sx * spec.pitch, 0.0])]))
    return bays, aprons


@lru_cache(maxsize=64)
def _layout(spec: LotSpec) -> Layout:
    w = spec.aisle_width
    d = 1.0 if spec.entrance == "west" else -1.0
    depth = spec.row_depth
    # y layout: modules of (row below, aisle, row above)
    row_edge_y: dict[int, tuple[float, bool]] = {}  # row -> (aisle edge y, below)
    aisle_y: list[float] = []
    y = 0.0
    island_y: list[float] = []
    for k in range(spec.n_aisles):
        if k > 0 and spec.islands:
            island_y.append(y)
            y += ISLAND_WIDTH
        y += depth
        row_edge_y[2 * k] = (y, True)
        aisle_y.append(y + w / 2)
        y += w
        if 2 * k + 1 < spec.rows:
            row_edge_y[2 * k + 1] = (y, False)
            y += depth
    height = y
    west_gate = "west" in (spec.entrance, spec.exit)
    x0 = GATE_LENGTH if west_gate else 0.0
    x_w = x0 + w / 2
    x_r0 = x0 + w + ROW_GAP
    shapes = {b: _row_shapes(spec, b, d) for b in (True, False)}
    row_len = 0.0
    for bays, aprons in shapes.values():
        pts = np.concatenate([*bays, *aprons]) if aprons else np.concatenate(bays)
        row_len = max(row_len, float(np.ptp(pts[:, 0])))
    x_r1 = x_r0 + row_len
    x_e = x_r1 + ROW_GAP + w / 2
    x1 = x_e + w / 2

    bays_out: list[Bay] = []
    aprons_out: list[np.ndarray] = []
    for r in range(spec.rows):
        edge_y, below = row_edge_y[r]
        bays, aprons = shapes[below]
        pts = np.concatenate([*bays, *aprons]) if aprons else np.concatenate(bays)
        shift = np.array([x_r0 - float(pts[:, 0].min()), edge_y])
        k = r // 2
        lane = f"a{k}e_0" if below else f"a{k}w_0"
        order = sorted(range(len(bays)), key=lambda i: float(bays[i][:, 0].mean()))
        for idx, i in enumerate(order):
            corners = bays[i] + shift
            u = corners[3] - corners[0]
            heading = math.atan2(u[1], u[0])
            centre = corners.mean(axis=0)
            entry = 0.5 * (corners[0] + corners[1])
            bid = f"r{r}b{idx}"
            bays_out.append(
                Bay(
                    id=bid,
                    row=r,
                    index=idx,
                    polygon=_readonly(_ccw(corners)),
                    centre=_readonly(centre),
                    heading=heading,
                    entry=_readonly(entry),
                    parking_area=f"pa_{bid}",
                    lane=lane,
                    space=_space(centre, heading),
                )
            )
        aprons_out.extend(_readonly(_ccw(a + shift)) for a in aprons)

    # network plan
    na = spec.n_aisles
    nodes: dict[str, tuple[float, float]] = {}
    for k, ya in enumerate(aisle_y):
        nodes[f"w{k}"] = (x_w, ya)
        nodes[f"e{k}"] = (x_e, ya)
    edges: list[EdgePlan] = []
    for k in range(na):
        edges += [EdgePlan(f"a{k}e", f"w{k}", f"e{k}", True)]
        edges += [EdgePlan(f"a{k}w", f"e{k}", f"w{k}", True)]
    for k in range(na - 1):
        for side in ("w", "e"):
            edges += [EdgePlan(f"c{side}{k}n", f"{side}{k}", f"{side}{k + 1}", True)]
            edges += [EdgePlan(f"c{side}{k}s", f"{side}{k + 1}", f"{side}{k}", True)]
    gate_x = {"west": 0.0, "east": x1 + GATE_LENGTH}
    entry_node = f"{spec.entrance[0]}0"
    exit_node = f"{spec.exit[0]}{na - 1}"
    if spec.shared_gate:
        nodes["gate"] = (gate_x[spec.entrance], aisle_y[0])
        edges += [
            EdgePlan("in", "gate", entry_node, True),
            EdgePlan("out", exit_node, "gate", True),
        ]
    else:
        nodes["gate_in"] = (gate_x[spec.entrance], aisle_y[0])
        nodes["gate_out"] = (gate_x[spec.exit], aisle_y[-1])
        edges += [EdgePlan("in", "gate_in", entry_node, False)]
        edges += [EdgePlan("out", exit_node, "gate_out", False)]
    succ: dict[str, tuple[str, ...]] = {}
    for e in edges:  # no U-turns, except at a dead end (netconvert builds a turnaround there)
        nxt = [f for f in edges if f.src == e.dst]
        forward = tuple(f.id for f in nxt if f.dst != e.src)
        succ[e.id] = forward if forward else tuple(f.id for f in nxt)

    # analytic lanes and roads
    lanes: dict[str, np.ndarray] = {}
    for e in edges:
        p, q = np.array(nodes[e.src]), np.array(nodes[e.dst])
        if e.two_way:
            t = (q - p) / np.linalg.norm(q - p)
            off_v = np.array([t[1], -t[0]]) * w / 4  # right of the direction of travel
            p, q = p + off_v, q + off_v
        lanes[e.id] = _readonly(np.array([p, q]))
    roads: list[np.ndarray] = []
    for ya in aisle_y:
        roads.append(_rect(x_w - w / 2, ya - w / 2, x_e + w / 2, ya + w / 2))
    for k in range(na - 1):
        for xc in (x_w, x_e):
            roads.append(_rect(xc - w / 2, aisle_y[k], xc + w / 2, aisle_y[k + 1]))
    stubs: dict[str, list[float]] = {"west": [], "east": []}
    for side, ya in ((spec.entrance, aisle_y[0]), (spec.exit, aisle_y[-1])):
        if ya not in stubs[side]:
            stubs[side].append(ya)
            if side == "west":
                roads.append(_rect(0.0, ya - w / 2, x0, ya + w / 2))
            else:
                roads.append(_rect(x1, ya - w / 2, x1 + GATE_LENGTH, ya + w / 2))
    outline: list[tuple[float, float]] = [(x0, 0.0), (x1, 0.0)]
    for ya in sorted(stubs["east"]):
        xg = x1 + GATE_LENGTH
        outline += [(x1, ya - w / 2), (xg, ya - w / 2), (xg, ya + w / 2), (x1, ya + w / 2)]
    outline += [(x1, height), (x0, height)]
    for ya in sorted(stubs["west"], reverse=True):
        outline += [(x0, ya + w / 2), (0.0, ya + w / 2), (0.0, ya - w / 2), (x0, ya - w / 2)]
    dedup = [outline[0]]
    for pt in outline[1:]:
        if math.dist(pt, dedup[-1]) > 1e-9:
            dedup.append(pt)
    if math.dist(dedup[0], dedup[-1]) < 1e-9:
        dedup.pop()
    boundary = _readonly(np.array(dedup))
    islands = tuple(_rect(x_r0 - ROW_GAP, yi, x_r1 + ROW_GAP, yi + ISLAND_WIDTH) for yi in island_y)

    # the named start "entrance": on the in lane, START_OFFSET behind the gate
    in_lane = lanes["in"]
    t = (in_lane[1] - in_lane[0]) / np.linalg.norm(in_lane[1] - in_lane[0])
    p = in_lane[0] + START_OFFSET * t
    entrance_pose = Pose(float(p[0]), float(p[1]), math.atan2(float(t[1]), float(t[0])))
    return Layout(
        bays=tuple(bays_out),
        aprons=tuple(aprons_out),
        nodes=nodes,
        edges=tuple(edges),
        roads=tuple(roads),
        boundary=boundary,
        islands=islands,
        lanes=lanes,
        aisle_y=tuple(aisle_y),
        x_west=x_w,
        x_east=x_e,
        entrance_pose=entrance_pose,
        successors=succ,
    )
