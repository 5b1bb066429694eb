"""Fuzzy avoider: behaviour in typical scenes, sectors, fallback, golden output table."""

from __future__ import annotations

import math

import numpy as np
import pytest

from control import Command, ControlError, VehicleParams, VehicleState, footprint, step_vehicle
from control.fuzzy import FuzzyAvoider, sector_ranges
from control.mamdani import And, Expr, Is, LinguisticVariable, MamdaniEngine, Not, Or, Rule
from control.sonar import SonarConfig, sonar_scan

# 12 beams every 30 degrees, one straight ahead (the sonar's default layout), written out here
ANGLES = np.deg2rad([-150, -120, -90, -60, -30, 0, 30, 60, 90, 120, 150, 180])
FAR = 8.0  # [m] max range


def scan(**by_degree: float) -> np.ndarray:
    """Ranges [m]: max range except the given beams (key 'd30' = +30 deg, 'm30' = -30 deg)."""
    r = np.full(ANGLES.size, FAR)
    for key, value in by_degree.items():
        deg = int(key[1:]) * (-1 if key[0] == "m" else 1)
        r[int(np.argmin(np.abs(np.rad2deg(ANGLES) - deg)))] = value
    return r


@pytest.fixture(scope="module")
def avoider() -> FuzzyAvoider:
    return FuzzyAvoider.default(max_range=FAR)


def test_sectors_from_beam_angles() -> None:
    r = scan(d0=5.0, d30=3.0, d90=6.0, m60=2.0, d180=0.1)
    left, front, right = sector_ranges(r, ANGLES)
    assert (left, front, right) == (3.0, 3.0, 2.0)  # 30 deg is in front and left; 180 ignored
    # angles given in [0, 2 pi) are wrapped
    assert sector_ranges(r, np.mod(ANGLES, 2 * np.pi)) == (left, front, right)
    with pytest.raises(ControlError, match="beam_angles"):
        sector_ranges(r, ANGLES[:5])
    with pytest.raises(ControlError, match="left sector"):
        sector_ranges([1.0, 1.0], [0.0, -1.0])


def test_obstacle_ahead_left_steers_right_and_slows(avoider: FuzzyAvoider) -> None:
    for speed in (1.0, 2.0, 3.0):  # [m/s]
        cmd, fired = avoider.command(scan(d0=3.0, d30=2.0, d60=2.5), ANGLES, 0.0, speed)
        assert fired
        assert cmd.steer < -0.3
        assert cmd.accel < -0.5
    # at a crawl it keeps rolling gently (a standing car cannot steer away): only the "creep"
    # set (triangle 0, 0.3, 0.6 m/s^2, centroid 0.3) fires for the acceleration
    for speed in (0.0, 0.3):
        cmd, _ = avoider.command(scan(d0=3.0, d30=2.0, d60=2.5), ANGLES, 0.0, speed)
        assert cmd.steer < -0.3
        assert cmd.accel == pytest.approx(0.3, abs=1e-12)
    # even when the mark is to the left, the obstacle wins
    cmd, _ = avoider.command(scan(d0=3.0, d30=1.5, d60=2.0), ANGLES, 0.5, 1.0)
    assert cmd.steer < -0.2


def test_obstacle_ahead_right_steers_left(avoider: FuzzyAvoider) -> None:
    cmd, fired = avoider.command(scan(d0=3.0, m30=2.0, m60=2.5), ANGLES, 0.0, 1.0)
    assert fired and cmd.steer > 0.2 and cmd.accel < 0


def test_clear_ahead_mark_left_steers_left(avoider: FuzzyAvoider) -> None:
    cmd, fired = avoider.command(scan(), ANGLES, 0.8, 1.0)
    assert fired
    assert cmd.steer > 0.2
    cmd_r, _ = avoider.command(scan(), ANGLES, -0.8, 1.0)
    assert cmd_r.steer == pytest.approx(-cmd.steer, abs=1e-9)  # mirror symmetry
    # a bearing given outside (-pi, pi] is wrapped: 0.8 + 2 pi is still to the left
    assert avoider.command(scan(), ANGLES, 0.8 + 2 * math.pi, 1.0)[0].steer > 0.2


