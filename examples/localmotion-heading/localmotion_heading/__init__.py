"""A controller that steers in proportion to the bearing of a point ahead on the path."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Literal

from pydantic import Field

import localmotion
from localmotion import Command, ControllerConfig, Path, VehicleSpec, VehicleState
from localmotion.geometry import ProgressTracker


class HeadingPursuit:
    """Proportional bearing steering: κ = k·α / L_d, α the bearing of the point L_d ahead.

    For small α this is pure pursuit with gain k/2; larger k turns harder. Written against the
    `Controller` protocol only (no localmotion base class), as any third-party plugin can be.
    """

    class Config(ControllerConfig):
        """Configuration of `heading_pursuit`."""

        type: Literal["heading_pursuit"] = "heading_pursuit"
        speed_mps: float = Field(1.0, gt=0, description="Cruise speed [m/s].")
        lookahead_m: float = Field(1.5, gt=0, description="Distance of the aim point ahead [m].")
        gain: float = Field(2.0, gt=0, description="k: curvature per bearing over L_d [1].")
        goal_tolerance_m: float = Field(0.2, gt=0, description="Arrival distance [m].")

    speed_field = "speed_mps"  # the Config field a benchmark's `speeds_mps` sets

    def __init__(self, config: Config) -> None:
        self.config = config
        self._tracker: ProgressTracker | None = None

    def reset(self, path: Path, vehicle: VehicleSpec) -> None:
        """Start tracking `path`."""
        self._tracker = ProgressTracker(path)

    def compute(self, state: VehicleState) -> Command:
        """Steer towards the aim point; stop at the end of the path."""
        if self._tracker is None:
            raise RuntimeError("reset() must be called before compute()")
        path, c = self._tracker.path, self.config
        progress = self._tracker.update(state.pose.x_m, state.pose.y_m)
        end_x, end_y = path.point_at(path.length_m)
        to_goal = math.hypot(end_x - state.pose.x_m, end_y - state.pose.y_m)
        if to_goal <= c.goal_tolerance_m and path.length_m - progress.s_m <= c.goal_tolerance_m:
            return Command(0.0, 0.0, goal_reached=True)
        aim_x, aim_y = path.point_at(progress.s_m + c.lookahead_m)
        x_r, y_r = state.pose.to_body(aim_x, aim_y)
        bearing = math.atan2(y_r, x_r)
        speed = min(c.speed_mps, math.sqrt(2.0 * max(path.length_m - progress.s_m, to_goal)))
        return Command(speed, c.gain * bearing / c.lookahead_m)


@localmotion.hookimpl
def localmotion_register_controllers(register: Callable[[type], None]) -> None:
    """Register `heading_pursuit`."""
    register(HeadingPursuit)
