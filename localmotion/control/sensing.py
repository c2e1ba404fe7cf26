"""Sensing: the state a controller sees, with seeded Gaussian noise, bias and latency.

Off by default: the controller then sees the true state. When on, every tick draws four
standard normal numbers from the episode's own stream (seeded by the episode seed), so the
same seed gives the same measurements and another seed other ones; a zero standard deviation
still draws, so switching one noise term on does not change the others' values. The latency
hands over the state measured `latency_s` ago (rounded to whole control periods; the start
state until then). Metrics and the episode's end always use the true state.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from localmotion.control.actuators import delay_ticks
from localmotion.control.types import VehicleState
from localmotion.geometry import Pose2D, wrap_angle

SENSING_STREAM = 0x5E75  # keeps the noise stream apart from the seed's other draws


class SensingConfig(BaseModel):
    """What the controller's state estimate gets wrong (all 0: the true state)."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    position_std_m: float = Field(0.0, ge=0, description="Std of x and y noise, each [m].")
    yaw_std_rad: float = Field(0.0, ge=0, description="Std of the yaw noise [rad].")
    speed_std_mps: float = Field(0.0, ge=0, description="Std of the speed noise [m/s].")
    lateral_bias_m: float = Field(
        0.0, description="Constant offset of the measured position, + to the vehicle's left [m]."
    )
    yaw_bias_rad: float = Field(0.0, description="Constant offset of the measured yaw [rad].")
    speed_bias_mps: float = Field(0.0, description="Constant offset of the measured speed [m/s].")
    latency_s: float = Field(
        0.0, ge=0, le=5.0, description="Age of the measurement [s], rounded to control periods."
    )

    @property
    def ideal(self) -> bool:
        """Whether the controller sees the true state."""
        return not any(self.model_dump().values())


class Sensor:
    """One episode's measurements of the true state."""

    def __init__(self, config: SensingConfig, dt_s: float, seed: int) -> None:
        self._config = config
        self._rng = np.random.default_rng([SENSING_STREAM, seed])
        self._past: deque[VehicleState] = deque(maxlen=delay_ticks(config.latency_s, dt_s) + 1)

    def measure(self, state: VehicleState) -> VehicleState:
        """The state the controller sees now (the true one goes in every tick)."""
        self._past.append(state)
        seen = self._past[0]
        c = self._config
        dx, dy, dyaw, dv = self._rng.standard_normal(4).tolist()
        pose = seen.pose
        left_x, left_y = -math.sin(pose.yaw_rad), math.cos(pose.yaw_rad)
        measured = Pose2D(
            pose.x_m + c.position_std_m * dx + c.lateral_bias_m * left_x,
            pose.y_m + c.position_std_m * dy + c.lateral_bias_m * left_y,
            wrap_angle(pose.yaw_rad + c.yaw_std_rad * dyaw + c.yaw_bias_rad),
        )
        speed = seen.speed_mps + c.speed_std_mps * dv + c.speed_bias_mps
        return VehicleState(
            measured, speed, seen.time_s, seen.steer_rad, seen.yaw_rate_radps, seen.slip_rad
        )
