"""The built-in controllers' laws on arrays, for the batched engine (`localmotion.run.batch`).

Each class restates one plugin's scalar law, step for step, on the machinery of
`localmotion.control.batch`; `tests/run/test_batch.py` holds each to its controller (every
metric within 1e-9 on every built-in shape, at the edges too).
"""

from __future__ import annotations

import math
from typing import Any, ClassVar

import numpy as np

from localmotion.control import VehicleSpec
from localmotion.control.batch import (
    FollowerBatch,
    PursuitBatch,
    StateBatch,
    Steering,
    pursuit_curvature,
    py_max,
    py_min,
)
from localmotion.geometry import Projection
from localmotion.geometry.batch import FloatArray, IntArray, Projections, TrackerBatch
from localmotion.geometry.batch import wrap_angle as wrap


class AdaptivePursuitBatch(PursuitBatch):
    """`AdaptivePurePursuit`: the speed-scheduled lookahead shortened by the curvature ahead
    (on the compiled loop too)."""

    compiled: ClassVar[bool] = True
    curvature_ranges: ClassVar[bool] = True

    @classmethod
    def kernel_params(cls, config: Any, vehicle: VehicleSpec) -> dict[str, float]:
        """The compiled loop's adaptive lookahead: the schedule, k_κ and the floor."""
        return {
            **super().kernel_params(config, vehicle),
            "law": 1.0,  # kernel.ADAPTIVE
            "curvature_gain_m": config.curvature_gain_m,
            "lookahead_floor_m": config.lookahead_floor_m,
        }

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.curvature_gain = self.param("curvature_gain_m")
        self.floor = self.param("lookahead_floor_m")

    def lookahead_distance(
        self, rows: IntArray, state: StateBatch, projection: Projections
    ) -> FloatArray:
        """max(L_floor, L_v / (1 + k_κ·|κ|_ahead))."""
        speed_term = self.scheduled_lookahead(rows, state.speed_mps)
        kappa_ahead = self.table.max_abs_curvature(
            self.path[rows], projection.s_m, projection.s_m + speed_term, projection.segment
        )
        curvature_factor = 1.0 + self.curvature_gain[rows] * kappa_ahead
        return np.maximum(self.floor[rows], speed_term / curvature_factor)


class CirclePursuitBatch(PursuitBatch):
    """`PurePursuitCircle`: the circle's exit from the path ahead (searched by the scalar
    `Path.circle_exit` per episode), else the point ahead (on the compiled loop too)."""

    compiled: ClassVar[bool] = True

    @classmethod
    def kernel_params(cls, config: Any, vehicle: VehicleSpec) -> dict[str, float]:
        """The compiled loop's circle pursuit: the schedule, the circle's exit."""
        return {**super().kernel_params(config, vehicle), "law": 4.0}  # kernel.CIRCLE

    def lookahead_point(
        self, rows: IntArray, state: StateBatch, projection: Projections, lookahead_m: FloatArray
    ) -> tuple[FloatArray, FloatArray]:
        """The circle's exit, or the point s_c + L_d ahead where it has none."""
        x, y = self.point_ahead(rows, projection, lookahead_m)
        for k, p in enumerate(self.path[rows].tolist()):
            start = Projection(
                float(projection.x_m[k]),
                float(projection.y_m[k]),
                float(projection.s_m[k]),
                int(projection.segment[k]),
                float(projection.distance_m[k]),
                float(projection.lateral_m[k]),
                float(projection.beyond_m[k]),
            )
            hit = self.table.paths[p].circle_exit(
                float(state.x_m[k]), float(state.y_m[k]), float(lookahead_m[k]), start
            )
            if hit is not None:
                x[k], y[k] = hit.x_m, hit.y_m
        return x, y


