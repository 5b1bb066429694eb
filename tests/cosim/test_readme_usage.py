"""Every command of the README's "Using it" block runs as documented (real SUMO, real netconvert).

The commands are read from README.md itself, so the README cannot drift from the CLI: a line the
table below does not know fails the test, and so does an entry of the table the README no longer
has. Each command runs in order in one temporary folder (later commands read what earlier ones
wrote), in-process through :func:`cosim.cli.main`, with the substitutions of :data:`COMMANDS`
where the README's command would take minutes (a 200-seed batch, the tracker's training). Every
JSON file the commands write is then read with a strict parser (no ``Infinity``, no ``NaN``).
"""

from __future__ import annotations

import json
import re
import shlex
import shutil
import sys
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd
import pytest

from cosim.cli import main
from cosim.runs.jsonfile import loads_strict
from cosim.world.observation import OUTCOMES
from sumo_net import load_scenario

ROOT = Path(__file__).resolve().parents[2]
README = ROOT / "README.md"
SECTION = "## Using it"
TPCAP_CASE = ROOT / "tests" / "sumo_net" / "data" / "tpcap" / "Case4.csv"


def usage_commands(text: str | None = None) -> list[str]:
    """The commands of the first ```bash block of the README's "Using it" section, one per line,
    without their comments and with single spaces."""
    text = README.read_text(encoding="utf-8") if text is None else text
    start = text.index(SECTION)
    end = text.find("\n## ", start + len(SECTION))
    section = text[start : end if end >= 0 else len(text)]
    block = re.search(r"```bash\n(.*?)```", section, flags=re.DOTALL)
    assert block is not None, f"README.md's {SECTION!r} section has no ```bash block"
    lines = (shlex.split(line, comments=True) for line in block.group(1).splitlines())
    return [" ".join(words) for words in lines if words]


def strict_json(path: Path) -> object:
    """``path`` parsed by a reader that refuses ``Infinity``, ``-Infinity`` and ``NaN``."""
    return loads_strict(path.read_text(encoding="utf-8"), str(path))


@dataclass(frozen=True)
class Step:
    """How the test runs one README command: ``argv`` replaces the README's words where given
    (why: ``because``); ``code`` is the exit code it must give; ``check`` looks at what it wrote
    (``check(cwd, stdout, stderr)``)."""

    check: Callable[[Path, str, str], None]
    argv: tuple[str, ...] | None = None
    because: str = ""
    code: int = 0
    env: dict[str, str | None] = field(default_factory=dict)


def _run_folder(name: str) -> Callable[[Path, str, str], None]:
    def check(cwd: Path, out: str, err: str) -> None:
        summary = strict_json(cwd / name / "summary.json")
        assert isinstance(summary, dict)
        assert summary["outcome"] in OUTCOMES
        assert (cwd / name / "steps.parquet").is_file()
        assert (cwd / name / "figures" / "navigation.png").is_file()
        assert f"→ {name}" in out

    return check


def _plan(cwd: Path, out: str, err: str) -> None:
    info = strict_json(cwd / "out/plan-e1/plan.json")
    assert isinstance(info, dict) and info["scenario"] == "e1" and info["marks"] > 0
    assert json.loads(out) == info  # the printed plan is the written one
    for png in info["figures"]:
        assert (cwd / "out/plan-e1" / png).is_file()


def _import_tpcap(cwd: Path, out: str, err: str) -> None:
    assert load_scenario(cwd / "case4.toml").obstacles
    assert "case4.toml" in out


def _busy(cwd: Path, out: str, err: str) -> None:
    _run_folder("out/busy4")(cwd, out, err)
    tracks = pd.read_parquet(cwd / "out/busy4/tracks.parquet")
    assert set(tracks["kind"]) == {"car", "person"}, "busy:4 draws cars and people on foot"
    summary = strict_json(cwd / "out/busy4/summary.json")
    assert isinstance(summary, dict) and "min_person_clearance_m" in summary


def _gui(cwd: Path, out: str, err: str) -> None:
    assert err.startswith("parkcosim: error: --gui needs a display"), err
    assert "Traceback" not in err
    assert not (cwd / "out" / "r17").exists()
    assert not [p for p in (cwd / "out").iterdir() if p.name.startswith(".r17")]


def _compare(cwd: Path, out: str, err: str) -> None:
    header = out.splitlines()[1].split()
    assert header[:3] == ["paper", "smooth", "replan"], out
    assert "smooth/paper" in header and "replan/paper" in header
    for metric in ("outcome", "switches", "min_clearance_m"):
        assert re.search(rf"^{metric}\s", out, flags=re.MULTILINE), (metric, out)


def _batch(cwd: Path, out: str, err: str) -> None:
    batch = cwd / "out" / "batch"
    frame = pd.read_parquet(batch / "metrics.parquet")
    assert sorted(frame["run_id"]) == [
        "e1__smooth__s0", "random-16__smooth__s0", "random-17__smooth__s0",
    ]  # fmt: skip
    assert "3 runs: 0 already done" in out


def _analyze_summary(cwd: Path, out: str, err: str) -> None:
    assert "smooth" in out and "success" in out


