"""Every bad invocation ends with one ``parkcosim: error: ...`` line and exit code 2, no traceback.

The table covers what a new user types wrong: scenarios, options, seeds, output folders, run
folders. Runs in-process (``main(argv)``) so the table stays cheap; argparse's own errors go
through the same format.
"""

from __future__ import annotations

import pytest

from cosim.cli import main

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