class RegulatedPursuitBatch(PursuitBatch):
    """`RegulatedPurePursuit`: curvature and approach constraints, rate limits, and turning on
    the spot on a unicycle (the functions of `localmotion.control.regulation` on arrays; on the
    compiled loop too)."""

    compiled: ClassVar[bool] = True

    @classmethod
    def kernel_params(cls, config: Any, vehicle: VehicleSpec) -> dict[str, float]:
        """The compiled loop's regulated pursuit: the schedule, the constraints, the turn on
        the spot."""
        fixed = config.curvature_lookahead_m
        return {
            **super().kernel_params(config, vehicle),
            "law": 3.0,  # kernel.REGULATED
            "regulation": float(config.curvature_regulation),
            "min_radius_m": config.min_radius_m,
            "min_regulated_speed_mps": config.min_regulated_speed_mps,
            "approach_distance_m": config.approach_distance_m,
            "min_approach_speed_mps": config.min_approach_speed_mps,
            "regulated_accel_mps2": config.max_accel_mps2,
            "regulated_decel_mps2": config.max_decel_mps2,
            "curvature_lookahead_m": math.nan if fixed is None else fixed,
            "rotates": float(vehicle.kind == "unicycle" and config.rotate_to_heading),
            "rotate_min_angle_rad": config.rotate_to_heading_min_angle_rad,
            "rotate_yaw_rate_radps": config.rotate_yaw_rate_radps,
            "rotate_speed_mps": config.rotate_speed_mps,
        }

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        names = (
            "min_radius_m",
            "min_regulated_speed_mps",
            "approach_distance_m",
            "min_approach_speed_mps",
            "max_accel_mps2",
            "max_decel_mps2",
            "rotate_to_heading_min_angle_rad",
            "rotate_yaw_rate_radps",
            "rotate_speed_mps",
        )
        self.p = {name: self.param(name) for name in names}
        self.regulation = np.array([c.curvature_regulation for c in self.configs])
        fixed = [c.curvature_lookahead_m for c in self.configs]
        self.fixed_lookahead = np.array([math.nan if f is None else f for f in fixed])
        unicycle = np.array([v.kind == "unicycle" for v in self.vehicles])
        self.rotates = unicycle & np.array([c.rotate_to_heading for c in self.configs])

    def steer(
        self, rows: IntArray, state: StateBatch, projection: Projections, dt_s: FloatArray
    ) -> Steering:
        """Pursue the carrot, or turn on the spot towards it (unicycle, large bearing)."""
        steering = super().steer(rows, state, projection, dt_s)
        dx = steering.target_x_m - state.x_m
        dy = steering.target_y_m - state.y_m
        c, s = np.cos(state.yaw_rad), np.sin(state.yaw_rad)
        bearing = np.arctan2(-s * dx + c * dy, c * dx + s * dy)
        rotating = self.rotates[rows] & (
            np.abs(bearing) > self.p["rotate_to_heading_min_angle_rad"][rows]
        )
        crawl = np.maximum(np.abs(state.speed_mps), self.p["rotate_speed_mps"][rows])
        kappa = np.minimum(self.p["rotate_yaw_rate_radps"][rows] / crawl, self.max_curvature[rows])
        steering.curvature_1pm = np.where(
            rotating, np.copysign(kappa, bearing), steering.curvature_1pm
        )
        steering.rotating = rotating
        return steering

    def regulate_speed(
        self,
        rows: IntArray,
        state: StateBatch,
        projection: Projections,
        steering: Steering,
        speed_mps: FloatArray,
        dt_s: FloatArray,
    ) -> FloatArray:
        """v = min(v₀, approach term of the curvature term), rate-limited; the crawl when
        rotating."""
        p = {name: values[rows] for name, values in self.p.items()}
        cruise = self.target_speed[rows]
        kappa_r = self._regulation_curvature(rows, state, projection, steering)
        radius = 1.0 / np.maximum(np.abs(kappa_r), 1e-9)
        factor = np.minimum(radius / p["min_radius_m"], 1.0)
        curvature_speed = np.where(
            self.regulation[rows], _scaled(cruise, factor, p["min_regulated_speed_mps"]), cruise
        )
        path = self.path[rows]
        goal_m = np.hypot(self.table.end_x[path] - state.x_m, self.table.end_y[path] - state.y_m)
        remaining = self.table.length[path] - projection.s_m
        approach = p["approach_distance_m"]
        with np.errstate(divide="ignore", invalid="ignore"):
            scaled = _scaled(curvature_speed, goal_m / approach, p["min_approach_speed_mps"])
        approach_speed = np.where(remaining >= approach, curvature_speed, scaled)
        speed = py_min(speed_mps, approach_speed)
        speed = np.where(steering.rotating, py_min(speed_mps, p["rotate_speed_mps"]), speed)
        current = np.abs(state.speed_mps)
        with np.errstate(invalid="ignore"):  # inf·0 on the first tick, as the scalar
            lowest = current - p["max_decel_mps2"] * dt_s
            highest = current + p["max_accel_mps2"] * dt_s
        return py_max(py_min(py_max(speed, lowest), highest), 0.0)

    def _regulation_curvature(
        self, rows: IntArray, state: StateBatch, projection: Projections, steering: Steering
    ) -> FloatArray:
        """κ_r: the carrot's curvature, or that towards the point L_κ ahead [1/m]."""
        fixed = self.fixed_lookahead[rows]
        use = np.flatnonzero(~np.isnan(fixed) & ~steering.rotating)
        kappa = steering.curvature_1pm.copy()
        if use.size:
            x, y = self.point_ahead(rows[use], projection.take(use), fixed[use])
            kappa[use] = pursuit_curvature(state.take(use), x, y, self.max_curvature[rows[use]])
        return kappa


def _scaled(speed_mps: FloatArray, factor: FloatArray, min_speed_mps: FloatArray) -> FloatArray:
    """`localmotion.control.regulation._scaled`: speed·factor within [min, speed] [m/s]."""
    return py_min(speed_mps, py_max(speed_mps * factor, min_speed_mps))


