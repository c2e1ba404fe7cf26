"""What flows between a backend, a controller and a vehicle model each tick."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import NamedTuple

from localmotion.geometry import Pose2D
from localmotion.geometry.pose import require_finite

NAN = math.nan


@dataclass(frozen=True, slots=True)
class VehicleState:
    """The vehicle as a controller sees it at one tick (`PoseError` if a value is not finite)."""

    pose: Pose2D  # rear-axle centre for bicycle models, body centre for unicycles
    speed_mps: float  # signed longitudinal speed [m/s], negative when reversing
    time_s: float  # simulation time [s]
    steer_rad: float = 0.0  # current front-wheel angle [rad] (bicycle models)
    yaw_rate_radps: float = 0.0  # current yaw rate [rad/s]
    slip_rad: float = 0.0  # side-slip angle at the centre of mass [rad] (single-track models)

    def __post_init__(self) -> None:
        finite = math.isfinite
        if not (
            finite(self.speed_mps)
            and finite(self.time_s)
            and finite(self.steer_rad)
            and finite(self.yaw_rate_radps)
            and finite(self.slip_rad)
        ):
            require_finite(
                "VehicleState",
                speed_mps=self.speed_mps,
                time_s=self.time_s,
                steer_rad=self.steer_rad,
                yaw_rate_radps=self.yaw_rate_radps,
                slip_rad=self.slip_rad,
            )


@dataclass(frozen=True, slots=True)
class VehicleSpec:
    """What a controller may know about the vehicle it drives (given at reset)."""

    kind: str  # "unicycle" or "bicycle"
    wheelbase_m: float  # [m]; 0 for a unicycle
    max_speed_mps: float  # [m/s]
    max_curvature_1pm: float  # [1/m], inf when unlimited
    max_accel_mps2: float  # [m/s^2]
    max_decel_mps2: float  # [m/s^2], positive


class Diagnostics(NamedTuple):
    """What a controller reports about how it chose a command (NaN where not applicable).

    A named tuple, so a controller can afford to build one every tick.
    """

    closest_x_m: float = NAN
    closest_y_m: float = NAN
    closest_s_m: float = NAN  # progress along the path [m]
    lookahead_x_m: float = NAN
    lookahead_y_m: float = NAN
    lookahead_m: float = NAN  # lookahead distance used [m]
    cross_track_m: float = NAN  # signed, + when the vehicle is left of the path [m]
    extra: Mapping[str, float] = MappingProxyType({})  # controller-specific terms


NO_DIAGNOSTICS = Diagnostics()


@dataclass(frozen=True, slots=True)
class Command:
    """A controller's output: drive at `speed_mps` along an arc of `curvature_1pm`.

    Both must be finite: a controller that computes NaN or infinity has a bug, and the
    `ValueError` raised here points at it.
    """

    speed_mps: float  # [m/s], negative to reverse
    curvature_1pm: float  # [1/m], + turns left
    goal_reached: bool = False
    diagnostics: Diagnostics = NO_DIAGNOSTICS

    def __post_init__(self) -> None:
        if not (math.isfinite(self.speed_mps) and math.isfinite(self.curvature_1pm)):
            raise ValueError(
                f"Command(speed_mps={self.speed_mps}, curvature_1pm={self.curvature_1pm}): a "
                "controller must command finite values"
            )
