"""`parkcosim plan`: the paper's Figs. 1, 2, 4-6 and plan.json, from the real netconvert."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from cosim.cli import main
from planner import METHODS

pytestmark = pytest.mark.sumo


def test_plan_writes_figures_and_plan_json(tmp_path):
    out = tmp_path / "plan"
    assert main(["plan", "e1", "--out", str(out), "--resolution", "0.2"]) == 0
    info = json.loads((out / "plan.json").read_text())
    assert info["grid_shape"] == [165, 350]  # 33 m x 70 m lot at 0.2 m
    assert info["method"] in METHODS
    assert info["no_path"] is None and info["parked_as"] in ("nose-in", "back-in")
    assert info["marks"] >= 20 and 45.0 < info["path_length_m"] < 80.0
    for name in ("sensed_car_park", "potential_field", "vector_field", "path"):
        assert (out / "figures" / f"{name}.png").stat().st_size > 10_000
    assert (out / "sumo" / "lot.net.xml").is_file()  # written by the real netconvert


def test_plan_with_the_papers_method_on_a_coarse_grid(tmp_path):
    out = tmp_path / "gs"
    code = main(["plan", "e1", "--out", str(out), "--resolution", "0.5", "--method", "direct"])
    assert code == 0
    assert json.loads((out / "plan.json").read_text())["method"] == "direct"


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["plan", "e9", "--out", "{tmp}/x"], "scenario 'e9' is unknown"),
        (["plan", "e1", "--out", "{tmp}/x", "--method", "nope"], "nope"),
        (["plan", "e1", "--out", "{tmp}/x", "--resolution", "-1"], "resolution"),
        (["analyze", "{tmp}"], "{tmp}"),
    ],
)
def test_cli_errors_are_one_line_without_traceback(tmp_path, args, message):
    argv = [a.replace("{tmp}", str(tmp_path)) for a in args]
    proc = subprocess.run(
        [sys.executable, "-m", "cosim", *argv], capture_output=True, text=True, timeout=120
    )
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    assert proc.stderr.startswith("parkcosim: error:")
    assert message.replace("{tmp}", str(tmp_path)) in proc.stderr
