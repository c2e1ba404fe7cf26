"""The built-in controllers' laws on arrays, for the batched engine (`localmotion.run.batch`).

Each class restates one plugin's scalar law, step for step, on the machinery of
`localmotion.control.batch`; `tests/run/test_batch.py` holds each to its controller (every
metric within 1e-9 on every built-in shape).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from localmotion.control.batch import (
    FollowerBatch,
    PursuitBatch,
    StateBatch,
    Steering,
    pursuit_curvature,
)
from localmotion.geometry import Projection
from localmotion.geometry.batch import FloatArray, IntArray, Projections, TrackerBatch
from localmotion.geometry.batch import wrap_angle as wrap


class AdaptivePursuitBatch(PursuitBatch):
    """`AdaptivePurePursuit`: the speed-scheduled lookahead shortened by curvature and error."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.curvature_gain = self.param("curvature_gain_m")
        self.cross_track_gain = self.param("cross_track_gain_1pm")
        self.floor = self.param("lookahead_floor_m")

    def lookahead_distance(
        self, rows: IntArray, state: StateBatch, projection: Projections
    ) -> FloatArray:
        """max(L_floor, L_v / ((1 + k_κ·|κ|_ahead)·(1 + k_e·|e|)))."""
        speed_term = self.scheduled_lookahead(rows, state.speed_mps)
        kappa_ahead = self.table.max_abs_curvature(
            self.path[rows], projection.s_m, projection.s_m + speed_term, projection.segment
        )
        curvature_factor = 1.0 + self.curvature_gain[rows] * kappa_ahead
        cross_track_factor = 1.0 + self.cross_track_gain[rows] * np.abs(projection.lateral_m)
        return np.maximum(self.floor[rows], speed_term / (curvature_factor * cross_track_factor))


class CirclePursuitBatch(PursuitBatch):
    """`PurePursuitCircle`: the circle's exit from the path ahead (searched by the scalar
    `Path.circle_exit` per episode), else the arclength point."""

    def lookahead_point(
        self, rows: IntArray, state: StateBatch, projection: Projections, lookahead_m: FloatArray
    ) -> tuple[FloatArray, FloatArray]:
        """The circle's exit, or the arclength point s_c + L_d where it has none."""
        x, y = super().lookahead_point(rows, state, projection, lookahead_m)
        for k, p in enumerate(self.path[rows].tolist()):
            start = Projection(
                float(projection.x_m[k]),
                float(projection.y_m[k]),
                float(projection.s_m[k]),
                int(projection.segment[k]),
                float(projection.distance_m[k]),
                float(projection.lateral_m[k]),
            )
            hit = self.table.paths[p].circle_exit(
                float(state.x_m[k]), float(state.y_m[k]), float(lookahead_m[k]), start
            )
            if hit is not None:
                x[k], y[k] = hit.x_m, hit.y_m
        return x, y


