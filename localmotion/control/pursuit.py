"""Shared machinery of the path followers: progress, cusps and reversing, goal speed, and the
pure-pursuit family's curvature law and lookahead schedule."""

from __future__ import annotations

import math
from typing import ClassVar, NamedTuple

from pydantic import Field, model_validator

from localmotion.control.controller import ControllerConfig
from localmotion.control.types import NAN, Command, Diagnostics, VehicleSpec, VehicleState
from localmotion.geometry import Path, Pose2D, Projection, SectionTracker


def pursuit_curvature(pose: Pose2D, x_m: float, y_m: float) -> float:
    """Curvature [1/m] of the arc tangent to the heading through a world point:
    κ = 2·y_r / (x_r² + y_r²), 0 when the point is at the vehicle."""
    x_r, y_r = pose.to_body(x_m, y_m)
    dist_sq = x_r * x_r + y_r * y_r
    return 0.0 if dist_sq <= 1e-18 else 2.0 * y_r / dist_sq


class FollowerConfig(ControllerConfig):
    """Parameters every path follower shares: speed, goal, and reversing at cusps."""

    target_speed_mps: float = Field(1.5, gt=0, description="Cruise speed command [m/s].")
    goal_tolerance_m: float = Field(
        0.2, gt=0, description="Distance to the path's end (or a cusp) that counts as arrived [m]."
    )
    goal_decel_mps2: float = Field(
        1.0, gt=0, description="Deceleration planned for stopping at the goal or a cusp [m/s²]."
    )
    reverse_at_cusps: bool = Field(
        True,
        description="Split the path where it turns back on itself and drive alternate sections "
        "in reverse; false drives the whole path forwards.",
    )
    cusp_angle_rad: float = Field(
        math.pi / 2,
        gt=0,
        lt=math.pi,
        description="A vertex where the path turns by more than this is a cusp [rad].",
    )
    cusp_stop_speed_mps: float = Field(
        0.05, gt=0, description="Speed below which the vehicle counts as stopped at a cusp [m/s]."
    )


class PursuitConfig(FollowerConfig):
    """Parameters every pure-pursuit variant shares."""

    lookahead_m: float = Field(
        0.8, gt=0, description="Lookahead distance at standstill, L_min [m]."
    )
    lookahead_gain_s: float = Field(
        0.8, ge=0, description="Speed schedule k_v: L_d = clip(L_min + k_v·|v|, L_min, L_max) [s]."
    )
    max_lookahead_m: float = Field(3.5, gt=0, description="Upper bound L_max on L_d [m].")

    @model_validator(mode="after")
    def _lookahead_bounds(self) -> PursuitConfig:
        if self.max_lookahead_m < self.lookahead_m:
            raise ValueError(
                f"max_lookahead_m ({self.max_lookahead_m}) must be >= lookahead_m "
                f"({self.lookahead_m})"
            )
        return self


class Steering(NamedTuple):
    """A steering law's output, in the travel frame (body frame flipped when reversing)."""

    curvature_1pm: float  # curvature as if driving forwards in the travel frame [1/m]
    target_x_m: float = NAN  # the point the law aimed at (lookahead / reference point) [m]
    target_y_m: float = NAN
    lookahead_m: float = NAN  # lookahead distance used [m]


