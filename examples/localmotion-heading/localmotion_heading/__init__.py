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
    It drives forwards only, so it declares `reverses = False`.
    """

    class Config(ControllerConfig):
        """Configuration of `heading_pursuit`."""

        type: Literal["heading_pursuit"] = "heading_pursuit"
        speed_mps: float = Field(1.0, gt=0, description="Cruise speed [m/s].")
        lookahead_m: float = Field(1.5, gt=0, description="Distance of the aim point ahead [m].")
        lookahead_gain_s: float = Field(
            0.5, ge=0, description="k_v: the aim point is L_d + k_v·|v| ahead [s]."
        )
        gain: float = Field(2.0, gt=0, description="k: curvature per bearing over L_d [1].")
        decel_mps2: float = Field(1.0, gt=0, description="Braking to stop at the end [m/s²].")

    speed_field = "speed_mps"  # the Config field a benchmark's `speeds_mps` sets
    reverses = False  # forwards only: the conformance check leaves out paths with cusps

    def __init__(self, config: Config) -> None:
        self.config = config
        self._tracker: ProgressTracker | None = None
        self._max_curvature_1pm = math.inf

    def reset(self, path: Path, vehicle: VehicleSpec) -> None:
        """Start tracking `path`."""
        self._tracker = ProgressTracker(path)
        self._max_curvature_1pm = vehicle.max_curvature_1pm

    def compute(self, state: VehicleState) -> Command:
        """Steer towards the aim point; brake to stop on the end of the path."""
        if self._tracker is None:
            raise RuntimeError("reset() must be called before compute()")
        path, c, pose = self._tracker.path, self.config, state.pose
        progress = self._tracker.update(pose.x_m, pose.y_m)
        ahead_m = c.lookahead_m + c.lookahead_gain_s * abs(state.speed_mps)
        aim_x, aim_y = path.point_at(progress.s_m + ahead_m)
        x_r, y_r = pose.to_body(aim_x, aim_y)
        kappa = c.gain * math.atan2(y_r, x_r) / ahead_m
        # The path left; past the end, how far ahead the end point is (none once passed).
        end_ahead_m, _ = pose.to_body(*path.end_xy)
        left_m = max(path.length_m - progress.s_m, end_ahead_m, 0.0)
        speed = min(c.speed_mps, math.sqrt(2.0 * c.decel_mps2 * left_m))
        limit = self._max_curvature_1pm
        return Command(speed, max(-limit, min(limit, kappa)))


@localmotion.hookimpl
def localmotion_register_controllers(register: Callable[[type], None]) -> None:
    """Register `heading_pursuit`."""
    register(HeadingPursuit)
