"""The world/driver seam in real SUMO: ParkingSim's reset/step, events, closing on errors, and
drivers other than the paper's stack."""

from __future__ import annotations

import numpy as np
import pytest

from control import Command
from cosim import Action, ParkingSim, PursuitDriver, RunConfig, ScriptedDriver, run_scenario
from cosim.errors import SimulationError
from cosim.world.observation import Events, Observation
from sumo_net import builtin_scenario

pytestmark = pytest.mark.sumo


def test_reset_and_step_give_typed_observations_and_events():
    scenario = builtin_scenario("e1")
    with ParkingSim(scenario, RunConfig()) as sim:
        obs = sim.reset(seed=0)
        assert isinstance(obs, Observation)
        assert obs.step == 0 and obs.t == 0.0
        assert (obs.ego.x, obs.ego.y) == (scenario.ego_start.x, scenario.ego_start.y)
        assert len(obs.sonar) == sim.config.sonar.n_beams
        assert sim.context.parked.shape == (len(scenario.occupied), 4, 2)
        assert obs.others.parked.sum() == len(scenario.occupied)
        for k in range(1, 21):
            obs, events = sim.step(Command(0.0, 1.0))
            assert isinstance(events, Events) and not events.done
            assert obs.step == k
        assert obs.ego.v == pytest.approx(2.0)  # 1 m/s^2 for 2 s from standing
        assert obs.t == pytest.approx(2.0)
        moved = np.hypot(obs.ego.x - scenario.ego_start.x, obs.ego.y - scenario.ego_start.y)
        assert moved == pytest.approx(2.0, abs=0.05)  # 1/2 a t^2
        # reset starts a fresh episode on the same (already built) files
        again = sim.reset(seed=0)
        assert again.step == 0 and again.ego.v == 0.0


def test_sim_closes_sumo_when_the_driver_raises():
    class Boom(RuntimeError):
        pass

    sim = ParkingSim(builtin_scenario("e1"), RunConfig())
    with pytest.raises(Boom), sim:
        sim.reset()
        raise Boom
    assert sim._adapter is None  # SUMO was closed on the way out
    with pytest.raises(SimulationError, match="reset"):
        sim.step(Command(0.0, 0.0))
    with ParkingSim(builtin_scenario("e1"), RunConfig()) as fresh:  # and SUMO starts again
        assert fresh.reset().step == 0


def test_a_bad_seed_is_refused_with_our_error():
    with pytest.raises(Exception, match="seed must be an integer >= 0"):
        RunConfig(seed=-3)


def test_scripted_driver_hits_the_lot_boundary_and_the_run_ends_there():
    # full throttle, wheel hard left from e1's start: it leaves the aisle into the lot edge
    raw = run_scenario(builtin_scenario("e1"), driver=ScriptedDriver([(0.6, 2.0)] * 400))
    s = raw.summary
    assert s["outcome"] == "collision"
    assert s["driver"] == "ScriptedDriver"
    assert s["steps"] < 400
    assert raw.path.shape == (0, 2)  # a driver without a plan


def test_pursuit_driver_without_avoider_parks_in_the_static_lot():
    raw = run_scenario(
        builtin_scenario("e1"), RunConfig(tracker="pure-pursuit"), driver=PursuitDriver()
    )
    assert raw.summary["outcome"] == "reached_goal"
    assert raw.summary["fc_steps"] == 0
    assert raw.summary["min_clearance_m"] > 0.3


def test_an_action_with_give_up_ends_the_run_as_no_path_once_stopped():
    stop = Action(Command(0.0, -3.0), give_up="test: nothing drivable")
    raw = run_scenario(builtin_scenario("e1"), driver=ScriptedDriver([stop] * 50))
    assert raw.summary["outcome"] == "no_path"
    assert raw.summary["no_path_reason"] == "test: nothing drivable"
    assert raw.summary["steps"] == 2  # said at step 0 (standing still), ended at step 1


def test_replan_policy_is_deterministic_and_says_how_often_it_refreshed():
    # the refresh period comes from the grid's size, never from the wall clock
    config = RunConfig(seed=0, policy="replan")
    a = run_scenario(builtin_scenario("e2"), config)
    b = run_scenario(builtin_scenario("e2"), config)
    assert a.steps == b.steps
    s = a.summary
    assert s["outcome"] == "reached_goal" and s["switches"] <= 2
    assert s["min_clearance_m"] >= 0.5  # to the car pulling out and to the parked ones
    assert s["field_refreshes"] >= 1 and s["field_refresh_every_periods"] >= 1
