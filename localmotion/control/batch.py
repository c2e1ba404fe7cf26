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
from typing import Any, ClassVar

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
    rotating: np.ndarray

    @classmethod
    def empty(cls, count: int) -> Steering:
        """`count` steerings, all zero."""
        return cls(*(np.zeros(count) for _ in range(4)), np.zeros(count, dtype=bool))

    def put(self, where: IntArray, other: Steering) -> None:
        """Overwrite the entries at `where` with `other`'s."""
        for name in self.__dataclass_fields__:
            getattr(self, name)[where] = getattr(other, name)


def _clip(value: FloatArray, limit: FloatArray) -> FloatArray:
    return np.maximum(-limit, np.minimum(limit, value))


def _column(values: Sequence[Any]) -> FloatArray:
    return np.array(values, dtype=float)


def py_min(a: FloatArray, b: FloatArray | float) -> FloatArray:
    """Python's `min(a, b)` elementwise: b where b < a, else a (NaN as Python treats it)."""
    return np.where(b < a, b, a)


def py_max(a: FloatArray, b: FloatArray | float) -> FloatArray:
    """Python's `max(a, b)` elementwise: b where b > a, else a (NaN as Python treats it)."""
    return np.where(b > a, b, a)


def towards(current: FloatArray, target: FloatArray, max_step: FloatArray) -> FloatArray:
    """`localmotion.control.vehicle._towards`: `target`, or the value `max_step` from `current`
    towards it when it is farther, stepped back to within `max_step` as the scalar does."""
    near = np.abs(target - current) <= max_step
    value = current + np.copysign(max_step, target - current)
    over = np.flatnonzero(~near & (np.abs(value - current) > max_step))
    while over.size:  # the sum rounded away from current (rare): one ulp back, as the scalar
        value[over] = np.nextafter(value[over], current[over])
        over = over[np.abs(value[over] - current[over]) > max_step[over]]
    return np.where(near, target, value)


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
        self.spec_curvature = _column([c.spec().max_curvature_1pm for c in configs])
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
        speed = towards(v, target, limit)
        speed = np.where(speed * v < 0.0, 0.0, speed)
        kappa = _clip(command.curvature_1pm, self.max_curvature[rows])
        wheelbase = self.wheelbase[rows]
        steer = _clip(np.arctan(wheelbase * kappa), self.max_steer[rows])
        steer = towards(state.steer_rad, steer, self.max_steer_rate[rows] * dt)
        kappa_steer = _clip(np.tan(steer) / wheelbase, self.spec_curvature[rows])
        bicycle = self.bicycle[rows]
        yaw_rate = np.where(
            bicycle, speed * kappa_steer, _clip(speed * kappa, self.max_yaw_rate[rows])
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
    """`PathFollower.compute` on paths without cusps: progress, the approach to the end (past
    it: the pursuit law back to the end point, or a stop), the goal speed, the command.

    Subclasses restate `steer` and may restate `regulate_speed`, as the scalar classes do.
    A law the compiled loop (`localmotion.run.kernel`) also restates declares `compiled =
    True` itself (a subclass that restates part of a law does not inherit it) and gives the
    loop its parameters (`kernel_params`: names of `kernel.LAW_PARAMS`); the batched engine
    then runs it there instead of on these arrays.
    """

    compiled: ClassVar[bool] = False
    # The compiled loop reads the path's range maxima of |κ| (`Path.max_abs_curvature`).
    curvature_ranges: ClassVar[bool] = False

    @classmethod
    def kernel_params(cls, config: Any, vehicle: VehicleSpec) -> dict[str, float]:
        """The compiled loop's parameters of this law (for a class with `compiled`)."""
        raise NotImplementedError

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
        self.stop_speed = self.param("cusp_stop_speed_mps")
        self.max_curvature = _column([v.max_curvature_1pm for v in vehicles])
        self.max_decel = _column([v.max_decel_mps2 for v in vehicles])
        self.goal_decel = np.minimum(self.param("goal_decel_mps2"), self.max_decel)
        self.last_time = np.full(len(configs), math.nan)  # None in the scalar follower

    def param(self, name: str) -> FloatArray:
        """The config field `name` of every episode."""
        return _column([getattr(c, name) for c in self.configs])

    def compute(self, rows: IntArray, state: StateBatch) -> tuple[CommandBatch, Projections]:
        """The commands of episodes `rows` and the projections they were computed from."""
        projection = self.tracker.update(rows, state.x_m, state.y_m)
        stop_m, at_end, from_beyond = self._approach(rows, state, projection)
        last = self.last_time[rows]
        dt_s = np.where(np.isnan(last), 0.0, np.maximum(state.time_s - last, 0.0))
        self.last_time[rows] = state.time_s
        steering = self._steering(rows, state, projection, dt_s, from_beyond)
        speed = np.minimum(self.target_speed[rows], np.sqrt(2.0 * self.goal_decel[rows] * stop_m))
        speed = self.regulate_speed(rows, state, projection, steering, speed, dt_s)
        # Never more braking than the vehicle has (an end line passed at speed).
        current = np.abs(state.speed_mps)
        floor = np.where(
            (dt_s > 0.0) & (state.speed_mps > 0.0), current - self.max_decel[rows] * dt_s, -np.inf
        )
        speed = np.maximum(speed, floor)
        kappa = _clip(steering.curvature_1pm, self.max_curvature[rows])
        arrived = at_end & (current <= self.stop_speed[rows])
        command = CommandBatch(
            speed,
            kappa,
            arrived,
            steering.target_x_m,
            steering.target_y_m,
            steering.lookahead_m,
        )
        return command, projection

    def _approach(
        self, rows: IntArray, state: StateBatch, projection: Projections
    ) -> tuple[FloatArray, np.ndarray, np.ndarray]:
        """`PathFollower._approach`: (distance left to stop in, ≥ 0 [m]; within the goal
        tolerance of the end; past the end line facing back towards the end point)."""
        path, tol = self.path[rows], self.goal_tolerance[rows]
        table = self.table
        dx, dy = table.end_x[path] - state.x_m, table.end_y[path] - state.y_m
        length = table.length[path]
        at_end = (np.hypot(dx, dy) <= tol) & (length - projection.s_m <= tol)
        before = projection.beyond_m <= 0.0
        ahead_m = np.cos(state.yaw_rad) * dx + np.sin(state.yaw_rad) * dy
        facing_back = np.cos(state.yaw_rad - table.end_heading[path]) < 0.0
        from_beyond = ~before & facing_back & (ahead_m > tol)
        left_m = length - projection.s_m - projection.beyond_m
        stop_m = np.where(before, left_m, np.where(from_beyond, ahead_m, 0.0))
        return np.maximum(stop_m, 0.0), at_end, from_beyond

    def _steering(
        self,
        rows: IntArray,
        state: StateBatch,
        projection: Projections,
        dt_s: FloatArray,
        from_beyond: np.ndarray,
    ) -> Steering:
        """The law's steering; past the end facing back, the pursuit law to the end point
        (the law is not asked then, as the scalar follower does not ask it)."""
        if not from_beyond.any():
            return self.steer(rows, state, projection, dt_s)
        steering = Steering.empty(rows.size)
        law = np.flatnonzero(~from_beyond)
        if law.size:
            steering.put(
                law, self.steer(rows[law], state.take(law), projection.take(law), dt_s[law])
            )
        back = np.flatnonzero(from_beyond)
        path = self.path[rows[back]]
        x, y = self.table.end_x[path], self.table.end_y[path]
        kappa = pursuit_curvature(state.take(back), x, y, self.max_curvature[rows[back]])
        steering.put(
            back, Steering(kappa, x, y, np.full(back.size, np.nan), np.zeros(back.size, dtype=bool))
        )
        return steering

    def steer(
        self, rows: IntArray, state: StateBatch, projection: Projections, dt_s: FloatArray
    ) -> Steering:
        """The steering law (the scalar `steer`), for episodes `rows`."""
        raise NotImplementedError

    def regulate_speed(
        self,
        rows: IntArray,
        state: StateBatch,
        projection: Projections,
        steering: Steering,
        speed_mps: FloatArray,
        dt_s: FloatArray,
    ) -> FloatArray:
        """The scalar `regulate_speed`, for episodes `rows`."""
        return speed_mps


def pursuit_curvature(
    state: StateBatch, x_m: FloatArray, y_m: FloatArray, max_curvature_1pm: FloatArray
) -> FloatArray:
    """`localmotion.control.pursuit_curvature`: κ = 2·y_r/(x_r² + y_r²) ahead; abeam or behind,
    ±κ_max (±2/ℓ when unlimited) towards the point's side; 0 at the vehicle."""
    dx, dy = x_m - state.x_m, y_m - state.y_m
    c, s = np.cos(state.yaw_rad), np.sin(state.yaw_rad)
    x_r, y_r = c * dx + s * dy, -s * dx + c * dy
    dist_sq = x_r * x_r + y_r * y_r
    distance = np.sqrt(dist_sq)
    with np.errstate(divide="ignore", invalid="ignore"):
        ahead = 2.0 * y_r / dist_sq
        turn = np.where(np.isfinite(max_curvature_1pm), max_curvature_1pm, 2.0 / distance)
    turn = np.where(y_r < -1e-9 * distance, -turn, turn)
    return np.where(dist_sq <= 1e-18, 0.0, np.where(x_r > 0.0, ahead, turn))


class PursuitBatch(FollowerBatch):
    """`PursuitController`: the lookahead schedule, the point ahead (continued past the end)
    and the pursuit law.

    The batched engine runs this very law on its compiled loop (`compiled`)."""

    compiled: ClassVar[bool] = True

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.lookahead = self.param("lookahead_m")
        self.lookahead_gain = self.param("lookahead_gain_s")
        self.max_lookahead = self.param("max_lookahead_m")

    @classmethod
    def kernel_params(cls, config: Any, vehicle: VehicleSpec) -> dict[str, float]:
        """The compiled loop's law: the pursuit and its lookahead schedule."""
        return {
            "law": 0.0,  # kernel.PURSUIT
            "lookahead_m": config.lookahead_m,
            "lookahead_gain_s": config.lookahead_gain_s,
            "max_lookahead_m": config.max_lookahead_m,
        }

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
        """The point to pursue (the scalar `lookahead_point`): the point ahead."""
        return self.point_ahead(rows, projection, lookahead_m)

    def point_ahead(
        self, rows: IntArray, projection: Projections, distance_m: FloatArray
    ) -> tuple[FloatArray, FloatArray]:
        """`PursuitController.point_ahead`: the path point `distance_m` past the projection;
        past the end, on the arc of the end's heading and curvature [m]."""
        path = self.path[rows]
        table = self.table
        s_m = projection.s_m + distance_m
        x, y = table.point_at(path, s_m, projection.segment)
        past = np.flatnonzero(s_m > table.length[path])
        if past.size:
            end = path[past]
            heading, kappa = table.end_heading[end], table.end_curvature[end]
            over = s_m[past] - table.length[end]
            turn = kappa * over
            straight = np.abs(turn) < 1e-9
            with np.errstate(divide="ignore", invalid="ignore"):
                arc_x = (np.sin(heading + turn) - np.sin(heading)) / kappa
                arc_y = -(np.cos(heading + turn) - np.cos(heading)) / kappa
            x[past] = table.end_x[end] + np.where(straight, over * np.cos(heading), arc_x)
            y[past] = table.end_y[end] + np.where(straight, over * np.sin(heading), arc_y)
        return x, y

    def steer(
        self, rows: IntArray, state: StateBatch, projection: Projections, dt_s: FloatArray
    ) -> Steering:
        """Pursue the lookahead point."""
        lookahead_m = self.lookahead_distance(rows, state, projection)
        x, y = self.lookahead_point(rows, state, projection, lookahead_m)
        kappa = pursuit_curvature(state, x, y, self.max_curvature[rows])
        return Steering(kappa, x, y, lookahead_m, np.zeros(rows.size, dtype=bool))