class PathFollower:
    """Template for controllers that follow a path section by section, stopping at its end.

    The path is split at its cusps (`localmotion.geometry.split_at_cusps`); sections alternate
    forwards and reverse, starting forwards. On each section the subclass's `steer` sees the
    vehicle in the *travel frame* (yaw flipped by π when reversing), so a law written for
    forward driving also backs up: the follower negates its curvature and speed in reverse
    (ω = v·κ keeps its sense). Speed: cruise, capped by v = sqrt(2·a·d) to stop at the end of
    the section; at a cusp it commands zero until the vehicle has stopped, then takes the next
    section. Subclasses implement `steer` and may refine the speed with `regulate_speed`.
    """

    Config: ClassVar[type[FollowerConfig]] = FollowerConfig
    speed_field: ClassVar[str] = "target_speed_mps"  # the cruise speed a benchmark may set

    def __init__(self, config: FollowerConfig) -> None:
        self.config = config
        self._tracker: SectionTracker | None = None
        self.vehicle: VehicleSpec | None = None

    @property
    def tracker(self) -> SectionTracker:
        """The path's sections and the progress along the current one."""
        if self._tracker is None:
            raise RuntimeError(f"{type(self).__name__}.reset(path, vehicle) was not called")
        return self._tracker

    @property
    def path(self) -> Path:
        """The path section being tracked (the whole path when it has no cusps)."""
        return self.tracker.section.path

    @property
    def reversing(self) -> bool:
        """Whether the current section is driven in reverse."""
        return self.tracker.section.reverse

    def reset(self, path: Path, vehicle: VehicleSpec) -> None:
        """Track `path` from scratch."""
        c = self.config
        self._tracker = SectionTracker(path, c.cusp_angle_rad if c.reverse_at_cusps else None)
        self.vehicle = vehicle

    def travel_pose(self, pose: Pose2D) -> Pose2D:
        """The pose as a vehicle driving forwards along the section sees it (yaw + π reversing)."""
        return Pose2D(pose.x_m, pose.y_m, pose.yaw_rad + math.pi) if self.reversing else pose

    def steer(
        self, state: VehicleState, projection: Projection, extra: dict[str, float]
    ) -> Steering:
        """The steering law on the current section (`projection` is on it), in the travel
        frame; notes go into `extra`."""
        raise NotImplementedError

    def regulate_speed(
        self,
        state: VehicleState,
        projection: Projection,
        steering: Steering,
        speed_mps: float,
        extra: dict[str, float],
    ) -> float:
        """Refine the speed magnitude [m/s] (given: cruise capped to stop at the section's end)."""
        return speed_mps

    def compute(self, state: VehicleState) -> Command:
        """Steer along the current section; stop at cusps and at the end of the path."""
        tracker = self.tracker
        pose = state.pose
        whole, projection = self._progress(pose)
        speed, arrived = self._goal_speed(pose, projection)
        at_cusp = arrived and not tracker.is_last
        if at_cusp and abs(state.speed_mps) <= self.config.cusp_stop_speed_mps:
            tracker.advance()
            whole, projection = self._progress(pose)
            speed, arrived = self._goal_speed(pose, projection)
            at_cusp = False
        extra: dict[str, float] = {}
        steering = self.steer(state, projection, extra)
        direction = -1.0 if self.reversing else 1.0
        if arrived:
            speed, kappa = 0.0, 0.0
        else:
            speed = self.regulate_speed(state, projection, steering, speed, extra)
            kappa = direction * steering.curvature_1pm
        if len(tracker.sections) > 1:
            extra["section"] = float(tracker.index)
            extra["direction"] = direction
        return Command(
            direction * speed,
            kappa,
            arrived and not at_cusp,
            Diagnostics(
                whole.x_m,
                whole.y_m,
                whole.s_m,
                steering.target_x_m,
                steering.target_y_m,
                steering.lookahead_m,
                whole.lateral_m,
                extra,
            ),
        )

    def _progress(self, pose: Pose2D) -> tuple[Projection, Projection]:
        """The vehicle's projection on the whole path and on the current section."""
        whole = self.tracker.update(pose.x_m, pose.y_m)
        local = self.tracker.local
        assert local is not None  # set by update
        return whole, local

    def _goal_speed(self, pose: Pose2D, projection: Projection) -> tuple[float, bool]:
        """Cruise speed capped by v = sqrt(2·a·d) to stop at the section's end; arrived or not."""
        c = self.config
        path = self.path
        goal_x, goal_y = path.end_xy
        to_goal_m = math.hypot(goal_x - pose.x_m, goal_y - pose.y_m)
        along_m = path.length_m - projection.s_m
        # Both conditions: on a closed path the start is also within reach of the end point.
        if to_goal_m <= c.goal_tolerance_m and along_m <= c.goal_tolerance_m:
            return 0.0, True
        remaining_m = max(along_m, to_goal_m)
        return min(c.target_speed_mps, math.sqrt(2.0 * c.goal_decel_mps2 * remaining_m)), False


class PursuitController(PathFollower):
    """Template for pure-pursuit variants: subclasses may change the lookahead distance and point.

    Each tick: progress along the section (local search), lookahead distance, lookahead point
    (capped at the section's end, so never beyond a cusp), κ = 2·y_r/(x_r² + y_r²) in the
    travel frame, and a speed that stops the vehicle at the end of the section.
    """

    Config: ClassVar[type[PursuitConfig]] = PursuitConfig
    config: PursuitConfig

    def scheduled_lookahead(self, speed_mps: float) -> float:
        """L_d = clip(L_min + k_v·|v|, L_min, L_max) [m]."""
        c = self.config
        return min(c.max_lookahead_m, c.lookahead_m + c.lookahead_gain_s * abs(speed_mps))

    def lookahead_distance(
        self, state: VehicleState, projection: Projection, extra: dict[str, float]
    ) -> float:
        """Lookahead distance [m]; terms worth reporting go into `extra`."""
        return self.scheduled_lookahead(state.speed_mps)

    def lookahead_point(
        self,
        state: VehicleState,
        projection: Projection,
        lookahead_m: float,
        extra: dict[str, float],
    ) -> tuple[float, float]:
        """The point to pursue, in world coordinates [m]; notes go into `extra`.

        By default the path point at s_c + L_d (clamped to the section's end).
        """
        return self.path.point_at(projection.s_m + lookahead_m, projection.segment)

    def steer(
        self, state: VehicleState, projection: Projection, extra: dict[str, float]
    ) -> Steering:
        """Pursue the lookahead point: κ = 2·y_r/(x_r² + y_r²) in the travel frame."""
        lookahead_m = self.lookahead_distance(state, projection, extra)
        look_x, look_y = self.lookahead_point(state, projection, lookahead_m, extra)
        kappa = pursuit_curvature(self.travel_pose(state.pose), look_x, look_y)
        return Steering(kappa, look_x, look_y, lookahead_m)
