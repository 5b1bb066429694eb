"""Shared value types of the control package: vehicle parameters, state and command.

All quantities are SI and radians. The state is the rear-axle centre, heading counter-clockwise
from +x.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from control.errors import ControlError


@dataclass(frozen=True)
class VehicleParams:
    """Geometry and actuator limits of a passenger car (kinematic bicycle model)."""

    wheelbase: float = 2.7  # [m] rear axle to front axle
    front_overhang: float = 0.9  # [m] front axle to front bumper
    rear_overhang: float = 0.9  # [m] rear bumper to rear axle
    width: float = 1.8  # [m]
    max_steer: float = 0.6  # [rad] front-wheel angle limit, both sides
    max_steer_rate: float = 1.0  # [rad/s]
    max_accel: float = 1.5  # [m/s^2]
    max_decel: float = 4.0  # [m/s^2] (a positive number)
    max_speed: float = 3.0  # [m/s] forward, car-park pace
    max_reverse_speed: float = 1.0  # [m/s] (a positive number; the reverse gear's speed limit)

    def __post_init__(self) -> None:
        for name in (
            "wheelbase",
            "width",
            "max_steer",
            "max_steer_rate",
            "max_accel",
            "max_decel",
            "max_speed",
        ):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ControlError(f"VehicleParams.{name} must be a positive number, got {value!r}")
        for name in ("front_overhang", "rear_overhang", "max_reverse_speed"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ControlError(f"VehicleParams.{name} must be >= 0, got {value!r}")
        if self.max_steer >= math.pi / 2:
            raise ControlError(
                f"VehicleParams.max_steer must be below pi/2 rad, got {self.max_steer!r}"
            )

    @property
    def length(self) -> float:
        """Bumper-to-bumper length [m]."""
        return self.rear_overhang + self.wheelbase + self.front_overhang

    @property
    def min_turning_radius(self) -> float:
        """Turning radius of the rear-axle centre at full steer [m]."""
        return self.wheelbase / math.tan(self.max_steer)

    @property
    def rear_to_centre(self) -> float:
        """Distance from the rear-axle centre forward to the body centre [m]."""
        return self.length / 2 - self.rear_overhang

    @property
    def rear_to_front(self) -> float:
        """Distance from the rear-axle centre forward to the front-bumper centre [m]."""
        return self.wheelbase + self.front_overhang


@dataclass(frozen=True)
class VehicleState:
    """Rear-axle centre (x, y) [m], heading psi [rad], speed v [m/s], wheel angle steer [rad]."""

    x: float
    y: float
    psi: float
    v: float = 0.0
    steer: float = 0.0


@dataclass(frozen=True)
class Command:
    """What a controller asks of the car: front-wheel angle [rad] and acceleration [m/s^2]."""

    steer: float
    accel: float
