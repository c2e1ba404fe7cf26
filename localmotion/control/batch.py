"""Controllers and vehicle models for many episodes at once (numpy arrays, one row each).

Each class here restates a scalar one of this layer, operation for operation, on arrays:
`VehicleBatch` the unicycle and bicycle models of `localmotion.control.vehicle`,
`FollowerBatch` the section-free part of `PathFollower.compute` (progress, the goal speed,
the command) and `PursuitBatch` the pure-pursuit law of `PursuitController`. A controller
plugin that wants the batched engine names such a class as its `batched_law`; the engine's
tests hold every batched law to its scalar controller (every metric within 1e-9).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from localmotion.control.types import VehicleSpec
from localmotion.control.vehicle import BicycleConfig, UnicycleConfig
from localmotion.geometry.batch import FloatArray, IntArray, PathTable, Projections, TrackerBatch
from localmotion.geometry.batch import wrap_angle as wrap


@dataclass
class StateBatch:
    """The vehicle states of some episodes (`VehicleState`'s fields as arrays)."""

    x_m: FloatArray
    y_m: FloatArray
    yaw_rad: FloatArray
    speed_mps: FloatArray
    time_s: FloatArray
    steer_rad: FloatArray
    yaw_rate_radps: FloatArray

    def take(self, rows: IntArray) -> StateBatch:
        """The states of episodes `rows`."""
        return StateBatch(*(getattr(self, f)[rows] for f in self.__dataclass_fields__))

    def put(self, rows: IntArray, other: StateBatch) -> None:
        """Overwrite the states of episodes `rows`."""
        for name in self.__dataclass_fields__:
            getattr(self, name)[rows] = getattr(other, name)


@dataclass
class CommandBatch:
    """Commands of some episodes, with the diagnostics the episode log keeps."""

    speed_mps: FloatArray
    curvature_1pm: FloatArray
    goal_reached: np.ndarray
    lookahead_x_m: FloatArray
    lookahead_y_m: FloatArray
    lookahead_m: FloatArray


@dataclass
class Steering:
    """`localmotion.control.pursuit.Steering` as arrays."""

    curvature_1pm: FloatArray
    target_x_m: FloatArray
    target_y_m: FloatArray
    lookahead_m: FloatArray


def _clip(value: FloatArray, limit: FloatArray) -> FloatArray:
    return np.maximum(-limit, np.minimum(limit, value))


def _column(values: Sequence[Any]) -> FloatArray:
    return np.array(values, dtype=float)


class VehicleBatch:
    """The vehicle models of many episodes (`UnicycleConfig` and `BicycleConfig` mixed)."""

    def __init__(self, configs: Sequence[UnicycleConfig | BicycleConfig], dt_s: FloatArray):
        self.dt_s = dt_s
        self.bicycle = np.array([isinstance(c, BicycleConfig) for c in configs])
        self.max_speed = _column([c.max_speed_mps for c in configs])
        self.max_reverse = _column([c.max_reverse_speed_mps for c in configs])
        self.max_accel = _column([c.max_accel_mps2 for c in configs])
        self.max_decel = _column([c.max_decel_mps2 for c in configs])
        self.max_curvature = _column([c.max_curvature_1pm for c in configs])
        self.max_yaw_rate = _column([getattr(c, "max_yaw_rate_radps", math.inf) for c in configs])
        self.wheelbase = _column([getattr(c, "wheelbase_m", 1.0) for c in configs])
        self.max_steer = _column([getattr(c, "max_steer_rad", math.inf) for c in configs])
        self.max_steer_rate = _column(
            [getattr(c, "max_steer_rate_radps", math.inf) for c in configs]
        )

    def step(self, rows: IntArray, state: StateBatch, command: CommandBatch) -> StateBatch:
        """`step` of each episode's model: speed limits, then curvature and steering."""
        dt = self.dt_s[rows]
        v = state.speed_mps
        target = np.maximum(
            -self.max_reverse[rows], np.minimum(self.max_speed[rows], command.speed_mps)
        )
        delta = target - v
        accelerating = delta * np.where(v != 0.0, v, delta) > 0.0
        limit = np.where(accelerating, self.max_accel[rows], self.max_decel[rows]) * dt
        speed = v + _clip(delta, limit)
        speed = np.where(speed * v < 0.0, 0.0, speed)
        kappa = _clip(command.curvature_1pm, self.max_curvature[rows])
        wheelbase = self.wheelbase[rows]
        steer = _clip(np.arctan(wheelbase * kappa), self.max_steer[rows])
        rate = self.max_steer_rate[rows]
        limited = rate < math.inf
        steer = np.where(
            limited, state.steer_rad + _clip(steer - state.steer_rad, rate * dt), steer
        )
        bicycle = self.bicycle[rows]
        yaw_rate = np.where(
            bicycle,
            speed * np.tan(steer) / wheelbase,
            _clip(speed * kappa, self.max_yaw_rate[rows]),
        )
        steer = np.where(bicycle, steer, 0.0)
        return StateBatch(
            state.x_m + speed * np.cos(state.yaw_rad) * dt,
            state.y_m + speed * np.sin(state.yaw_rad) * dt,
            wrap(state.yaw_rad + yaw_rate * dt),
            speed,
            state.time_s + dt,
            steer,
            yaw_rate,
        )


class FollowerBatch:
    """`PathFollower.compute` on paths without cusps: progress, goal speed, command.

    Subclasses restate `steer` and may restate `regulate_speed`, as the scalar classes do.
    """

    def __init__(
        self, configs: Sequence[Any], table: PathTable, path: IntArray, vehicles: list[VehicleSpec]
    ) -> None:
        self.configs = configs
        self.table = table
        self.path = path
        self.vehicles = vehicles
        self.tracker = TrackerBatch(table, path.copy())
        self.target_speed = self.param("target_speed_mps")
        self.goal_tolerance = self.param("goal_tolerance_m")
        self.goal_decel = self.param("goal_decel_mps2")

    def param(self, name: str) -> FloatArray:
        """The config field `name` of every episode."""
        return _column([getattr(c, name) for c in self.configs])

    def compute(self, rows: IntArray, state: StateBatch) -> tuple[CommandBatch, Projections]:
        """The commands of episodes `rows` and the projections they were computed from."""
        path = self.path[rows]
        projection = self.tracker.update(rows, state.x_m, state.y_m)
        to_goal = np.hypot(self.table.end_x[path] - state.x_m, self.table.end_y[path] - state.y_m)
        along = self.table.length[path] - projection.s_m
        tolerance = self.goal_tolerance[rows]
        arrived = (to_goal <= tolerance) & (along <= tolerance)
        remaining = np.maximum(along, to_goal)
        speed = np.minimum(
            self.target_speed[rows], np.sqrt(2.0 * self.goal_decel[rows] * remaining)
        )
        steering = self.steer(rows, state, projection)
        moving = np.flatnonzero(~arrived)
        regulated = np.zeros(rows.size)
        if moving.size:
            regulated[moving] = self.regulate_speed(
                rows[moving],
                state.take(moving),
                projection.take(moving),
                _take_steering(steering, moving),
                speed[moving],
            )
        command = CommandBatch(
            regulated,
            np.where(arrived, 0.0, steering.curvature_1pm),
            arrived,
            steering.target_x_m,
            steering.target_y_m,
            steering.lookahead_m,
        )
        return command, projection

    def steer(self, rows: IntArray, state: StateBatch, projection: Projections) -> Steering:
        """The steering law (the scalar `steer`), for episodes `rows`."""
        raise NotImplementedError

    def regulate_speed(
        self,
        rows: IntArray,
        state: StateBatch,
        projection: Projections,
        steering: Steering,
        speed_mps: FloatArray,
    ) -> FloatArray:
        """The scalar `regulate_speed`, for episodes `rows` that have not arrived."""
        return speed_mps


def _take_steering(steering: Steering, where: IntArray) -> Steering:
    return Steering(
        steering.curvature_1pm[where],
        steering.target_x_m[where],
        steering.target_y_m[where],
        steering.lookahead_m[where],
    )


def pursuit_curvature(state: StateBatch, x_m: FloatArray, y_m: FloatArray) -> FloatArray:
    """`localmotion.control.pursuit_curvature`: κ = 2·y_r/(x_r² + y_r²), 0 at the vehicle."""
    dx, dy = x_m - state.x_m, y_m - state.y_m
    c, s = np.cos(state.yaw_rad), np.sin(state.yaw_rad)
    x_r, y_r = c * dx + s * dy, -s * dx + c * dy
    dist_sq = x_r * x_r + y_r * y_r
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(dist_sq <= 1e-18, 0.0, 2.0 * y_r / dist_sq)


class PursuitBatch(FollowerBatch):
    """`PursuitController`: the lookahead schedule, the arclength point and κ = 2·y_r/ℓ²."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.lookahead = self.param("lookahead_m")
        self.lookahead_gain = self.param("lookahead_gain_s")
        self.max_lookahead = self.param("max_lookahead_m")

    def scheduled_lookahead(self, rows: IntArray, speed_mps: FloatArray) -> FloatArray:
        """L_d = clip(L_min + k_v·|v|, L_min, L_max) [m]."""
        return np.minimum(
            self.max_lookahead[rows],
            self.lookahead[rows] + self.lookahead_gain[rows] * np.abs(speed_mps),
        )

    def lookahead_distance(
        self, rows: IntArray, state: StateBatch, projection: Projections
    ) -> FloatArray:
        """Lookahead distance [m] (the scalar `lookahead_distance`)."""
        return self.scheduled_lookahead(rows, state.speed_mps)

    def lookahead_point(
        self, rows: IntArray, state: StateBatch, projection: Projections, lookahead_m: FloatArray
    ) -> tuple[FloatArray, FloatArray]:
        """The point to pursue: the path point at s_c + L_d (the scalar `lookahead_point`)."""
        return self.table.point_at(
            self.path[rows], projection.s_m + lookahead_m, projection.segment
        )

    def steer(self, rows: IntArray, state: StateBatch, projection: Projections) -> Steering:
        """Pursue the lookahead point."""
        lookahead_m = self.lookahead_distance(rows, state, projection)
        x, y = self.lookahead_point(rows, state, projection, lookahead_m)
        return Steering(pursuit_curvature(state, x, y), x, y, lookahead_m)
