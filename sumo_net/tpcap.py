"""Import of TPCAP benchmark cases (Trajectory Planning for Automated Parking) as free areas.

A case file is one line of comma-separated numbers V (0-based): the start pose V[0..2] and the
goal pose V[3..5] (rear-axle x [m], y [m], heading [rad]), the number of obstacles N = V[6],
the vertex count of each obstacle V[7..6+N], then the vertices obstacle after obstacle
(x1, y1, x2, y2, ...). The area is the box ``BOX_MARGIN`` around start and goal, as the
benchmark's own viewer draws it; the vehicle is the benchmark's.

Some cases use huge absolute coordinates (about 4.5e9 m), so the numbers are read as decimals
and shifted by an integer origin (the box's lower-left corner, rounded down to whole metres)
before they become floats: the shift loses nothing.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from decimal import Decimal, InvalidOperation
from pathlib import Path

from sumo_net.area import Ring, VehicleSpec
from sumo_net.errors import ScenarioError
from sumo_net.lot import Pose
from sumo_net.scenario import Scenario

BOX_MARGIN = 8.0  # [m] the area reaches this far beyond start and goal (the viewer's box)
TPCAP_TIMEOUT = 180.0  # [s] multi-point manoeuvres at reverse speed take long
TPCAP_VEHICLE = VehicleSpec(
    wheelbase=2.8,  # [m]
    front_overhang=0.96,  # [m]
    rear_overhang=0.929,  # [m]
    width=1.942,  # [m]
    max_steer=0.75,  # [rad]
)
MAX_OBSTACLES = 1000
MAX_VERTICES = 1000  # per obstacle


@dataclass(frozen=True)
class TpcapCase:
    """One case in local coordinates: ``world = local + origin``."""

    start: Pose
    goal: Pose
    obstacles: tuple[Ring, ...]
    origin: tuple[int, int]  # [m] subtracted from the file's x and y
    box: Ring  # the area: BOX_MARGIN around start and goal, counter-clockwise


def _fields(text: str, where: str) -> list[Decimal]:
    parts = [p for p in re.split(r"[,\s]+", text.strip()) if p]
    out = []
    for i, p in enumerate(parts):
        try:
            d = Decimal(p)
        except InvalidOperation:
            raise ScenarioError(f"{where}: field V[{i}] = {p!r} is not a number") from None
        if not d.is_finite():
            raise ScenarioError(f"{where}: field V[{i}] ({_name(i)}) = {p} is not finite")
        out.append(d)
    return out


def _name(i: int) -> str:
    names = ("start x", "start y", "start heading", "goal x", "goal y", "goal heading", "N")
    return names[i] if i < len(names) else "count or vertex"


def _count(v: Decimal, key: str, lo: int, hi: int, where: str) -> int:
    if v != v.to_integral_value() or not lo <= v <= hi:
        raise ScenarioError(f"{where}: {key} = {v} is invalid; allowed an integer {lo}..{hi}")
    return int(v)


def parse_tpcap(text: str, where: str = "TPCAP case") -> TpcapCase:
    """Parse a case's text; ScenarioError naming the field (V[i]) that is wrong."""
    v = _fields(text, where)
    if len(v) < 7:
        raise ScenarioError(
            f"{where}: {len(v)} numbers; a case has at least 7 (start x, y, heading, goal x, y, "
            "heading, N = number of obstacles)"
        )
    n = _count(v[6], "V[6] (N, the number of obstacles)", 0, MAX_OBSTACLES, where)
    if len(v) < 7 + n:
        raise ScenarioError(
            f"{where}: N = V[6] = {n} obstacles but only {len(v) - 7} counts follow"
        )
    counts = [
        _count(v[7 + k], f"V[{7 + k}] (vertex count of obstacle {k})", 3, MAX_VERTICES, where)
        for k in range(n)
    ]
    expected = 7 + n + 2 * sum(counts)
    if len(v) != expected:
        raise ScenarioError(
            f"{where}: {len(v)} numbers, expected 7 + N + 2 * (vertex counts) = {expected} for "
            f"N = {n} obstacles with {counts} vertices"
        )
    xs, ys = (v[0], v[3]), (v[1], v[4])
    margin = Decimal(str(BOX_MARGIN))
    origin = (math.floor(min(xs) - margin), math.floor(min(ys) - margin))
    ox, oy = Decimal(origin[0]), Decimal(origin[1])

    def local(x: Decimal, y: Decimal) -> tuple[float, float]:
        return float(x - ox), float(y - oy)

    x0, y0 = local(min(xs) - margin, min(ys) - margin)
    x1, y1 = local(max(xs) + margin, max(ys) + margin)
    box = ((x0, y0), (x1, y0), (x1, y1), (x0, y1))
    start = Pose(*local(v[0], v[1]), float(v[2]))
    goal = Pose(*local(v[3], v[4]), float(v[5]))
    obstacles, i = [], 7 + n
    for c in counts:
        obstacles.append(tuple(local(v[i + 2 * j], v[i + 2 * j + 1]) for j in range(c)))
        i += 2 * c
    return TpcapCase(start, goal, tuple(obstacles), origin, box)


def tpcap_scenario(case: TpcapCase, name: str, source: str = "") -> Scenario:
    """The free-area Scenario of a parsed case (validated like any scenario)."""
    for key, p in (("start", case.start), ("goal", case.goal)):
        if not -2 * math.pi <= p.psi <= 2 * math.pi:
            raise ScenarioError(f"{source or name}: {key} heading = {p.psi} rad; allowed -2pi..2pi")
    return Scenario(
        name=name,
        lot=None,
        ego_start=case.start,
        goal=case.goal,
        area=case.box,
        obstacles=case.obstacles,
        vehicle=TPCAP_VEHICLE,
        timeout=TPCAP_TIMEOUT,
        source=source,
    )


def import_tpcap(csv_path: str | Path, name: str | None = None) -> Scenario:
    """Read a TPCAP case file as a free-area Scenario (local coordinates, see module doc).

    ``name`` defaults to ``tpcap_<file stem>``. ScenarioError, naming the file and the field,
    if the file is not a valid case; the shift is in ``Scenario.source``
    (``tpcap:<path> origin=(x, y)``).
    """
    p = Path(csv_path)
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError(f"cannot read TPCAP case file {p}: {exc}") from exc
    case = parse_tpcap(text, str(p))
    stem = re.sub(r"[^A-Za-z0-9_.-]", "_", p.stem).lower()
    try:
        return tpcap_scenario(
            case, name or f"tpcap_{stem}", f"tpcap:{p} origin=({case.origin[0]}, {case.origin[1]})"
        )
    except ScenarioError as exc:
        raise ScenarioError(f"{p}: {exc}") from None
