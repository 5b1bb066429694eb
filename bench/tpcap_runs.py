"""The twenty TPCAP cases closed-loop in SUMO: one table row per case.

Run ``python bench/tpcap_runs.py --out DIR`` to run every case as ``parkcosim run
/work/shared/tpcap/CaseN.csv --out DIR/CaseN`` does (seed 0, policy smooth) and print the table;
``--from DIR`` reads run folders written before instead (``DIR/CaseN/summary.json``);
``--cases 7,20`` for some. Columns: outcome, collision, planning wall time (the whole plan:
field, route and manoeuvres, replans included) and the manoeuvre searches' share of it, the
planned route's length and cusps, the cusps driven, the final position and heading errors
against the 0.3 m and 5 degree goal tolerance, and the smallest clearance to the area's outline
and obstacles seen in the run.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

CASES = Path("/work/shared/tpcap")
HEAD = ["case", "outcome", "collided", "planning [s]", "of it searches [s]", "route [m]",
        "planned cusps", "driven cusps", "pos. error [m]", "heading error [deg]",
        "min clearance [m]"]  # fmt: skip


def row(n: int, s: dict) -> list[str]:
    """One table row from a run summary."""
    return [
        str(n),
        s["outcome"],
        str(s["collided_with"] or "no"),
        f"{s['planner_seconds']:.2f}",
        f"{s['manoeuvre_seconds']:.2f}",
        f"{s['path_length_m']:.1f}",
        str(s["planned_cusps"]),
        str(s["cusps"]),
        f"{s['final_position_error_m']:.2f}",
        f"{math.degrees(s['final_heading_error_rad']):.1f}",
        f"{s['min_boundary_clearance_m']:.2f}",
    ]


def main(argv: list[str] | None = None) -> int:
    """Run (or read) the cases and print the markdown table."""
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--cases", default="1-20", help="case numbers, e.g. 1-20 or 7,20")
    group = p.add_mutually_exclusive_group(required=True)
    group.add_argument("--out", help="run every case into DIR/CaseN")
    group.add_argument("--from", dest="read", help="read DIR/CaseN/summary.json")
    args = p.parse_args(argv)
    numbers: list[int] = []
    for part in args.cases.split(","):
        a, _, b = part.partition("-")
        numbers += list(range(int(a), int(b or a) + 1))
    rows = []
    for n in numbers:
        if args.read:
            summary = json.loads((Path(args.read) / f"Case{n}" / "summary.json").read_text())
        else:
            from cosim.config import RunConfig
            from cosim.runs.result import simulate, write_run

            result = simulate(str(CASES / f"Case{n}.csv"), RunConfig(seed=0))
            write_run(result, Path(args.out) / f"Case{n}", force=True, figures=False)
            summary = result.summary
        rows.append(row(n, summary))
    print("| " + " | ".join(HEAD) + " |")
    print("|" + "|".join("---" for _ in HEAD) + "|")
    for r in rows:
        print("| " + " | ".join(r) + " |")
    reached = sum(r[1] == "reached_goal" for r in rows)
    print(f"\n{reached}/{len(rows)} reached the goal, {sum(r[2] != 'no' for r in rows)} collided")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
