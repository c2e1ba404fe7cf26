"""What flows between a backend, a controller and a vehicle model each tick."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import NamedTuple

from localmotion.geometry import Pose2D
from localmotion.geometry.pose import require_finite, slot_setters

NAN = math.nan


@dataclass(frozen=True, slots=True, init=False)
class VehicleState:
    """The vehicle as a controller sees it at one tick (`PoseError` if a value is not finite)."""

    pose: Pose2D  # rear-axle centre for bicycle models, body centre for unicycles
    speed_mps: float  # signed longitudinal speed [m/s], negative when reversing
    time_s: float  # simulation time [s]
    steer_rad: float = 0.0  # current front-wheel angle [rad] (bicycle models)
    yaw_rate_radps: float = 0.0  # current yaw rate [rad/s]
    slip_rad: float = 0.0  # side-slip angle at the centre of mass [rad] (single-track models)

    def __init__(
        self,
        pose: Pose2D,
        speed_mps: float,
        time_s: float,
        steer_rad: float = 0.0,
        yaw_rate_radps: float = 0.0,
        slip_rad: float = 0.0,
    ) -> None:
        finite = math.isfinite
        if not (
            finite(speed_mps)
            and finite(time_s)
            and finite(steer_rad)
            and finite(yaw_rate_radps)
            and finite(slip_rad)
        ):
            require_finite(
                "VehicleState",
                speed_mps=speed_mps,
                time_s=time_s,
                steer_rad=steer_rad,
                yaw_rate_radps=yaw_rate_radps,
                slip_rad=slip_rad,
            )
        set_pose, set_speed, set_time, set_steer, set_yaw_rate, set_slip = _STATE_SETTERS
        set_pose(self, pose)
        set_speed(self, speed_mps)
        set_time(self, time_s)
        set_steer(self, steer_rad)
        set_yaw_rate(self, yaw_rate_radps)
        set_slip(self, slip_rad)


_STATE_SETTERS = slot_setters(
    VehicleState, "pose", "speed_mps", "time_s", "steer_rad", "yaw_rate_radps", "slip_rad"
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

    def __reduce__(self) -> tuple[type[Diagnostics], tuple]:
        """Pickled with `extra` as a plain dict (a read-only view does not pickle), so a
        command crosses to a worker process."""
        return Diagnostics, (*self[:7], dict(self.extra))


NO_DIAGNOSTICS = Diagnostics()


@dataclass(frozen=True, slots=True, init=False)
class Command:
    """A controller's output: drive at `speed_mps` along an arc of `curvature_1pm`.

    Both must be finite: a controller that computes NaN or infinity has a bug, and the
    `ValueError` raised here points at it.
    """

    speed_mps: float  # [m/s], negative to reverse
    curvature_1pm: float  # [1/m], + turns left
    goal_reached: bool = False
    diagnostics: Diagnostics = NO_DIAGNOSTICS

    def __init__(
        self,
        speed_mps: float,
        curvature_1pm: float,
        goal_reached: bool = False,
        diagnostics: Diagnostics = NO_DIAGNOSTICS,
    ) -> None:
        if not (math.isfinite(speed_mps) and math.isfinite(curvature_1pm)):
            raise ValueError(
                f"Command(speed_mps={speed_mps}, curvature_1pm={curvature_1pm}): a "
                "controller must command finite values"
            )
        set_speed, set_curvature, set_goal, set_diagnostics = _COMMAND_SETTERS
        set_speed(self, speed_mps)
        set_curvature(self, curvature_1pm)
        set_goal(self, goal_reached)
        set_diagnostics(self, diagnostics)


_COMMAND_SETTERS = slot_setters(
    Command, "speed_mps", "curvature_1pm", "goal_reached", "diagnostics"
)