def test_all_far_mark_ahead_goes_straight_and_accelerates(avoider: FuzzyAvoider) -> None:
    cmd, fired = avoider.command(scan(), ANGLES, 0.0, 1.0)
    assert fired
    assert abs(cmd.steer) < 1e-3
    assert cmd.accel > 0.5


def test_outputs_stay_in_limits(avoider: FuzzyAvoider) -> None:
    rng = np.random.default_rng(7)
    for _ in range(200):
        ranges = rng.uniform(0.0, 10.0, ANGLES.size)
        cmd, fired = avoider.command(ranges, ANGLES, rng.uniform(-4, 4), rng.uniform(0, 4))
        assert fired  # the default rule base covers every valid input
        assert -0.6 <= cmd.steer <= 0.6
        assert -3.0 <= cmd.accel <= 1.0


def test_no_rule_fired_gives_explicit_brake(avoider: FuzzyAvoider) -> None:
    cmd, fired = avoider.command(scan(d0=math.nan), ANGLES, 0.0, 1.0)
    assert (cmd, fired) == (Command(steer=0.0, accel=-3.0), False)
    cmd, fired = avoider.command(scan(), ANGLES, math.nan, 1.0)
    assert not fired and cmd.accel == -3.0
    # an incomplete rule base: only "front near" has a rule; a free road fires nothing
    d = {"near": avoider.engine.inputs["front"].terms["near"]}
    inputs = [LinguisticVariable.linspace(n, 0.0, FAR, 81, d) for n in ("left", "front", "right")]
    inputs += [avoider.engine.inputs["bearing"], avoider.engine.inputs["speed"]]
    outputs = list(avoider.engine.outputs.values())
    sparse = FuzzyAvoider(
        MamdaniEngine(
            inputs, outputs, [Rule(Is("front", "near"), {"steer": "left", "accel": "brake"})]
        ),
        fallback_accel=-2.0,
    )
    assert sparse.command(scan(), ANGLES, 0.0, 1.0) == (Command(0.0, -2.0), False)
    cmd, fired = sparse.command(scan(d0=0.5), ANGLES, 0.0, 1.0)
    assert fired and cmd.steer > 0 and cmd.accel < -2.0


def test_avoider_validation(avoider: FuzzyAvoider) -> None:
    with pytest.raises(ControlError, match="inputs"):
        FuzzyAvoider(
            MamdaniEngine(
                [avoider.engine.inputs["front"]],
                [avoider.engine.outputs["steer"]],
                [Rule(Is("front", "near"), {"steer": "left"})],
            )
        )
    with pytest.raises(ControlError, match="fallback_accel"):
        FuzzyAvoider(avoider.engine, fallback_accel=0.5)
    with pytest.raises(ControlError, match="side_min_angle"):
        FuzzyAvoider(avoider.engine, side_min_angle=1.0, side_max_angle=0.5)
    with pytest.raises(ControlError, match="max_range"):
        FuzzyAvoider.default(max_range=2.0)


# ------------------------------------------------------------------ golden output table


def test_golden_values_by_hand(avoider: FuzzyAvoider) -> None:
    """Cases whose centroids follow from one fully fired triangle each."""
    # obstacle 0.2 m dead ahead, sides far, mark ahead, standing: only "front blocked, sides
    # alike, mark ahead -> right_hard" (triangle -0.6, -0.6, -0.3: centroid -0.5) and "front in
    # contact -> brake" (triangle -3, -3, -1.5: centroid -2.5) fire
    cmd, fired = avoider.command(scan(d0=0.2), ANGLES, 0.0, 0.0)
    assert fired
    assert cmd.steer == pytest.approx(-0.5, abs=1e-12)
    assert cmd.accel == pytest.approx(-2.5, abs=1e-12)
    # everything far, mark ahead: "straight" (centroid 0) and "go" (triangle 0, 1, 1: 2/3)
    cmd, _ = avoider.command(scan(), ANGLES, 0.0, 0.0)
    assert cmd.steer == pytest.approx(0.0, abs=1e-12)
    assert cmd.accel == pytest.approx(2.0 / 3.0, abs=1e-12)


