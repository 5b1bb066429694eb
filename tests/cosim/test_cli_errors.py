"""Every bad invocation ends with one ``parkcosim: error: ...`` line and exit code 2, no traceback.

The table covers what a new user types wrong: scenarios, options, seeds, output folders, run
folders. Runs in-process (``main(argv)``) so the table stays cheap; argparse's own errors go
through the same format.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

from cosim.cli import main
from cosim.errors import CosimError, SimulationError
from cosim.runs.batch import BatchError, check_specs
from cosim.world.adapter import SumoAdapter, check_display
from sumo_net import ScenarioError

BAD = [
    (["run", "e1", "--seed", "-3", "--out", "{tmp}/r"], "seed must be an integer >= 0"),
    (["run", "e1", "--out", "{file}/r"], "cannot write"),
    (["plan", "e1", "--out", "{file}/p"], "cannot write"),
    (["run", "e9", "--out", "{tmp}/r"], "scenario 'e9' is unknown"),
    (["run", "e1", "--policy", "fast", "--out", "{tmp}/r"], "invalid choice: 'fast'"),
    (["run", "e1", "--seed", "one", "--out", "{tmp}/r"], "invalid int value: 'one'"),
    (["run", "e1"], "--out"),
    (["run", "e1", "--out", "{tmp}/r", "--resolution", "0"], "resolution"),
    (["plan", "e1", "--out", "{tmp}/p", "--method", "nope"], "nope"),
    (["run", "{tmp}/missing.toml", "--out", "{tmp}/r"], "missing.toml"),
    (["figures", "{tmp}/not-a-run"], "not-a-run"),
    (["analyze", "{tmp}"], "{tmp}"),
    (["batch", "--scenarios", "random:5-2", "--out", "{tmp}/b"], "random:5-2"),
    (["frobnicate"], "invalid choice: 'frobnicate'"),
]


@pytest.mark.parametrize(("args", "message"), BAD, ids=[" ".join(a[:3]) for a, _ in BAD])
def test_bad_invocations_end_in_one_error_line(tmp_path, capsys, args, message):
    afile = tmp_path / "afile"
    afile.write_text("not a folder\n")

    def fill(text: str) -> str:
        return text.replace("{tmp}", str(tmp_path)).replace("{file}", str(afile))

    try:
        code = main([fill(a) for a in args])
    except SystemExit as exc:  # argparse exits itself
        code = exc.code
    err = capsys.readouterr().err
    assert code == 2
    assert err.startswith("parkcosim: error:"), err
    assert "Traceback" not in err
    assert fill(message) in err
    assert not (tmp_path / "r").exists()  # nothing half-written


# -- a batch refuses a bad scenario or policy list before it starts -----------------------------

BAD_BATCHES = [
    (["--scenarios", "e1,e9"], ["'e9'", "unknown"]),
    (["--scenarios", "e1,{tmp}/missing.toml"], ["missing.toml"]),
    (["--scenarios", "e1,{tmp}/broken.toml"], ["broken.toml"]),
    (["--scenarios", "e1,random:5-2"], ["random:5-2", "empty"]),
    (["--scenarios", "random:x"], ["random:x"]),
    (["--scenarios", "nosuchgenerator:0-3"], ["nosuchgenerator:0-3", "and 3 more seeds"]),
    (["--scenarios", "e1", "--policy", "paper,fast"], ["'fast'"]),
    (
        ["--scenarios", "e9,random:3-1,{tmp}/missing.toml", "--policy", "slow"],
        ["4 bad entries", "'e9'", "random:3-1", "missing.toml", "'slow'"],
    ),
]


@pytest.mark.parametrize(("args", "needles"), BAD_BATCHES, ids=[a[1] for a, _ in BAD_BATCHES])
def test_a_bad_batch_is_refused_before_its_folder_exists(tmp_path, capsys, args, needles):
    (tmp_path / "broken.toml").write_text("this is = = not toml\n")
    fill = [a.replace("{tmp}", str(tmp_path)) for a in args]
    code = main(["batch", *fill, "--out", str(tmp_path / "out" / "b"), "--quiet"])
    err = capsys.readouterr().err
    assert code == 2
    assert err.startswith("parkcosim: error: the batch has"), err
    assert "Traceback" not in err
    for needle in needles:
        assert needle.replace("{tmp}", str(tmp_path)) in err, (needle, err)
    assert not (tmp_path / "out").exists()  # neither the batch folder nor its parent


def _tree(root: Path) -> dict[str, tuple[bytes, int]]:
    """Every file under ``root`` with its bytes and modification time [ns]."""
    return {
        str(p.relative_to(root)): (p.read_bytes(), p.stat().st_mtime_ns)
        for p in sorted(root.rglob("*"))
        if p.is_file()
    }


def test_a_refused_batch_leaves_an_existing_batch_folder_untouched(tmp_path, capsys):
    out = tmp_path / "b"
    run = out / "runs" / "e1__paper__s0"
    run.mkdir(parents=True)
    (run / "summary.json").write_text('{"outcome": "reached_goal"}\n')
    (run / "steps.parquet").write_bytes(b"finished run")
    (out / "failed").mkdir()
    (out / "failed" / "e2__paper__s0.json").write_text('{"ref": "e2"}\n')
    (out / "metrics.parquet").write_bytes(b"metrics of the finished runs")
    before = _tree(out)
    dirs_before = sorted(str(p) for p in out.rglob("*"))

    code = main(["batch", "--scenarios", "e1,e9", "--policy", "paper", "--out", str(out)])

    assert code == 2
    assert "'e9'" in capsys.readouterr().err
    assert _tree(out) == before
    assert sorted(str(p) for p in out.rglob("*")) == dirs_before  # no temp files, no folders


@pytest.mark.parametrize(("scenario", "needle"), [("e9", "'e9'"), ("e1,e2", "one scenario")])
def test_compare_refuses_a_bad_scenario_before_any_run(tmp_path, capsys, scenario, needle):
    code = main(["compare", scenario, "--out", str(tmp_path / "cmp"), "--quiet"])
    assert code == 2
    assert needle in capsys.readouterr().err
    assert not (tmp_path / "cmp").exists()


# -- --gui without a display ---------------------------------------------------------------------


def test_gui_without_a_display_fails_at_once(tmp_path, capsys, monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr(sys, "platform", "linux")
    code = main(["run", "e1", "--gui", "--out", str(tmp_path / "out" / "r")])
    err = capsys.readouterr().err
    assert code == 2
    assert err.startswith("parkcosim: error: --gui needs a display"), err
    assert "DISPLAY" in err and "without --gui" in err and "xvfb" in err.lower()
    assert list(tmp_path.iterdir()) == []  # nothing behind, not even the parent of --out


def test_the_display_check_passes_where_sumo_gui_can_open_a_window() -> None:
    check_display({"DISPLAY": ":0"}, "linux")
    check_display({"WAYLAND_DISPLAY": "wayland-0"}, "linux")
    check_display({}, "darwin")
    check_display({}, "win32")
    with pytest.raises(CosimError, match="DISPLAY"):
        check_display({"DISPLAY": ""}, "linux")


def test_the_adapter_refuses_sumo_gui_without_a_display(tmp_path, monkeypatch) -> None:
    cfg = tmp_path / "lot.sumocfg"
    cfg.write_text("<configuration/>\n")  # never read: the display check comes first
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr(sys, "platform", "linux")
    with pytest.raises(SimulationError, match="needs a display"):
        SumoAdapter(cfg, gui=True).start()


def test_the_batch_check_asks_the_runs_resolver_so_any_generator_is_checked() -> None:
    def resolve(ref: str) -> object:  # a generator "busy" that knows seeds 0..2
        name, _, seed = ref.partition(":")
        if name == "busy" and seed.isdigit() and int(seed) <= 2:
            return ref
        raise ScenarioError(f"scenario {ref!r} is unknown")

    specs = check_specs("busy:0-2,busy:1", "paper", seed=4, resolve=resolve)
    assert [s.run_id for s in specs] == [
        "busy-0__paper__s4",
        "busy-1__paper__s4",
        "busy-2__paper__s4",
    ]
    with pytest.raises(BatchError, match=r"'busy:1-4': scenario 'busy:3' is unknown \(and 1 more"):
        check_specs("busy:1-4", "paper", resolve=resolve)
