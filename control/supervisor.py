"""Switching supervisors: which controller (NN tracker or fuzzy avoider) drives, each step.

Two policies, chosen by :class:`SupervisorConfig`:

- ``"paper"``: the paper's hard switch. From NN to FC whenever a moving obstacle intersects the
  path, OR the nearest sonar range is below ``too_close_range``, OR the marks are out of reach;
  from FC back to NN as soon as no moving obstacle is on the path and the marks are in reach
  again. No hysteresis, no dwell, no blending, no rate limits: it chatters by design (the
  baseline).
- ``"smooth"``: ours. Enter FC only for a real conflict (``conflict`` True, after the NN dwell) or
  an emergency (nearest range below ``emergency_range``, at once, ignoring dwell). Leave FC only
  when no conflict was predicted for ``conflict_clear_time``, the nearest range is above
  ``exit_range``, the marks are in reach
  and the cross-track error is at most ``exit_cross_track`` (hysteresis: the exit condition is
  stricter than the entry condition), and not before ``min_dwell_fc``. The output is blended
  linearly from one controller to the other over ``blend_time`` (mode ``"blend"`` meanwhile) and
  then rate-limited (steer rate, jerk).

Each step returns a :class:`Decision` whose ``reason`` is one of :data:`REASONS`.

Reversing and cusps (both policies). The fuzzy avoider looks and steers forward, so it is not
engaged while ``Situation.gear == -1`` (reversing) or ``Situation.at_cusp`` (braking for, or
standing at, a cusp before the gear changes). There the avoider is *stop-and-wait*: when a moving
car is predicted in conflict with the path (``conflict``), or, in reverse, the nearest rear sonar
range (``rear_range``: the beams facing backwards, cars only, see
:func:`control.sonar.rear_range`) is below ``reverse_stop_range``, the output is the NN's wheel
angle with a full brake (``-wait_decel``; a negative ``accel`` brakes in either gear), mode
``"FC"`` (blend 1) and reason ``"conflict"`` or ``"rear_close"``. ``"paper"`` drives on as soon as
neither holds; ``"smooth"`` waits (reason ``"wait"``) until no conflict was predicted for
``conflict_clear_time`` and the rear range is above ``reverse_resume_range`` (hysteresis). Otherwise
the NN (tracker) drives alone, mode ``"NN"``, reason ``"clear"``: no blending. When the gear
changes, any forward avoidance or blend is cut: the output is the pure NN command (or the stop),
and forward switching starts afresh from NN (its dwell timer starting at the change). The
smooth policy keeps its steer-rate limit in reverse, but its jerk limit does not delay a stop.
With ``gear=+1`` and ``at_cusp=False`` (the defaults) both policies behave exactly as described
above, as before gears existed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

from control.errors import ControlError
from control.types import Command

__all__ = ["REASONS", "Decision", "Situation", "Supervisor", "SupervisorConfig"]

POLICIES = ("paper", "smooth")
MODES = ("NN", "FC", "blend")
REASONS = (
    "clear",  # no reason for FC: NN drives (or hand-back to NN starts)
    "conflict",  # a moving obstacle intersects the path ahead
    "too_close",  # nearest sonar range below the policy's distance
    "marks_lost",  # orientation marks not in reach
    "off_path",  # smooth: FC holds until the car is back near the path
    "emergency",  # smooth: obstacle dangerously close, FC at once
    "dwell",  # smooth: minimum dwell time in the current mode not yet over
    "blend_in",  # smooth: blending NN -> FC
    "blend_out",  # smooth: blending FC -> NN
    "rear_close",  # reversing: a rear sonar range below reverse_stop_range, stop
    "wait",  # reversing / at a cusp (smooth): stopped until the conflict / rear range has cleared
    "guard",  # the driver (not the supervisor): a car or wall within the stopping distance, brake
)
_EPS = 1e-9  # [s] tolerance for dwell comparisons of accumulated float times


@dataclass(frozen=True)
class Situation:
    """What the supervisor knows at time ``t`` [s].

    ``conflict``: a moving obstacle intersects the planned path ahead (see
    :func:`control.predict_path_conflict`); ``nearest_range`` [m]: minimum sonar range (``inf``
    allowed when nothing is seen); ``marks_in_reach``: the next orientation mark is reachable;
    ``cross_track_error`` [m]: distance from the planned path; ``gear``: the tracker's gear
    (+1 forward, -1 reverse, ``tracker.gear``); ``at_cusp``: the tracker is braking for, or
    standing at, a cusp (``tracker.stopping_for_cusp``); ``rear_range`` [m]: minimum of the
    backward-facing sonar beams on cars (``inf`` when nothing is seen; used only in reverse).
    """

    t: float
    conflict: bool
    nearest_range: float
    marks_in_reach: bool
    cross_track_error: float
    gear: int = 1
    at_cusp: bool = False
    rear_range: float = math.inf

    def __post_init__(self) -> None:
        if not math.isfinite(self.t):
            raise ControlError(f"Situation.t must be a finite time [s], got {self.t!r}")
        if math.isnan(self.nearest_range) or self.nearest_range < 0:
            raise ControlError(
                f"Situation.nearest_range must be >= 0 [m] (inf when nothing is seen), got "
                f"{self.nearest_range!r}"
            )
        if self.gear not in (1, -1):
            raise ControlError(f"Situation.gear must be +1 or -1, got {self.gear!r}")
        if math.isnan(self.rear_range) or self.rear_range < 0:
            raise ControlError(
                f"Situation.rear_range must be >= 0 [m] (inf when nothing is seen), got "
                f"{self.rear_range!r}"
            )
        if not math.isfinite(self.cross_track_error):
            raise ControlError(
                f"Situation.cross_track_error must be finite [m], got {self.cross_track_error!r}"
            )


@dataclass(frozen=True)
class Decision:
    """``mode`` "NN" | "FC" | "blend"; ``blend`` in [0, 1] (0 = NN, 1 = FC); ``reason``."""

    mode: str
    blend: float
    reason: str

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise ControlError(f"Decision.mode must be one of {MODES}, got {self.mode!r}")
        if not 0.0 <= self.blend <= 1.0:
            raise ControlError(f"Decision.blend must be in [0, 1], got {self.blend!r}")
        if self.reason not in REASONS:
            raise ControlError(f"Decision.reason must be one of {REASONS}, got {self.reason!r}")


@dataclass(frozen=True)
class SupervisorConfig:
    """Switching policy and its thresholds (times in s, distances in m)."""

    policy: Literal["paper", "smooth"] = "smooth"
    too_close_range: float = 1.5  # [m] paper: FC below this nearest range
    # smooth: FC at once below this nearest range; below the 0.7 m gap between cars parked in
    # neighbouring 2.5 m bays, so parking into a bay between two cars is not an emergency
    emergency_range: float = 0.4  # [m]
    exit_range: float = 0.6  # [m] smooth: leave FC only above this nearest range
    exit_cross_track: float = 1.0  # [m] smooth: leave FC only this close to the path
    min_dwell_nn: float = 0.5  # [s] smooth: minimum time in NN before a conflict switches
    min_dwell_fc: float = 1.5  # [s] smooth: minimum time in FC before handing back
    # smooth: hand back only once no conflict was predicted for this long (trigger hysteresis: the
    # prediction flickers while a slow car creeps across the path)
    conflict_clear_time: float = 2.0  # [s]
    blend_time: float = 0.5  # [s] smooth: duration of the linear blend (0: hard switch)
    max_steer_rate: float = 1.0  # [rad/s] smooth: rate limit on the output steer
    max_jerk: float = 10.0  # [m/s^3] smooth: rate limit on the output acceleration
    # reversing: stop below this rear range; 0.5 m is the gap between cars parked back to back
    # in 5 m bays, so backing into a bay towards a parked car is no reason to stop
    reverse_stop_range: float = 0.3  # [m]
    reverse_resume_range: float = 0.45  # [m] smooth: drive on only above this rear range
    wait_decel: float = 4.0  # [m/s^2] braking while waiting (a positive number)

    def __post_init__(self) -> None:
        if self.policy not in POLICIES:
            raise ControlError(
                f"SupervisorConfig.policy must be one of {POLICIES}, got {self.policy!r}"
            )
        for name in (
            "too_close_range",
            "emergency_range",
            "exit_range",
            "exit_cross_track",
            "reverse_stop_range",
            "reverse_resume_range",
            "wait_decel",
        ):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ControlError(f"SupervisorConfig.{name} must be > 0 [m], got {value!r}")
        for name in ("min_dwell_nn", "min_dwell_fc", "blend_time", "conflict_clear_time"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ControlError(f"SupervisorConfig.{name} must be >= 0 [s], got {value!r}")
        for name, unit in (("max_steer_rate", "rad/s"), ("max_jerk", "m/s^3")):
            value = getattr(self, name)
            if math.isnan(value) or value <= 0:
                raise ControlError(
                    f"SupervisorConfig.{name} must be > 0 [{unit}] (inf disables it), got {value!r}"
                )
        if self.reverse_resume_range < self.reverse_stop_range:
            raise ControlError(
                f"SupervisorConfig: reverse_resume_range ({self.reverse_resume_range} m) must be "
                f">= reverse_stop_range ({self.reverse_stop_range} m)"
            )
        if self.emergency_range >= self.exit_range:
            raise ControlError(
                f"SupervisorConfig: emergency_range ({self.emergency_range} m) must be below "
                f"exit_range ({self.exit_range} m), or FC could be left while still in emergency"
            )


class Supervisor:
    """Stateful switch between the NN command and the FC command; see the module docstring."""

    def __init__(self, config: SupervisorConfig | None = None) -> None:
        self.config = config if config is not None else SupervisorConfig()
        self.reset()

    def reset(self) -> None:
        """Back to NN with no history (dwell satisfied, no previous output)."""
        self._target = "NN"
        self._switch_time = -math.inf  # [s]
        self._blend = 0.0
        self._last: Command | None = None
        self._last_conflict = -math.inf  # [s] time of the latest predicted conflict (smooth)
        self._gear = 1  # the gear of the previous step
        self._waiting = False  # reversing / at a cusp: stopped for a hazard (smooth: until clear)

    @property
    def target(self) -> str:
        """The controller the supervisor is heading to ("NN" or "FC")."""
        return self._target

    def step(
        self, situation: Situation, nn_cmd: Command, fc_cmd: Command, dt: float
    ) -> tuple[Command, Decision]:
        """The command to apply for this step and why; ``dt`` [s] is the controller period."""
        if not (math.isfinite(dt) and dt > 0):
            raise ControlError(f"Supervisor.step: dt must be > 0 [s], got {dt!r}")
        gear_changed = situation.gear != self._gear
        self._gear = situation.gear
        if situation.gear < 0 or situation.at_cusp or gear_changed:
            return self._reverse(situation, nn_cmd, dt)
        self._waiting = False
        if self.config.policy == "paper":
            return self._paper(situation, nn_cmd, fc_cmd)
        return self._smooth(situation, nn_cmd, fc_cmd, dt)

    # ---- policies

    def _paper(self, s: Situation, nn: Command, fc: Command) -> tuple[Command, Decision]:
        # The paper: a moving obstacle on the path, getting too close to an obstacle, or losing
        # the marks for a moment is "a dynamic obstacle" and hands control to the FC; the FC
        # avoids and searches for the marks, and once the robot is back at the marks (and no
        # moving obstacle is on the path) control goes back to the NN at once. Near parked cars
        # this hands control back and forth every step: the chattering the paper reports.
        if self._target == "NN":
            if s.conflict:
                reason = "conflict"
            elif s.nearest_range < self.config.too_close_range:
                reason = "too_close"
            elif not s.marks_in_reach:
                reason = "marks_lost"
            else:
                reason = "clear"
            fc_on = reason != "clear"
        elif s.conflict:
            reason, fc_on = "conflict", True
        elif not s.marks_in_reach:
            reason, fc_on = "marks_lost", True
        else:
            reason, fc_on = "clear", False
        self._target = "FC" if fc_on else "NN"
        self._blend = 1.0 if fc_on else 0.0
        cmd = fc if fc_on else nn
        self._last = cmd
        return cmd, Decision(mode=self._target, blend=self._blend, reason=reason)

    def _reverse(self, s: Situation, nn: Command, dt: float) -> tuple[Command, Decision]:
        # Reversing or at a cusp: the NN alone, or stop-and-wait (see the module docstring).
        c = self.config
        if s.conflict:
            self._last_conflict = s.t
        if s.conflict:
            reason = "conflict"
        elif s.gear < 0 and s.rear_range < c.reverse_stop_range:
            reason = "rear_close"
        elif (
            c.policy == "smooth"
            and self._waiting
            and (
                s.t - self._last_conflict < c.conflict_clear_time - _EPS
                or (s.gear < 0 and s.rear_range <= c.reverse_resume_range)
            )
        ):
            reason = "wait"
        else:
            reason = "clear"
        self._waiting = reason != "clear"
        # forward avoidance and blending end here; forward switching restarts from NN
        self._target, self._blend, self._switch_time = "NN", 0.0, s.t
        if self._waiting:
            cmd = Command(steer=nn.steer, accel=-c.wait_decel)
        else:
            cmd = nn
        if c.policy == "smooth" and self._last is not None:
            ds, da = c.max_steer_rate * dt, c.max_jerk * dt
            steer = min(max(cmd.steer, self._last.steer - ds), self._last.steer + ds)
            accel = (
                cmd.accel
                if self._waiting
                else min(max(cmd.accel, self._last.accel - da), self._last.accel + da)
            )
            cmd = Command(steer=steer, accel=accel)
        self._last = cmd
        if self._waiting:
            return cmd, Decision(mode="FC", blend=1.0, reason=reason)
        return cmd, Decision(mode="NN", blend=0.0, reason=reason)

    def _switch(self, target: str, t: float) -> None:
        self._target = target
        self._switch_time = t

    def _smooth(
        self, s: Situation, nn: Command, fc: Command, dt: float
    ) -> tuple[Command, Decision]:
        c = self.config
        in_mode = s.t - self._switch_time  # [s]
        emergency = s.nearest_range < c.emergency_range
        if s.conflict:
            self._last_conflict = s.t
        switched = False
        if self._target == "NN":
            if emergency:
                self._switch("FC", s.t)
                reason, switched = "emergency", True
            elif s.conflict:
                if in_mode >= c.min_dwell_nn - _EPS:
                    self._switch("FC", s.t)
                    reason, switched = "conflict", True
                else:
                    reason = "dwell"
            else:
                reason = "clear"
        else:
            if emergency:
                reason = "emergency"
            elif s.conflict:
                reason = "conflict"
            elif s.t - self._last_conflict < c.conflict_clear_time - _EPS:
                reason = "dwell"
            elif s.nearest_range <= c.exit_range:
                reason = "too_close"
            elif not s.marks_in_reach:
                reason = "marks_lost"
            elif abs(s.cross_track_error) > c.exit_cross_track:
                reason = "off_path"
            elif in_mode >= c.min_dwell_fc - _EPS:
                self._switch("NN", s.t)
                reason, switched = "clear", True
            else:
                reason = "dwell"
        # bumpless transfer: move the blend weight toward the target
        step = math.inf if c.blend_time == 0 else dt / c.blend_time
        if switched and reason == "emergency":
            self._blend = 1.0
        elif self._target == "FC":
            self._blend = min(1.0, self._blend + step)
        else:
            self._blend = max(0.0, self._blend - step)
        if self._blend > 1.0 - 1e-9:
            self._blend = 1.0
        elif self._blend < 1e-9:
            self._blend = 0.0
        w = self._blend
        if 0.0 < w < 1.0:
            mode = "blend"
            if not switched:
                reason = "blend_in" if self._target == "FC" else "blend_out"
        else:
            mode = "FC" if w == 1.0 else "NN"
        steer = (1.0 - w) * nn.steer + w * fc.steer
        accel = (1.0 - w) * nn.accel + w * fc.accel
        if self._last is not None:  # actuator rate limits
            ds = c.max_steer_rate * dt
            da = c.max_jerk * dt
            steer = min(max(steer, self._last.steer - ds), self._last.steer + ds)
            accel = min(max(accel, self._last.accel - da), self._last.accel + da)
        cmd = Command(steer=steer, accel=accel)
        self._last = cmd
        return cmd, Decision(mode=mode, blend=w, reason=reason)