def _to_skfuzzy(expr: Expr, terms: dict):  # type: ignore[no-untyped-def]
    if isinstance(expr, Is):
        return terms[expr.variable][expr.term]
    if isinstance(expr, Not):
        return ~_to_skfuzzy(expr.operand, terms)
    parts = [_to_skfuzzy(o, terms) for o in expr.operands]
    out = parts[0]
    for p in parts[1:]:
        out = (out & p) if isinstance(expr, And) else (out | p)
    assert isinstance(expr, And | Or)
    return out


@pytest.mark.filterwarnings("ignore::DeprecationWarning:skfuzzy")
def test_golden_table_against_skfuzzy(avoider: FuzzyAvoider) -> None:
    """The avoider's output table equals scikit-fuzzy's on the same sets and rules."""
    fuzz = pytest.importorskip("skfuzzy")
    ctrl = pytest.importorskip("skfuzzy.control")
    del fuzz
    eng = avoider.engine
    variables = {}
    for name, var in eng.inputs.items():
        variables[name] = ctrl.Antecedent(var.universe, name)
    for name, var in eng.outputs.items():
        variables[name] = ctrl.Consequent(var.universe, name)
    for name, var in {**eng.inputs, **eng.outputs}.items():
        for i, term in enumerate(var.term_names):
            variables[name][term] = np.array(var.mf[i])  # the same sampled sets
    rules = []
    for rule in eng.rules:
        consequents = [variables[v][t] for v, t in rule.consequent.items()]
        rules.append(ctrl.Rule(_to_skfuzzy(rule.antecedent, variables), consequents))
    sim = ctrl.ControlSystemSimulation(ctrl.ControlSystem(rules))
    table = [
        # scan, bearing [rad], speed [m/s]
        (scan(d0=3.0, d30=2.0, d60=2.5), 0.0, 2.0),
        (scan(d0=1.2, m30=1.8), 0.3, 1.0),
        (scan(d90=1.5), 0.8, 2.5),
        (scan(d0=4.0, d30=4.0, m30=4.0), -0.2, 0.4),
        (scan(m90=0.7, d90=0.9), 1.2, 1.5),
        (scan(), -1.0, 3.0),
    ]
    for ranges, bearing, speed in table:
        crisp = avoider.inputs(ranges, ANGLES, bearing, speed)
        for k, v in crisp.items():
            sim.input[k] = v
        sim.compute()
        cmd, fired = avoider.command(ranges, ANGLES, bearing, speed)
        assert fired
        assert cmd.steer == pytest.approx(sim.output["steer"], abs=1e-6)
        assert cmd.accel == pytest.approx(sim.output["accel"], abs=1e-6)


@pytest.mark.parametrize("offset", [-1.2, -0.6, 0.0, 0.6, 1.2])  # [m]
def test_closed_loop_drives_round_a_blocking_car_back_to_the_mark(
    avoider: FuzzyAvoider, offset: float
) -> None:
    """With the kinematic model and a 24-beam sonar the car gets round and reaches the mark."""
    params = VehicleParams()
    sonar = SonarConfig(n_beams=24, max_range=FAR)
    # a car standing across the straight line to the mark, centre offset sideways by `offset`
    other = footprint(VehicleState(x=9.0, y=offset, psi=0.0), params)[None]
    mark = (30.0, 0.0)  # [m]
    state = VehicleState(x=0.0, y=0.0, psi=0.0, v=2.0)
    min_range, reached = math.inf, False
    for _ in range(250):  # 25 s at 0.1 s
        ranges = sonar_scan(state, params, other, np.zeros((0, 2, 2)), sonar, None)
        min_range = min(min_range, float(ranges.min()))
        bearing = math.atan2(mark[1] - state.y, mark[0] - state.x) - state.psi
        cmd, fired = avoider.command(ranges, sonar.beam_angles, bearing, state.v)
        assert fired
        state = step_vehicle(state, cmd, 0.1, params)
        if math.hypot(state.x - mark[0], state.y - mark[1]) < 1.5:
            reached = True
            break
    assert reached, f"did not reach the mark, ended at ({state.x:.1f}, {state.y:.1f})"
    assert min_range > 0.8  # [m] never closer than this to the other car
