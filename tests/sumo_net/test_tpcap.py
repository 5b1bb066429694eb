"""TPCAP import: the shipped cases, local origin, round trip through TOML, bad files."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from decimal import Decimal
from pathlib import Path

import numpy as np
import pytest

from sumo_net import (
    TPCAP_VEHICLE,
    ScenarioError,
    build,
    import_tpcap,
    load_scenario,
    resolve_scenario,
    save_scenario,
    scenario_to_toml,
)

CASES = Path(__file__).parent / "data" / "tpcap"  # copies of three benchmark cases
NAMES = ("Case1", "Case4", "Case13")


def _fields(name: str) -> list[str]:
    return (CASES / f"{name}.csv").read_text().strip().split(",")


@pytest.mark.parametrize("name", NAMES)
def test_import_matches_the_file_exactly_in_local_coordinates(name: str) -> None:
    s = import_tpcap(CASES / f"{name}.csv")
    v = [Decimal(f) for f in _fields(name)]
    ox = int(s.source.split("origin=(")[1].split(",")[0])
    oy = int(s.source.split(", ")[-1].rstrip(")"))
    assert (s.ego_start.x, s.ego_start.y) == (float(v[0] - ox), float(v[1] - oy))
    assert (s.goal.x, s.goal.y, s.goal.psi) == (float(v[3] - ox), float(v[4] - oy), float(v[5]))
    n = int(v[6])
    counts = [int(c) for c in v[7 : 7 + n]]
    assert [len(o) for o in s.obstacles] == counts
    flat = v[7 + n :]
    assert s.obstacles[0][0] == (float(flat[0] - ox), float(flat[1] - oy))
    assert s.obstacles[-1][-1] == (float(flat[-2] - ox), float(flat[-1] - oy))
    # the box 8 m around start and goal, lower-left corner within 1 m of the local origin
    box = np.array(s.area)
    xs, ys = (s.ego_start.x, s.goal.x), (s.ego_start.y, s.goal.y)
    assert box.min(axis=0) == pytest.approx([min(xs) - 8.0, min(ys) - 8.0])
    assert box.max(axis=0) == pytest.approx([max(xs) + 8.0, max(ys) + 8.0])
    assert 0.0 <= box[:, 0].min() < 1.0 and 0.0 <= box[:, 1].min() < 1.0
    assert s.vehicle == TPCAP_VEHICLE and s.kind == "area" and s.park == "any"


def test_huge_coordinates_lose_no_precision() -> None:
    """Case13 lies near x = 4.5e9 m, where a float64 has ~1e-6 m resolution."""
    s = import_tpcap(CASES / "Case13.csv")
    v = [Decimal(f) for f in _fields("Case13")]
    assert abs(v[0]) > Decimal("1e9")
    ox = Decimal(s.source.split("origin=(")[1].split(",")[0])
    exact = v[0] - ox  # decimal, exact
    assert Decimal(repr(s.ego_start.x)) - exact == pytest.approx(0, abs=1e-12)
    naive = float(v[0]) - float(ox)
    assert abs(Decimal(repr(naive)) - exact) > Decimal("1e-9")  # what a float shift would lose


@pytest.mark.parametrize("name", NAMES)
def test_round_trip_case_toml_scenario(name: str, tmp_path: Path) -> None:
    s = import_tpcap(CASES / f"{name}.csv")
    p = save_scenario(s, tmp_path / f"{name}.toml")
    back = load_scenario(p)
    assert back == s
    assert back.obstacles == s.obstacles and back.area == s.area
    assert (back.ego_start, back.goal, back.vehicle) == (s.ego_start, s.goal, s.vehicle)
    first, rest = scenario_to_toml(s).split("\n", 1)
    assert first.startswith(f"# tpcap:{CASES / name}.csv origin=(") and "+ origin" in first
    assert scenario_to_toml(back) == rest  # the provenance comment is not data
    assert resolve_scenario(str(CASES / f"{name}.csv")) == s
    assert resolve_scenario(str(p)) == s


def test_a_tpcap_case_builds_in_sumo(tmp_path: Path) -> None:
    s = import_tpcap(CASES / "Case1.csv")
    built = build(s, tmp_path)
    assert set(built.geometry.lanes) >= {"in"}
    ids = [p.get("id") for p in ET.parse(built.additional_file).getroot().iter("poly")]
    assert ids == ["area"] + [f"obstacle_{k}" for k in range(len(s.obstacles))]


GOOD = "1,2,0.1, 5,2,0.2, 1, 3, 10,10, 12,10, 11,12"


@pytest.mark.parametrize(
    ("text", "expect"),
    [
        (GOOD + ", 7", r"15 numbers, expected 7 \+ N \+ 2 \* \(vertex counts\) = 14"),
        (GOOD.replace("12,10, 11,12", "12,10"), r"expected 7 \+ N .* = 14 for N = 1"),
        (GOOD.replace("1, 3, 10", "1, 2, 10"), r"V\[7\] \(vertex count of obstacle 0\) = 2"),
        (GOOD.replace("1, 3, 10", "1.5, 3, 10"), r"V\[6\] \(N, the number of obstacles\) = 1\.5"),
        (GOOD.replace("5,2,0.2", "nan,2,0.2"), r"field V\[3\] \(goal x\) = nan is not finite"),
        (GOOD.replace("1,2,0.1", "1,x,0.1"), r"field V\[1\] = 'x' is not a number"),
        ("1,2,3", r"3 numbers; a case has at least 7"),
        ("", r"0 numbers"),
        (GOOD.replace("10,10, 12,10, 11,12", "10,10, 12,12, 14,14"), r"encloses no area"),
        (GOOD.replace("1,2,0.1", "11,10.5,0.1"), r"ego\.start = .* inside obstacle 0"),
        (GOOD.replace("5,2,0.2", "5,2,9"), r"goal heading = 9\.0 rad"),
    ],
)
def test_bad_case_files_name_the_field(text: str, expect: str, tmp_path: Path) -> None:
    p = tmp_path / "bad.csv"
    p.write_text(text)
    with pytest.raises(ScenarioError, match=expect) as info:
        import_tpcap(p)
    assert str(p) in str(info.value)


def test_good_minimal_case_and_missing_file(tmp_path: Path) -> None:
    p = tmp_path / "My Case.csv"
    p.write_text(GOOD)
    s = import_tpcap(p)
    assert s.name == "tpcap_my_case" and len(s.obstacles) == 1
    with pytest.raises(ScenarioError, match="cannot read TPCAP case file"):
        import_tpcap(tmp_path / "none.csv")
