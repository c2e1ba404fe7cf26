"""Plugin `regulated_pure_pursuit`: pure pursuit whose speed is regulated by curvature and goal."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import ClassVar, Literal

from pydantic import Field, model_validator

from localmotion import hookimpl
from localmotion.control import PursuitConfig, PursuitController, VehicleSpec, VehicleState
from localmotion.control.pursuit import Steering, pursuit_curvature
from localmotion.geometry import Path, Projection
from localmotion_plugins.batched import RegulatedPursuitBatch


class RegulatedPurePursuit(PursuitController):
    """Pure pursuit that slows down in tight bends and near the goal, in the manner of Nav2's RPP.

    Law: the lookahead is speed-scaled, L_d = clip(L_min + k_v·|v|, L_min, L_max), and the
    curvature is κ = 2·y_r/(x_r² + y_r²) at s_c + L_d, as in `pure_pursuit`. The speed v₀ (cruise
    capped to stop at the path's end or a cusp) is regulated:

    - curvature: with R = 1/|κ_r| < R_min, v_κ = max(v₀·R/R_min, v_κ,min); κ_r is the pursuit
      curvature, or with `curvature_lookahead_m` set, that towards the point at a fixed distance
      s_c + L_κ (independent of the speed-scaled carrot);
    - approach: with d the arclength left to the goal (or cusp) below d_a,
      v_a = max(v₀·d/d_a, v_a,min);
    - v = min(v₀, v_κ, v_a), then rate-limited against the measured speed:
      |v| − a_dec·Δt ≤ v ≤ |v| + a_acc·Δt (Δt: time since the previous tick; 0 on the first
      tick after reset, which therefore holds the current speed).

    Rotate to heading (differential drive only, `VehicleSpec.kind == "unicycle"`): when the
    carrot's bearing |atan2(y_r, x_r)| exceeds `rotate_to_heading_min_angle_rad`, it turns on the
    spot towards it at ω_rot. A `Command` carries speed and curvature, so "on the spot" is a
    crawl at `rotate_speed_mps` with κ = ω_rot/max(|v|, v_crawl) (within the vehicle's κ
    limit), so the yaw rate stays ω_rot while the robot brakes down to the crawl.

    Parameters: `min_radius_m` R_min [m], `min_regulated_speed_mps` v_κ,min [m/s],
    `approach_distance_m` d_a [m], `min_approach_speed_mps` v_a,min [m/s],
    `max_accel_mps2` / `max_decel_mps2` [m/s²], `curvature_lookahead_m` L_κ [m] (None: use the
    carrot), `rotate_to_heading`, `rotate_to_heading_min_angle_rad` [rad],
    `rotate_yaw_rate_radps` ω_rot [rad/s], `rotate_speed_mps` [m/s]; plus those of
    `pure_pursuit`. Use it where speed must come down in tight corners (blind corners, service
    robots) and for a smooth, bounded approach to the goal; it tracks tight bends more closely
    than plain pure pursuit at the same top speed because it slows, and its lookahead shrinks.
    Regulating on the carrot gives a smooth speed profile; a short L_κ reacts to the heading as
    much as to the path (on the hairpin at 3 m/s, L_κ = 1 m made the speed surge mid-bend).
    Diagnostics: `curvature_speed_mps`, `approach_speed_mps`, `rotating` (1 while turning).
    """

    class Config(PursuitConfig):
        """Configuration of `regulated_pure_pursuit` (Nav2 names in the descriptions)."""

        type: Literal["regulated_pure_pursuit"] = "regulated_pure_pursuit"
        curvature_regulation: bool = Field(
            True, description="Slow down on high curvature (use_regulated_linear_velocity_scaling)."
        )
        min_radius_m: float = Field(
            0.9,
            gt=0,
            description="R_min: below this turning radius the speed scales with R/R_min "
            "(regulated_linear_scaling_min_radius) [m].",
        )
        min_regulated_speed_mps: float = Field(
            0.25,
            gt=0,
            description="Floor of the curvature regulation (regulated_linear_scaling_min_speed) "
            "[m/s].",
        )
        approach_distance_m: float = Field(
            1.0,
            ge=0,
            description="d_a: within this arclength of the goal the speed scales with d/d_a "
            "(approach_velocity_scaling_dist); 0 disables [m].",
        )
        min_approach_speed_mps: float = Field(
            0.05,
            gt=0,
            description="Floor of the approach regulation (min_approach_linear_velocity) [m/s].",
        )
        max_accel_mps2: float = Field(
            2.5,
            gt=0,
            allow_inf_nan=True,
            description="Limit on speeding up; inf for none (max_linear_accel) [m/s²].",
        )
        max_decel_mps2: float = Field(
            2.5,
            gt=0,
            allow_inf_nan=True,
            description="Limit on slowing down (positive); inf for none (max_linear_decel) [m/s²].",
        )
        curvature_lookahead_m: float | None = Field(
            None,
            gt=0,
            description="L_κ: regulate on the curvature towards the point this far ahead instead "
            "of the carrot (use_fixed_curvature_lookahead, curvature_lookahead_dist) [m].",
        )
        rotate_to_heading: bool = Field(
            True,
            description="Turn on the spot towards the carrot when its bearing is large; "
            "differential drive (unicycle) only (use_rotate_to_heading).",
        )
        rotate_to_heading_min_angle_rad: float = Field(
            0.785,
            gt=0,
            le=math.pi,
            description="Bearing of the carrot above which the robot turns on the spot "
            "(rotate_to_heading_min_angle) [rad].",
        )
        rotate_yaw_rate_radps: float = Field(
            1.8,
            gt=0,
            description="Yaw rate ω_rot of the turn on the spot (rotate_to_heading_angular_vel) "
            "[rad/s].",
        )
        rotate_speed_mps: float = Field(
            0.05,
            gt=0,
            description="Crawl speed standing in for zero while turning on the spot [m/s].",
        )

        @model_validator(mode="after")
        def _floors_below_cruise(self) -> RegulatedPurePursuit.Config:
            for name in ("min_regulated_speed_mps", "min_approach_speed_mps", "rotate_speed_mps"):
                if getattr(self, name) > self.target_speed_mps:
                    raise ValueError(
                        f"{name} ({getattr(self, name)}) must be <= target_speed_mps "
                        f"({self.target_speed_mps})"
                    )
            return self

    config: Config
    batched_law: ClassVar[type[RegulatedPursuitBatch]] = RegulatedPursuitBatch

    def reset(self, path: Path, vehicle: VehicleSpec) -> None:
        """Track `path` from scratch."""
        super().reset(path, vehicle)
        self._last_time_s: float | None = None
        self._rotating = False

    def steer(
        self, state: VehicleState, projection: Projection, extra: dict[str, float]
    ) -> Steering:
        """Pursue the carrot, or turn on the spot towards it (unicycle, large bearing)."""
        steering = super().steer(state, projection, extra)
        c = self.config
        self._rotating = False
        if c.rotate_to_heading and self.vehicle is not None and self.vehicle.kind == "unicycle":
            x_r, y_r = self.travel_pose(state.pose).to_body(
                steering.target_x_m, steering.target_y_m
            )
            bearing = math.atan2(y_r, x_r)
            self._rotating = abs(bearing) > c.rotate_to_heading_min_angle_rad
            if self._rotating:
                # κ = ω_rot/v at the crawl, or at the speed still being braked away.
                crawl_mps = max(abs(state.speed_mps), c.rotate_speed_mps)
                kappa = min(c.rotate_yaw_rate_radps / crawl_mps, self.vehicle.max_curvature_1pm)
                steering = Steering(
                    math.copysign(kappa, bearing),
                    steering.target_x_m,
                    steering.target_y_m,
                    steering.lookahead_m,
                )
        extra["rotating"] = float(self._rotating)
        return steering

    def regulate_speed(
        self,
        state: VehicleState,
        projection: Projection,
        steering: Steering,
        speed_mps: float,
        extra: dict[str, float],
    ) -> float:
        """v = min(v₀, curvature term, approach term), rate-limited; the crawl when rotating."""
        c = self.config
        curvature_speed = approach_speed = speed_mps
        if c.curvature_regulation:
            radius_m = 1.0 / max(abs(self._regulation_curvature(state, projection, steering)), 1e-9)
            if radius_m < c.min_radius_m:
                curvature_speed = max(
                    speed_mps * radius_m / c.min_radius_m, c.min_regulated_speed_mps
                )
        remaining_m = self.path.length_m - projection.s_m
        if remaining_m < c.approach_distance_m:
            approach_speed = max(
                speed_mps * remaining_m / c.approach_distance_m, c.min_approach_speed_mps
            )
        extra["curvature_speed_mps"] = curvature_speed
        extra["approach_speed_mps"] = approach_speed
        speed = (
            c.rotate_speed_mps
            if self._rotating
            else min(speed_mps, curvature_speed, approach_speed)
        )
        # The first tick after reset has no period to scale the limits by: it holds the speed.
        dt_s = 0.0 if self._last_time_s is None else max(state.time_s - self._last_time_s, 0.0)
        current = abs(state.speed_mps)
        speed = min(
            max(speed, current - c.max_decel_mps2 * dt_s), current + c.max_accel_mps2 * dt_s
        )
        self._last_time_s = state.time_s
        return max(speed, 0.0)

    def _regulation_curvature(
        self, state: VehicleState, projection: Projection, steering: Steering
    ) -> float:
        """κ_r: the carrot's curvature, or that towards the point L_κ ahead [1/m]."""
        lookahead_m = self.config.curvature_lookahead_m
        if lookahead_m is None or self._rotating:
            return steering.curvature_1pm
        x_m, y_m = self.path.point_at(projection.s_m + lookahead_m, projection.segment)
        return pursuit_curvature(self.travel_pose(state.pose), x_m, y_m)


@hookimpl
def localmotion_register_controllers(register: Callable[[type], None]) -> None:
    """Register `regulated_pure_pursuit`."""
    register(RegulatedPurePursuit)
