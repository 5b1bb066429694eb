"""Compare the step logs and tracks of two batch folders exactly.

    python tools/equal_logs.py BASE_DIR NEW_DIR

For every run in ``BASE_DIR/runs/<id>/`` the ``steps.parquet`` and ``tracks.parquet`` of
``NEW_DIR/runs/<id>/`` must equal the base's (``pandas.testing.assert_frame_equal``, exact) on the
base's columns; columns only the new one has (a ``behaviour`` column, say) are ignored and listed.
Prints one line per run and a final ``N equal, M differ``; exits 1 on any difference or missing
run, 2 on bad arguments.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pandas as pd

TABLES = ("steps.parquet", "tracks.parquet")


def compare_table(base: Path, new: Path) -> tuple[str | None, list[str]]:
    """(what differs or None, the columns only ``new`` has) for one parquet table."""
    if not new.is_file():
        return f"{new.name} missing", []
    a, b = pd.read_parquet(base), pd.read_parquet(new)
    extra = [c for c in b.columns if c not in a.columns]
    missing = [c for c in a.columns if c not in b.columns]
    if missing:
        return f"{new.name}: columns missing: {', '.join(missing)}", extra
    try:
        pd.testing.assert_frame_equal(a, b[list(a.columns)], check_exact=True)
    except AssertionError as exc:
        first = str(exc).strip().splitlines()
        return f"{new.name}: {' '.join(line.strip() for line in first[:4])}", extra
    return None, extra


def compare_run(base: Path, new: Path) -> tuple[str | None, list[str]]:
    """(what differs or None, the new columns, as ``table.column``) for one run folder."""
    if not new.is_dir():
        return "run missing", []
    problems, extras = [], []
    for table in TABLES:
        if not (base / table).is_file():
            continue
        problem, extra = compare_table(base / table, new / table)
        if problem is not None:
            problems.append(problem)
        extras.extend(f"{table.split('.')[0]}.{c}" for c in extra)
    return ("; ".join(problems) or None), extras


def main(argv: list[str]) -> int:
    """Compare the two folders named in ``argv`` (see the module docstring)."""
    if len(argv) != 2:
        print("usage: python tools/equal_logs.py BASE_DIR NEW_DIR", file=sys.stderr)
        return 2
    base, new = (Path(a) / "runs" for a in argv)
    if not base.is_dir():
        print(f"equal_logs: error: {base} is not a folder of runs", file=sys.stderr)
        return 2
    runs = sorted(p.name for p in base.iterdir() if p.is_dir())
    if not runs:
        print(f"equal_logs: error: {base} holds no runs", file=sys.stderr)
        return 2
    equal, differ, new_columns = 0, 0, set()
    for run in runs:
        problem, extra = compare_run(base / run, new / run)
        new_columns.update(extra)
        if problem is None:
            equal += 1
            print(f"{run}: equal")
        else:
            differ += 1
            print(f"{run}: DIFFERS: {problem}")
    if new.is_dir():
        for run in sorted(p.name for p in new.iterdir() if p.is_dir() and p.name not in runs):
            print(f"{run}: only in {argv[1]} (not compared)")
    if new_columns:
        print(f"ignored (new) columns: {', '.join(sorted(new_columns))}")
    print(f"{equal} equal, {differ} differ")
    return 0 if differ == 0 else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
