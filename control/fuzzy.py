"""Mamdani fuzzy avoider: avoid the nearest obstacle and steer back toward the orientation marks.

Inputs (all crisp, SI):

- ``left``, ``front``, ``right`` [m]: the minimum sonar range in each sector, from ``ranges`` and
  ``beam_angles`` (relative to the heading, counter-clockwise positive; sectors may overlap);
- ``bearing`` [rad]: bearing of the next orientation mark relative to the heading, positive = mark
  to the left;
- ``speed`` [m/s]: the car's current speed.

Outputs: ``steer`` [rad] (positive turns left) and ``accel`` [m/s^2].

The rule base does both tasks of the paper at once: while the way ahead is blocked (front not far)
it turns hard toward the freer side (and, when both sides are alike, toward the mark, passing on
the right when the mark is dead ahead) and slows down to a crawl, but keeps creeping (a standing
car cannot steer away) unless the front range is down to contact distance (< 0.7 m), where it
brakes; when the way ahead is free it turns toward the mark while keeping off a near side, and
accelerates. Sonar coverage matters: with 30 degrees between beams (12 around the car) a car
straight ahead can slip between beams until it is too close; 15 degrees (24 around, or 13 over the
front half) is what the closed-loop test uses. When no rule fires (only for invalid inputs
with this rule base, e.g. a non-finite range or bearing) :meth:`FuzzyAvoider.command` returns an
explicit brake with ``fired=False`` for the caller to log.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from control.errors import ControlError
from control.mamdani import (
    And,
    Expr,
    Gaussian,
    Is,
    LinguisticVariable,
    MamdaniEngine,
    MembershipSet,
    Not,
    Or,
    Rule,
    Trapezoidal,
    Triangular,
)
from control.types import Command

__all__ = ["FuzzyAvoider", "avoider_rules", "sector_ranges"]

AVOIDER_INPUTS = ("left", "front", "right", "bearing", "speed")
AVOIDER_OUTPUTS = ("steer", "accel")


def _wrap(angle: np.ndarray) -> np.ndarray:
    """Wrap angles to ``(-pi, pi]`` [rad]."""
    return np.pi - np.mod(np.pi - angle, 2 * np.pi)


def sector_ranges(
    ranges: ArrayLike,
    beam_angles: ArrayLike,
    front_half_angle: float = 0.55,
    side_min_angle: float = 0.25,
    side_max_angle: float = 1.95,
) -> tuple[float, float, float]:
    """Minimum range [m] in the (left, front, right) sectors.

    front: ``|angle| <= front_half_angle``; left: ``side_min_angle <= angle <= side_max_angle``;
    right: the mirror image (angles [rad] relative to the heading, wrapped to (-pi, pi]). Beams
    outside every sector (behind the car) are ignored. A non-finite range propagates as ``nan``.
    """
    r = np.asarray(ranges, dtype=np.float64).ravel()
    a = _wrap(np.asarray(beam_angles, dtype=np.float64).ravel())
    if r.shape != a.shape:
        raise ControlError(
            f"ranges has {r.size} beams but beam_angles has {a.size}; pass SonarConfig.beam_angles "
            "of the sonar that produced the ranges"
        )
    sectors = (
        (a >= side_min_angle) & (a <= side_max_angle),
        np.abs(a) <= front_half_angle,
        (a <= -side_min_angle) & (a >= -side_max_angle),
    )
    out = []
    for name, mask in zip(("left", "front", "right"), sectors, strict=True):
        if not mask.any():
            raise ControlError(
                f"no sonar beam falls in the {name} sector (beam angles {np.round(a, 3).tolist()} "
                "rad); use more beams or widen the avoider's sector angles"
            )
        vals = r[mask]
        out.append(float(np.min(vals)) if np.all(np.isfinite(vals)) else math.nan)
    return out[0], out[1], out[2]


def avoider_rules() -> list[Rule]:
    """The default rule base (readable; see the module docstring for the idea)."""
    front_far = Is("front", "far")
    blocked = Not(front_far)

    def sides(left: str, right: str) -> Expr:
        return And(Is("left", left), Is("right", right))

    alike = Or(sides("medium", "medium"), sides("far", "far"))
    rules: list[Rule] = []
    # --- way ahead blocked: turn toward the freer side, hard: the car needs room to get round
    table = {
        ("near", "near"): "straight",
        ("near", "medium"): "right",
        ("near", "far"): "right_hard",
        ("medium", "near"): "left",
        ("medium", "far"): "right_hard",
        ("far", "near"): "left_hard",
        ("far", "medium"): "left_hard",
    }
    for (left, right), steer in table.items():
        rules.append(Rule(And(blocked, sides(left, right)), {"steer": steer}))
    # sides alike: toward the mark's side; pass on the right when the mark is dead ahead
    for bearing, steer in (("left", "left_hard"), ("ahead", "right_hard"), ("right", "right_hard")):
        rules.append(Rule(And(blocked, alike, Is("bearing", bearing)), {"steer": steer}))
    # --- way ahead free: look for the mark, keep off a near side
    left_near, right_near = Is("left", "near"), Is("right", "near")
    rules += [
        Rule(And(front_far, left_near, right_near), {"steer": "straight"}),
        Rule(And(front_far, left_near, Not(right_near)), {"steer": "right"}),
        Rule(And(front_far, right_near, Not(left_near)), {"steer": "left"}),
    ]
    sides_free = And(front_far, Not(left_near), Not(right_near))
    for bearing, steer in (("left", "left"), ("ahead", "straight"), ("right", "right")):
        rules.append(Rule(And(sides_free, Is("bearing", bearing)), {"steer": steer}))
    # --- acceleration: stop before contact, otherwise keep rolling slowly so that the car can
    # steer round the obstacle (a standing car cannot turn away)
    contact, near = Is("front", "contact"), And(Is("front", "near"), Not(Is("front", "contact")))
    slow, fast = Is("speed", "slow"), Is("speed", "fast")
    cruising = And(Not(slow), Not(fast))
    rules += [
        Rule(contact, {"accel": "brake"}),
        Rule(And(near, fast), {"accel": "brake"}),
        Rule(And(near, cruising), {"accel": "slow"}),
        Rule(And(near, slow), {"accel": "creep"}),
        Rule(And(Is("front", "medium"), fast), {"accel": "slow"}),
        Rule(And(Is("front", "medium"), cruising), {"accel": "hold"}),
        Rule(And(Is("front", "medium"), slow), {"accel": "creep"}),
        Rule(And(front_far, Or(left_near, right_near)), {"accel": "hold"}),
        Rule(sides_free, {"accel": "go"}),
    ]
    return rules


class FuzzyAvoider:
    """Sonar sectors + mark bearing -> :class:`Command`, through a Mamdani engine.

    ``engine`` must have inputs ``left, front, right, bearing, speed`` and outputs
    ``steer, accel``. ``fallback_accel`` [m/s^2] (negative) is the brake used when no rule fires.
    """

    def __init__(
        self,
        engine: MamdaniEngine,
        *,
        front_half_angle: float = 0.55,  # [rad]
        side_min_angle: float = 0.25,  # [rad]
        side_max_angle: float = 1.95,  # [rad]
        fallback_accel: float = -3.0,  # [m/s^2]
    ) -> None:
        if set(engine.inputs) != set(AVOIDER_INPUTS) or set(engine.outputs) != set(AVOIDER_OUTPUTS):
            raise ControlError(
                f"FuzzyAvoider needs an engine with inputs {AVOIDER_INPUTS} and outputs "
                f"{AVOIDER_OUTPUTS}, got {tuple(engine.inputs)} -> {tuple(engine.outputs)}"
            )
        for name, value in (
            ("front_half_angle", front_half_angle),
            ("side_min_angle", side_min_angle),
            ("side_max_angle", side_max_angle),
        ):
            if not (math.isfinite(value) and 0 <= value <= math.pi):
                raise ControlError(f"FuzzyAvoider.{name} must be in [0, pi] rad, got {value!r}")
        if side_min_angle >= side_max_angle:
            raise ControlError(
                f"FuzzyAvoider: side_min_angle ({side_min_angle}) must be below side_max_angle "
                f"({side_max_angle})"
            )
        if not (math.isfinite(fallback_accel) and fallback_accel < 0):
            raise ControlError(
                f"FuzzyAvoider.fallback_accel must be a negative number [m/s^2] (a brake), got "
                f"{fallback_accel!r}"
            )
        self.engine = engine
        self.front_half_angle = front_half_angle
        self.side_min_angle = side_min_angle
        self.side_max_angle = side_max_angle
        self.fallback = Command(steer=0.0, accel=fallback_accel)

    @classmethod
    def default(
        cls,
        max_range: float = 8.0,  # [m] sonar range (SonarConfig.max_range)
        max_speed: float = 3.0,  # [m/s]
        max_steer: float = 0.6,  # [rad]
        max_accel: float = 1.0,  # [m/s^2]
        max_decel: float = 3.0,  # [m/s^2] (positive)
    ) -> FuzzyAvoider:
        """The shipped rule base; distance sets are in metres: near < 2.5, far > 3 (full at 5.5)."""
        for name, value in (
            ("max_speed", max_speed),
            ("max_steer", max_steer),
            ("max_accel", max_accel),
            ("max_decel", max_decel),
        ):
            if not (math.isfinite(value) and value > 0):
                raise ControlError(f"FuzzyAvoider.default: {name} must be > 0, got {value!r}")
        if not (math.isfinite(max_range) and max_range > 3.5):
            raise ControlError(
                f"FuzzyAvoider.default: max_range must be > 3.5 m (the 'far' set starts at 3 m), "
                f"got {max_range!r}"
            )
        far_full = min(5.5, max_range)  # [m]
        distance: dict[str, MembershipSet] = {
            "contact": Trapezoidal(0.0, 0.0, 0.3, 0.7),
            "near": Trapezoidal(0.0, 0.0, 1.0, 2.5),
            "medium": Triangular(1.0, 2.5, 5.0),
            "far": Trapezoidal(3.0, far_full, max_range, max_range),
        }
        n_dist = int(round(max_range / 0.1)) + 1  # 0.1 m grid
        inputs = [
            LinguisticVariable.linspace(side, 0.0, max_range, n_dist, distance)
            for side in ("left", "front", "right")
        ]
        inputs.append(
            LinguisticVariable.linspace(
                "bearing",
                -math.pi,
                math.pi,
                121,
                {
                    "right": Trapezoidal(-math.pi, -math.pi, -0.6, 0.0),
                    "ahead": Gaussian(0.0, 0.2),
                    "left": Trapezoidal(0.0, 0.6, math.pi, math.pi),
                },
            )
        )
        inputs.append(
            LinguisticVariable.linspace(
                "speed",
                0.0,
                max_speed,
                31,
                {
                    "slow": Trapezoidal(0.0, 0.0, 0.15 * max_speed, 0.35 * max_speed),
                    "fast": Trapezoidal(0.35 * max_speed, 0.65 * max_speed, max_speed, max_speed),
                },
            )
        )
        s = max_steer / 0.6
        steer = LinguisticVariable.linspace(
            "steer",
            -max_steer,
            max_steer,
            121,
            {
                "right_hard": Triangular(-0.6 * s, -0.6 * s, -0.3 * s),
                "right": Triangular(-0.5 * s, -0.25 * s, 0.0),
                "straight": Triangular(-0.15 * s, 0.0, 0.15 * s),
                "left": Triangular(0.0, 0.25 * s, 0.5 * s),
                "left_hard": Triangular(0.3 * s, 0.6 * s, 0.6 * s),
            },
        )
        d, a = max_decel, max_accel
        accel = LinguisticVariable.linspace(
            "accel",
            -d,
            a,
            81,
            {
                "brake": Triangular(-d, -d, -0.5 * d),
                "slow": Triangular(-2.0 * d / 3.0, -d / 3.0, 0.0),
                "hold": Triangular(-0.5 * min(a, d), 0.0, 0.5 * min(a, d)),
                "creep": Triangular(0.0, 0.3 * a, 0.6 * a),
                "go": Triangular(0.0, a, a),
            },
        )
        engine = MamdaniEngine(inputs, [steer, accel], avoider_rules())
        return cls(engine, fallback_accel=-max_decel)

    def inputs(
        self, ranges: ArrayLike, beam_angles: ArrayLike, bearing_to_mark: float, speed: float
    ) -> dict[str, float]:
        """The crisp engine inputs for one sonar scan (bearing wrapped to (-pi, pi])."""
        left, front, right = sector_ranges(
            ranges, beam_angles, self.front_half_angle, self.side_min_angle, self.side_max_angle
        )
        bearing = float(_wrap(np.asarray(bearing_to_mark, dtype=np.float64)))
        return {"left": left, "front": front, "right": right, "bearing": bearing, "speed": speed}

    def command(
        self, ranges: ArrayLike, beam_angles: ArrayLike, bearing_to_mark: float, speed: float
    ) -> tuple[Command, bool]:
        """(command, fired); ``fired=False`` means no rule fired and the command is the brake."""
        out, fired = self.engine.evaluate_one(
            **self.inputs(ranges, beam_angles, bearing_to_mark, speed)
        )
        if not fired:
            return self.fallback, False
        return Command(steer=out["steer"], accel=out["accel"]), True