class RegulatedPursuitBatch(PursuitBatch):
    """`RegulatedPurePursuit`: curvature and approach regulation, rate limits, and turning on
    the spot on a unicycle."""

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
        self.max_curvature = np.array([v.max_curvature_1pm for v in self.vehicles])
        self.last_time = np.full(len(self.configs), math.nan)  # None in the scalar law
        self.rotating = np.zeros(len(self.configs), dtype=bool)

    def steer(self, rows: IntArray, state: StateBatch, projection: Projections) -> Steering:
        """Pursue the carrot, or turn on the spot towards it (unicycle, large bearing)."""
        steering = super().steer(rows, state, projection)
        dx = steering.target_x_m - state.x_m
        dy = steering.target_y_m - state.y_m
        c, s = np.cos(state.yaw_rad), np.sin(state.yaw_rad)
        bearing = np.arctan2(-s * dx + c * dy, c * dx + s * dy)
        rotating = self.rotates[rows] & (
            np.abs(bearing) > self.p["rotate_to_heading_min_angle_rad"][rows]
        )
        crawl = np.maximum(np.abs(state.speed_mps), self.p["rotate_speed_mps"][rows])
        kappa = np.minimum(self.p["rotate_yaw_rate_radps"][rows] / crawl, self.max_curvature[rows])
        self.rotating[rows] = rotating
        steering.curvature_1pm = np.where(
            rotating, np.copysign(kappa, bearing), steering.curvature_1pm
        )
        return steering

    def regulate_speed(
        self,
        rows: IntArray,
        state: StateBatch,
        projection: Projections,
        steering: Steering,
        speed_mps: FloatArray,
    ) -> FloatArray:
        """v = min(v₀, curvature term, approach term), rate-limited; the crawl when rotating."""
        p = {name: values[rows] for name, values in self.p.items()}
        rotating = self.rotating[rows]
        kappa_r = self._regulation_curvature(rows, state, projection, steering, rotating)
        radius = 1.0 / np.maximum(np.abs(kappa_r), 1e-9)
        slow = self.regulation[rows] & (radius < p["min_radius_m"])
        curvature_speed = np.where(
            slow,
            np.maximum(speed_mps * radius / p["min_radius_m"], p["min_regulated_speed_mps"]),
            speed_mps,
        )
        remaining = self.table.length[self.path[rows]] - projection.s_m
        approach = p["approach_distance_m"]
        with np.errstate(divide="ignore", invalid="ignore"):
            scaled = np.maximum(speed_mps * remaining / approach, p["min_approach_speed_mps"])
        approach_speed = np.where(remaining < approach, scaled, speed_mps)
        speed = np.where(
            rotating,
            p["rotate_speed_mps"],
            np.minimum(np.minimum(speed_mps, curvature_speed), approach_speed),
        )
        last = self.last_time[rows]
        dt = np.where(np.isnan(last), 0.0, np.maximum(state.time_s - last, 0.0))
        current = np.abs(state.speed_mps)
        speed = np.minimum(
            np.maximum(speed, current - p["max_decel_mps2"] * dt),
            current + p["max_accel_mps2"] * dt,
        )
        self.last_time[rows] = state.time_s
        return np.maximum(speed, 0.0)

    def _regulation_curvature(
        self,
        rows: IntArray,
        state: StateBatch,
        projection: Projections,
        steering: Steering,
        rotating: np.ndarray,
    ) -> FloatArray:
        """κ_r: the carrot's curvature, or that towards the point L_κ ahead [1/m]."""
        fixed = self.fixed_lookahead[rows]
        use = ~np.isnan(fixed) & ~rotating
        kappa = steering.curvature_1pm.copy()
        if use.any():
            k = np.flatnonzero(use)
            x, y = self.table.point_at(
                self.path[rows[k]], projection.s_m[k] + fixed[k], projection.segment[k]
            )
            kappa[k] = pursuit_curvature(state.take(k), x, y)
        return kappa


class StanleyBatch(FollowerBatch):
    """`Stanley`: heading error, the cross-track term at the front axle, yaw-rate damping."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.gain = self.param("gain")
        self.softening = self.param("softening_mps")
        self.yaw_rate_gain = self.param("yaw_rate_gain_s")
        self.max_steer = self.param("max_steer_rad")
        wheelbase = np.array([v.wheelbase_m for v in self.vehicles])
        bicycle = wheelbase > 0.0
        self.wheelbase = np.where(bicycle, wheelbase, self.param("unicycle_wheelbase_m"))
        front = np.array([c.reference == "front_axle" for c in self.configs])
        self.at_front = bicycle & front
        self.limit = np.minimum(
            self.max_steer,
            np.arctan(self.wheelbase * np.array([v.max_curvature_1pm for v in self.vehicles])),
        )
        self.front = TrackerBatch(self.table, self.path.copy())

    def steer(self, rows: IntArray, state: StateBatch, projection: Projections) -> Steering:
        """δ = ψ − atan(k·e/(k_soft + |v|)) + yaw-rate damping, as κ = tan(δ)/L."""
        path = self.path[rows]
        wheelbase = self.wheelbase[rows]
        front = projection
        at_front = self.at_front[rows]
        k = np.flatnonzero(at_front)
        if k.size:
            c, s = np.cos(state.yaw_rad[k]), np.sin(state.yaw_rad[k])
            fx = state.x_m[k] + c * wheelbase[k] - s * 0.0
            fy = state.y_m[k] + s * wheelbase[k] + c * 0.0
            front = projection.take(np.arange(rows.size))
            front.put(k, self.front.update(rows[k], fx, fy))
        speed = np.abs(state.speed_mps)
        heading_error = wrap(self.table.heading_at(path, front.s_m, front.segment) - state.yaw_rad)
        steer = heading_error - np.arctan2(
            self.gain[rows] * front.lateral_m, self.softening[rows] + speed
        )
        curvature = self.table.curvature_at(path, front.s_m, front.segment)
        steer = np.where(at_front, steer, steer + np.arctan(wheelbase * curvature))
        damping = self.yaw_rate_gain[rows]
        steer = np.where(
            damping > 0.0, steer + damping * (speed * curvature - state.yaw_rate_radps), steer
        )
        limit = self.limit[rows]
        steer = np.maximum(-limit, np.minimum(limit, steer))
        return Steering(np.tan(steer) / wheelbase, front.x_m, front.y_m, np.full(rows.size, np.nan))