class StanleyBatch(FollowerBatch):
    """`Stanley`: heading error on the blended tangent and the cross-track term at the front
    axle, yaw-rate damping, the heading error's low-pass and the steering's lag (on the
    compiled loop too)."""

    compiled: ClassVar[bool] = True

    @classmethod
    def kernel_params(cls, config: Any, vehicle: VehicleSpec) -> dict[str, float]:
        """The compiled loop's Stanley: gains, damping, reference point, steering limit."""
        bicycle = vehicle.wheelbase_m > 0.0
        wheelbase = vehicle.wheelbase_m if bicycle else config.unicycle_wheelbase_m
        limit = min(config.max_steer_rad, math.atan(wheelbase * vehicle.max_curvature_1pm))
        return {
            "law": 2.0,  # kernel.STANLEY
            "gain": config.gain,
            "softening_mps": config.softening_mps,
            "yaw_rate_gain_s": config.yaw_rate_gain_s,
            "steer_damping_s": config.steer_damping_s,
            "heading_filter_s": config.heading_filter_s,
            "at_front_axle": float(bicycle and config.reference == "front_axle"),
            "law_wheelbase_m": wheelbase,
            "steer_limit_rad": limit,
        }

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.gain = self.param("gain")
        self.softening = self.param("softening_mps")
        self.yaw_rate_gain = self.param("yaw_rate_gain_s")
        self.steer_damping = self.param("steer_damping_s")
        self.heading_filter = self.param("heading_filter_s")
        wheelbase = np.array([v.wheelbase_m for v in self.vehicles])
        self.bicycle = wheelbase > 0.0
        self.wheelbase = np.where(self.bicycle, wheelbase, self.param("unicycle_wheelbase_m"))
        front = np.array([c.reference == "front_axle" for c in self.configs])
        self.at_front = self.bicycle & front
        self.limit = np.minimum(
            self.param("max_steer_rad"), np.arctan(self.wheelbase * self.max_curvature)
        )
        self.front = TrackerBatch(self.table, self.path.copy())
        self.heading_error = np.full(len(self.configs), math.nan)  # the memory: NaN, none yet
        self.steer_memory = np.full(len(self.configs), math.nan)

    def steer(
        self, rows: IntArray, state: StateBatch, projection: Projections, dt_s: FloatArray
    ) -> Steering:
        """δ following ψ_f − atan(k·e/(k_soft + |v|)) + yaw-rate term, as κ = tan(δ)/L."""
        path = self.path[rows]
        wheelbase = self.wheelbase[rows]
        front = self._front(rows, state, projection)
        speed = np.abs(state.speed_mps)
        kappa_path = self.table.curvature_at(path, front.s_m, front.segment)
        path_heading = self.table.blended_heading_at(path, front.s_m, front.segment)
        heading_error = follow(
            self.heading_error[rows],
            wrap(path_heading - state.yaw_rad),
            self.heading_filter[rows],
            dt_s,
        )
        steer = heading_error - np.arctan2(
            self.gain[rows] * front.lateral_m, self.softening[rows] + speed
        )
        steer = np.where(self.at_front[rows], steer, steer + np.arctan(wheelbase * kappa_path))
        damping = self.yaw_rate_gain[rows]
        steer = np.where(
            damping > 0.0, steer + damping * (speed * kappa_path - state.yaw_rate_radps), steer
        )
        previous = np.where(self.bicycle[rows], state.steer_rad, self.steer_memory[rows])
        steer = follow(previous, steer, self.steer_damping[rows], dt_s)
        limit = self.limit[rows]
        steer = np.maximum(-limit, np.minimum(limit, steer))
        self.heading_error[rows], self.steer_memory[rows] = heading_error, steer
        kappa = np.tan(steer) / wheelbase
        no_lookahead = np.full(rows.size, np.nan)
        return Steering(kappa, front.x_m, front.y_m, no_lookahead, np.zeros(rows.size, dtype=bool))

    def _front(self, rows: IntArray, state: StateBatch, projection: Projections) -> Projections:
        """The projection of the reference point: the front axle's own progress where it is
        the reference, else the pose's."""
        k = np.flatnonzero(self.at_front[rows])
        if not k.size:
            return projection
        c, s = np.cos(state.yaw_rad[k]), np.sin(state.yaw_rad[k])
        wheelbase = self.wheelbase[rows[k]]
        fx = state.x_m[k] + c * wheelbase - s * 0.0
        fy = state.y_m[k] + s * wheelbase + c * 0.0
        front = projection.take(np.arange(rows.size))
        front.put(k, self.front.update(rows[k], fx, fy))
        return front


def follow(
    previous: FloatArray, target: FloatArray, time_constant_s: FloatArray, dt_s: FloatArray
) -> FloatArray:
    """`localmotion_plugins.stanley.follow` on arrays: the first-order lag, angles wrapped;
    the target itself with τ = 0, no previous value or no period."""
    with np.errstate(divide="ignore", invalid="ignore"):
        lagged = wrap(previous + dt_s / (time_constant_s + dt_s) * wrap(target - previous))
    plain = (time_constant_s <= 0.0) | (dt_s <= 0.0) | np.isnan(previous)
    return np.where(plain, target, lagged)
