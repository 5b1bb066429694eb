"""E1 and E2 end to end in real SUMO (libsumo): the paper's experiments, both policies."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from control import VehicleParams, VehicleState
from cosim import RunConfig, ScriptedDriver, read_run, run_scenario, run_to_dir, simulate
from cosim.errors import CosimError
from cosim.runs.frames import RunResult
from cosim.runs.recorder import STEP_COLUMNS
from cosim.world.adapter import SumoAdapter, from_sumo_pose
from sumo_net import build, builtin_scenario, load_scenario

pytestmark = pytest.mark.sumo

MIN_CLEARANCE = 0.3  # [m] the bound for the smooth policy
LOTS = Path(__file__).parent / "lots"


@pytest.fixture(scope="module")
def runs():
    """Each built-in with each policy, simulated once for the whole module."""
    return {
        (name, policy): simulate(name, RunConfig(seed=0, policy=policy))
        for name in ("e1", "e2")
        for policy in ("smooth", "paper")
    }


def acting(steps: pd.DataFrame) -> np.ndarray:
    """The acting controller per step: NN, or FC (FC or a blend towards it)."""
    return np.where(steps["mode"].astype(str) == "NN", "NN", "FC")


def test_steps_have_the_documented_columns(runs):
    steps = runs[("e1", "smooth")].steps
    assert list(steps.columns) == list(STEP_COLUMNS)
    assert steps["step"].tolist() == list(range(len(steps)))
    np.testing.assert_allclose(np.diff(steps["t"]), 0.1, atol=1e-9)


def test_e1_smooth_parks_without_the_fuzzy_controller(runs):
    s = runs[("e1", "smooth")].summary
    assert s["outcome"] == "reached_goal"
    assert s["final_position_error_m"] <= 0.5
    assert s["final_heading_error_rad"] <= math.radians(10)
    assert s["min_clearance_m"] >= MIN_CLEARANCE
    assert s["switches"] == 0 and s["fc_steps"] == 0
    assert s["parked_as"] in ("nose-in", "back-in") and not s["stalled"]


def test_a_run_standing_short_of_the_goal_ends_early_as_stalled():
    # a driver that drives 3 s and then stands: the run ends stall_time after it stopped,
    # not at the scenario's 180 s timeout
    driver = ScriptedDriver([(0.0, 1.0)] * 15 + [(0.0, -3.0)] * 15)
    raw = run_scenario(builtin_scenario("e1"), RunConfig(seed=0, stall_time=2.0), driver=driver)
    result = RunResult.from_raw(raw)
    s, steps = result.summary, result.steps
    assert s["outcome"] == "timeout" and s["stalled"]
    assert s["sim_time_s"] < 6.0
    assert (steps["v"].abs().iloc[-20:] <= 0.05).all()


def test_the_stall_clock_holds_while_a_car_moves_near_the_ego():
    # the ego stands from the start; a car pulls out of a bay 15 m away and drives off along the
    # aisle. Counted from the start the run would stall at 3 s; held while the car moves within
    # stall_radius it stalls seconds later (stall_radius=0: at 3 s, as before the hold)
    scenario = load_scenario(str(LOTS / "pull_out_near.toml"))
    ends = {}
    for radius in (RunConfig().stall_radius, 0.0):
        config = RunConfig(seed=0, stall_time=3.0, stall_radius=radius)
        s = RunResult.from_raw(run_scenario(scenario, config, driver=ScriptedDriver([]))).summary
        assert s["outcome"] == "timeout" and s["stalled"]
        ends[radius] = s["sim_time_s"]
    assert ends[0.0] == pytest.approx(3.0, abs=0.15)
    assert ends[RunConfig().stall_radius] > ends[0.0] + 3.0


def test_stall_time_must_be_positive():
    with pytest.raises(CosimError, match="stall_time"):
        RunConfig(stall_time=0.0)
    with pytest.raises(CosimError, match="stall_radius"):
        RunConfig(stall_radius=-1.0)


def test_e2_smooth_avoids_the_crossing_car_and_hands_back(runs):
    result = runs[("e2", "smooth")]
    s, steps = result.summary, result.steps
    assert s["outcome"] == "reached_goal"
    assert s["min_clearance_m"] >= MIN_CLEARANCE
    act = acting(steps)
    takeovers = np.nonzero((act[1:] == "FC") & (act[:-1] == "NN"))[0] + 1
    assert len(takeovers) >= 1
    # every take-over happens because the leaving car really is on the path (predicted on it,
    # or standing across the route ahead: "wait")
    assert steps["conflict"].to_numpy()[takeovers].all()
    assert set(steps["reason"].to_numpy()[takeovers]) <= {"conflict", "wait"}
    # ... and the NN drives again at the end
    assert act[-1] == "NN"
    # the car that crossed is a real SUMO vehicle that moved during the run
    moving = result.tracks[~result.tracks["parked"]]
    assert moving["id"].str.startswith("leave_").any()


@pytest.mark.parametrize("name", ["e1", "e2"])
def test_paper_policy_parks_too_and_switches_hard(runs, name):
    paper = runs[(name, "paper")].summary
    assert paper["outcome"] == "reached_goal"
    assert paper["min_clearance_m"] >= MIN_CLEARANCE
    # the paper's hard switch never blends; ours does where the avoider takes over (waiting
    # for a car across the route is braking at once, not a blend)
    assert "blend" not in set(runs[(name, "paper")].steps["mode"].astype(str))
    steps = runs[(name, "smooth")].steps
    reasons = set(steps["reason"].astype(str))
    assert not reasons & {"conflict", "emergency"} or "blend" in set(steps["mode"].astype(str))


def test_same_seed_gives_identical_steps(runs, tmp_path):
    again = simulate("e2", RunConfig(seed=0, policy="smooth"))
    pd.testing.assert_frame_equal(again.steps, runs[("e2", "smooth")].steps)
    pd.testing.assert_frame_equal(again.tracks, runs[("e2", "smooth")].tracks)


def test_run_folder_round_trip_and_refusal(tmp_path):
    out = tmp_path / "run"
    summary = run_to_dir("e1", out, seed=0, policy="smooth", figures=False)
    for name in ("steps.parquet", "tracks.parquet", "summary.json", "plan.npz"):
        assert (out / name).is_file()
    back = read_run(out)
    assert back.summary == json.loads((out / "summary.json").read_text())
    assert back.summary["outcome"] == summary["outcome"]
    assert len(back.steps) == summary["steps"]
    # a second run into the same folder is refused and leaves the first untouched
    before = (out / "steps.parquet").read_bytes()
    cli = [sys.executable, "-m", "cosim", "run", "e1", "--out", str(out), "--no-figures"]
    proc = subprocess.run(cli, capture_output=True, text=True)
    assert proc.returncode == 2
    assert "not empty" in proc.stderr and "Traceback" not in proc.stderr
    assert (out / "steps.parquet").read_bytes() == before
    # a failing run with --force (bad scenario file) does not destroy the finished one either
    bad = tmp_path / "bad.toml"
    bad.write_text(
        'name = "bad"\n[lot]\nrows = 0\nbays_per_row = 10\n'
        '[ego]\nstart = "entrance"\ngoal_bay = "r0b0"\n'
    )
    cli = [sys.executable, "-m", "cosim", "run", str(bad), "--out", str(out), "--force"]
    proc = subprocess.run(cli, capture_output=True, text=True)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert "lot.rows" in proc.stderr
    assert (out / "steps.parquet").read_bytes() == before


def test_cli_run_writes_figures(tmp_path):
    out = tmp_path / "e1"
    proc = subprocess.run(
        [sys.executable, "-m", "cosim", "run", "e1", "--out", str(out)],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 0, proc.stderr
    assert "reached_goal" in proc.stdout
    for name in ("navigation.png", "controls.png"):
        assert (out / "figures" / name).stat().st_size > 10_000


def test_adapter_places_the_ego_where_our_state_says(tmp_path):
    scenario = builtin_scenario("e1")
    built = build(scenario, tmp_path)
    params = VehicleParams()
    with SumoAdapter(built.sumocfg_file, seed=0) as sim:
        sim.warm_up({f"parked_{b}" for b in scenario.occupied})
        state = VehicleState(20.0, 24.75, 0.3, 1.0, 0.0)
        sim.add_ego(state, "a1e")
        for k in range(5):  # off-lane poses too; moveToXY in every step
            state = VehicleState(20.0 + k, 24.75 + 0.2 * k, 0.3 - 0.5 * k, 1.0, 0.0)
            sim.place_ego(state)
            sim.step()
            x, y, psi = sim.ego_pose()
            assert (x, y) == pytest.approx((state.x, state.y), abs=1e-6)
            assert math.cos(psi - state.psi) == pytest.approx(1.0, abs=1e-9)
        fx, fy = sim.api.vehicle.getPosition("ego")
        assert from_sumo_pose(fx, fy, sim.api.vehicle.getAngle("ego"), params)[0] == pytest.approx(
            state.x, abs=1e-6
        )
        traffic = sim.traffic()
        assert "ego" not in traffic.ids
        assert traffic.parked.all() and len(traffic) == len(scenario.occupied)


def test_run_folder_carries_its_scenario_and_redraws_figures(tmp_path):
    out = tmp_path / "r"
    run_to_dir("random:17", out, seed=0, policy="smooth", figures=False)
    assert not (out / "figures").exists()
    # the stored scenario repeats the run exactly
    again = simulate(str(out / "scenario.toml"), RunConfig(seed=0, policy="smooth"))
    pd.testing.assert_frame_equal(again.steps, read_run(out).steps)
    # figures drawn afterwards from the folder alone; the run's files are untouched
    before = {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()}
    proc = subprocess.run(
        [sys.executable, "-m", "cosim", "figures", str(out)], capture_output=True, text=True
    )
    assert proc.returncode == 0, proc.stderr
    for name in ("navigation.png", "controls.png"):
        assert (out / "figures" / name).stat().st_size > 10_000
    assert {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()} == before
    # a folder that is not a run: a one-line error
    proc = subprocess.run(
        [sys.executable, "-m", "cosim", "figures", str(tmp_path)], capture_output=True, text=True
    )
    assert proc.returncode == 2 and "not a run folder" in proc.stderr