def _analyze_csv(cwd: Path, out: str, err: str) -> None:
    frame = pd.read_csv(cwd / "metrics.csv")
    assert sorted(frame["run_id"]) == ["e2", "e2-paper"]
    assert "metrics of 2 runs → metrics.csv" in out


def _figures(cwd: Path, out: str, err: str) -> None:
    drawn = [Path(line) for line in out.splitlines()]
    assert drawn and all(p.parent.name == "figures" and p.is_file() for p in drawn)


def _train(cwd: Path, out: str, err: str) -> None:
    assert err.startswith("parkcosim: error:") and "rounds" in err, err
    assert not (cwd / "out" / "tracker.pt").exists()


#: every command of the README block (as written, comment left off) -> how the test runs it
COMMANDS: dict[str, Step] = {
    "parkcosim plan e1 --out out/plan-e1": Step(_plan),
    "parkcosim run e2 --policy smooth --seed 0 --out out/e2": Step(_run_folder("out/e2")),
    "parkcosim run e2 --policy paper --out out/e2-paper": Step(_run_folder("out/e2-paper")),
    "parkcosim run e3 --out out/e3": Step(_run_folder("out/e3")),
    "parkcosim run e2 --policy replan --out out/e2-replan": Step(_run_folder("out/e2-replan")),
    "parkcosim run docs/examples/van_in_the_aisle.toml --policy replan --out out/van": Step(
        _run_folder("out/van")
    ),
    "parkcosim import-tpcap Case4.csv --out case4.toml": Step(_import_tpcap),
    "parkcosim run Case4.csv --out out/case4": Step(_run_folder("out/case4")),
    "parkcosim run busy:4 --out out/busy4": Step(_busy),
    "parkcosim run random:17 --out out/r17 --gui": Step(
        _gui,
        code=2,
        env={"DISPLAY": None, "WAYLAND_DISPLAY": None},
        because="no display here: the clean error, at once, nothing written",
    ),
    "parkcosim compare e2": Step(_compare),
    "parkcosim batch --scenarios e1,e2,random:0-199 --policy paper,smooth,replan --out out/batch "
    "--workers 2": Step(
        _batch,
        argv=(
            "batch",
            "--scenarios",
            "e1,random:16-17",
            "--policy",
            "smooth",
            "--out",
            "out/batch",
            "--workers",
            "2",
            "--quiet",
        ),  # fmt: skip
        because="612 runs take hours: a built-in and a 2-seed range that holds random:17",
    ),
    "parkcosim analyze out/batch --summary": Step(_analyze_summary),
    "parkcosim analyze out/e2 out/e2-paper --csv metrics.csv": Step(_analyze_csv),
    "parkcosim figures out/batch/runs/random-17__smooth__s0": Step(_figures),
    "parkcosim train-nn --seed 0 --out out/tracker.pt": Step(
        _train,
        argv=("train-nn", "--seed", "0", "--out", "out/tracker.pt", "--rounds", "-1"),
        code=2,
        because="training takes minutes: the same options reach the training's own checks",
    ),
}


def test_the_table_knows_every_line_of_the_block_and_no_other() -> None:
    lines = usage_commands()
    unknown = [line for line in lines if line not in COMMANDS]
    assert not unknown, (
        f"README.md's {SECTION!r} block has commands tests/cosim/test_readme_usage.py does not "
        f"run: {unknown}; add each to COMMANDS (with a check of what it writes)"
    )
    stale = [line for line in COMMANDS if line not in lines]
    assert not stale, f"COMMANDS has lines the README no longer has: {stale}; remove them"
    assert all(line.startswith("parkcosim ") for line in lines)


def test_the_block_is_parsed_line_by_line_without_comments() -> None:
    text = "## Using it\n\n```bash\nparkcosim a  --b c   # note\n\nparkcosim d\n```\n## Next\n"
    assert usage_commands(text) == ["parkcosim a --b c", "parkcosim d"]


@pytest.mark.sumo
@pytest.mark.slow
def test_every_documented_command_runs_as_written(tmp_path, monkeypatch, capsys) -> None:
    shutil.copytree(ROOT / "docs" / "examples", tmp_path / "docs" / "examples")
    shutil.copy(TPCAP_CASE, tmp_path / "Case4.csv")
    monkeypatch.chdir(tmp_path)
    lines = usage_commands()
    assert [line for line in lines if line not in COMMANDS] == []  # see the test above
    for line in lines:
        step = COMMANDS[line]
        argv = list(step.argv) if step.argv is not None else shlex.split(line)[1:]
        with monkeypatch.context() as env:
            for name, value in step.env.items():
                if value is None:
                    env.delenv(name, raising=False)
                else:
                    env.setenv(name, value)
            if step.env:
                env.setattr(sys, "platform", "linux")  # the display check is the Linux one
            code = main(argv)
        out, err = capsys.readouterr()
        assert code == step.code, f"{line!r} ran as {argv}: exit {code}\n{out}\n{err}"
        step.check(tmp_path, out, err)
    written = sorted(tmp_path.rglob("*.json"))
    kinds = {p.name if p.parent.name != "failed" else "failed/*.json" for p in written}
    assert {"summary.json", "plan.json"} <= kinds
    for path in written:
        strict_json(path)
