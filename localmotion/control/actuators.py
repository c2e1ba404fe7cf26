"""Actuators between a controller and its vehicle: steering dead time and lag, speed-loop lag.

All off by default: the command then reaches the vehicle model unchanged. The stage acts on
the command, before the vehicle model's own limits (steering angle and rate, acceleration):

- steering dead time: the curvature commanded `steer_delay_s` ago (rounded to whole control
  periods; straight wheels before the first command arrives);
- steering lag: that curvature through a first-order lag of time constant `steer_lag_s`
  (δ = atan(L·κ) is monotonic, so a lag on the steering target κ is one on the angle's);
- speed-loop lag: the commanded speed through a first-order lag of `speed_lag_s`.

A first-order lag y' = (u − y)/τ with u held over a period dt is exact as
y ← y + (1 − e^(−dt/τ))·(u − y).
"""

from __future__ import annotations

import math
from collections import deque

from pydantic import BaseModel, ConfigDict, Field

from localmotion.control.types import Command


class ActuatorConfig(BaseModel):
    """Steering and speed actuators of a vehicle (all 0: ideal, today's behaviour)."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    steer_delay_s: float = Field(
        0.0, ge=0, le=5.0, description="Steering dead time [s], rounded to control periods."
    )
    steer_lag_s: float = Field(
        0.0, ge=0, description="Time constant of the steering's first-order lag [s]."
    )
    speed_lag_s: float = Field(
        0.0, ge=0, description="Time constant of the speed loop's first-order lag [s]."
    )

    @property
    def ideal(self) -> bool:
        """Whether every command reaches the vehicle model as given."""
        return self.steer_delay_s == 0.0 and self.steer_lag_s == 0.0 and self.speed_lag_s == 0.0


def delay_ticks(delay_s: float, dt_s: float) -> int:
    """A dead time in whole control periods, halves rounded up."""
    return math.floor(delay_s / dt_s + 0.5)


def lag_gain(time_constant_s: float, dt_s: float) -> float:
    """The share of the gap a first-order lag closes in one period (1 when there is no lag)."""
    return 1.0 if time_constant_s == 0.0 else -math.expm1(-dt_s / time_constant_s)


class Actuators:
    """One episode's actuator stage: commands in, the commands the vehicle model gets out."""

    def __init__(self, config: ActuatorConfig, dt_s: float, speed_mps: float) -> None:
        ticks = delay_ticks(config.steer_delay_s, dt_s)
        self._pending: deque[float] = deque([0.0] * ticks, maxlen=ticks + 1)
        self._steer_gain = lag_gain(config.steer_lag_s, dt_s)
        self._speed_gain = lag_gain(config.speed_lag_s, dt_s)
        self._curvature_1pm = 0.0  # the lagged steering target
        self._speed_mps = speed_mps  # the lagged speed target

    def apply(self, command: Command) -> Command:
        """The command the vehicle model receives this tick."""
        self._pending.append(command.curvature_1pm)
        arrived = self._pending.popleft()
        self._curvature_1pm += self._steer_gain * (arrived - self._curvature_1pm)
        self._speed_mps += self._speed_gain * (command.speed_mps - self._speed_mps)
        return Command(self._speed_mps, self._curvature_1pm)
