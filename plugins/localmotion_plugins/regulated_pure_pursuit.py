"""Plugin `regulated_pure_pursuit`: pure pursuit whose speed is regulated by curvature and goal."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import ClassVar, Literal

from pydantic import Field, model_validator

from localmotion import hookimpl
from localmotion.control import (
    CompiledLaw,
    PursuitConfig,
    PursuitController,
    VehicleSpec,
    VehicleState,
)
from localmotion.control.pursuit import Steering, holds_aim, pursuit_curvature
from localmotion.control.regulation import (
    approach_constraint,
    curvature_constraint,
    rate_limited,
    rotation_curvature,
)
from localmotion.geometry import Projection
from localmotion.geometry.arrays import hypot, point_ahead
from localmotion.geometry.arrays import pursuit_curvature as aim_curvature
from localmotion_plugins import pure_pursuit
from localmotion_plugins.pure_pursuit import pursuit_parameters, steer_pursuit

LAYOUT = (
    *pure_pursuit.LAYOUT,
    "target_speed_mps",
    "regulation",  # 1.0 where it regulates on the curvature
    "min_radius_m",
    "min_regulated_speed_mps",
    "approach_distance_m",
    "min_approach_speed_mps",
    "regulated_accel_mps2",
    "regulated_decel_mps2",
    "curvature_lookahead_m",  # NaN: on the carrot's curvature
    "rotates",  # 1.0: it turns on the spot (a unicycle with rotate_to_heading)
    "rotate_min_angle_rad",
    "rotate_yaw_rate_radps",
    "rotate_speed_mps",
)
(
    TARGET_SPEED,
    REGULATION,
    MIN_RADIUS,
    MIN_REGULATED,
    APPROACH,
    MIN_APPROACH,
    ACCEL,
    DECEL,
    CURVATURE_LOOKAHEAD,
    ROTATES,
    ROTATE_ANGLE,
    ROTATE_YAW_RATE,
    ROTATE_SPEED,
) = range(len(pure_pursuit.LAYOUT), len(LAYOUT))
INLINE = frozenset({"steer_regulated"})  # for the compiled loop


def _parameters(config: RegulatedPurePursuit.Config, vehicle: VehicleSpec) -> dict[str, float]:
    """The compiled law's schedule, its constraints, the turn on the spot."""
    fixed = config.curvature_lookahead_m
    return {
        **pursuit_parameters(config, vehicle),
        "target_speed_mps": config.target_speed_mps,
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


def steer_regulated(
    path, lp, state, proj, dt_s, memory, notes
) -> tuple[float, float, float, float]:
    """The compiled law's steering: the pursuit, or the turn on the spot towards its aim."""
    geo = path[3]
    x, y, _yaw, v, _steer_rad, _yaw_rate, c, s, _direction = state
    curvature, tx, ty, lookahead = steer_pursuit(path, lp, state, proj, dt_s, memory, notes)
    rotating = False
    if lp[ROTATES] > 0.0:
        dx, dy = tx - x, ty - y
        bearing = math.atan2(-s * dx + c * dy, c * dx + s * dy)
        held = holds_aim(x, y, (tx, ty), (geo[1], geo[2]), lp[pure_pursuit.TOLERANCE])
        if abs(bearing) > lp[ROTATE_ANGLE] and not held:
            crawl = rotation_curvature(
                lp[ROTATE_YAW_RATE], v, lp[ROTATE_SPEED], lp[pure_pursuit.MAX_CURVATURE]
            )
            curvature, rotating = math.copysign(crawl, bearing), True
    notes[0] = 1.0 if rotating else 0.0
    return curvature, tx, ty, lookahead


def regulate_regulated(
    path, lp, state, proj, curvature, steered, speed, dt_s, memory, notes
) -> float:
    """The compiled law's speed (`RegulatedPurePursuit.regulate_speed`): the curvature and
    approach constraints, the crawl while rotating, the rate limits; its notes."""
    seg, s_vertex, _vertex, geo = path
    x, y, _yaw, v, _steer_rad, _yaw_rate, c, s, _direction = state
    rotating = steered and notes[0] > 0.0
    curvature_speed = lp[TARGET_SPEED]
    if lp[REGULATION] > 0.0:
        if not (math.isnan(lp[CURVATURE_LOOKAHEAD]) or rotating):
            tx, ty = point_ahead(
                seg, s_vertex, geo, proj[2] + lp[CURVATURE_LOOKAHEAD], int(proj[3])
            )
            curvature = aim_curvature(x, y, c, s, tx, ty, lp[pure_pursuit.MAX_CURVATURE])
        curvature_speed = curvature_constraint(
            curvature_speed, curvature, lp[MIN_RADIUS], lp[MIN_REGULATED]
        )
    approach_speed = approach_constraint(
        curvature_speed,
        hypot(geo[1] - x, geo[2] - y),
        geo[0] - proj[2],
        lp[APPROACH],
        lp[MIN_APPROACH],
    )
    notes[1], notes[2] = curvature_speed, approach_speed
    limited = min(speed, lp[ROTATE_SPEED]) if rotating else min(speed, approach_speed)
    return rate_limited(limited, v, lp[ACCEL], lp[DECEL], dt_s)


class RegulatedPurePursuit(PursuitController):
    """Pure pursuit that slows down in tight bends and near the goal, in the manner of Nav2's RPP.

    Law: the lookahead is speed-scaled, L_d = clip(L_min + k_v·|v|, L_min, L_max), and the
    curvature is κ = 2·y_r/(x_r² + y_r²) at s_c + L_d, as in `pure_pursuit`. The speed is
    regulated by the pure functions of `localmotion.control.regulation`, from the cruise
    speed v_c:

    - curvature: with R = 1/|κ_r| < R_min, v_κ = max(v_c·R/R_min, v_κ,min); κ_r is the pursuit
      curvature, or with `curvature_lookahead_m` set, that towards the point at a fixed distance
      s_c + L_κ (independent of the speed-scaled carrot);
    - approach: once less than d_a of path is left to the goal (or cusp), with d the
      straight-line distance to it (as Nav2), v_a = max(v_κ·d/d_a, v_a,min);
    - v = min(v₀, v_a) with v₀ the cruise speed capped to stop on the goal or cusp (the terms
      are taken as a minimum, never multiplied), then rate-limited against the measured speed:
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
    compiled_law: ClassVar[CompiledLaw] = CompiledLaw(
        LAYOUT,
        _parameters,
        steer_regulated,
        regulate_regulated,
        notes=("rotating", "curvature_speed_mps", "approach_speed_mps"),
        kept_notes=("curvature_speed_mps", "approach_speed_mps"),  # the speed is regulated
    )

    def steer(
        self, state: VehicleState, projection: Projection, dt_s: float, extra: dict[str, float]
    ) -> Steering:
        """Pursue the carrot, or turn on the spot towards it (unicycle, large bearing)."""
        steering = super().steer(state, projection, dt_s, extra)
        c = self.config
        rotating = False
        if c.rotate_to_heading and self.vehicle is not None and self.vehicle.kind == "unicycle":
            x_r, y_r = self.travel_pose(state.pose).to_body(
                steering.target_x_m, steering.target_y_m
            )
            bearing = math.atan2(y_r, x_r)
            rotating = abs(bearing) > c.rotate_to_heading_min_angle_rad and not (
                self.holds_steering(state.pose, steering.target_x_m, steering.target_y_m)
            )
            if rotating:
                kappa = rotation_curvature(
                    c.rotate_yaw_rate_radps,
                    state.speed_mps,
                    c.rotate_speed_mps,
                    self.vehicle.max_curvature_1pm,
                )
                steering = steering._replace(
                    curvature_1pm=math.copysign(kappa, bearing), rotating=True
                )
        extra["rotating"] = float(rotating)
        return steering

    def regulate_speed(
        self,
        state: VehicleState,
        projection: Projection,
        steering: Steering,
        speed_mps: float,
        dt_s: float,
        extra: dict[str, float],
    ) -> float:
        """v = min(v₀, curvature term, approach term), rate-limited; the crawl when rotating."""
        c = self.config
        curvature_speed = c.target_speed_mps
        if c.curvature_regulation:
            curvature_speed = curvature_constraint(
                curvature_speed,
                self._regulation_curvature(state, projection, steering),
                c.min_radius_m,
                c.min_regulated_speed_mps,
            )
        end_x, end_y = self.path.end_xy
        approach_speed = approach_constraint(
            curvature_speed,
            math.hypot(end_x - state.pose.x_m, end_y - state.pose.y_m),
            self.path.length_m - projection.s_m,
            c.approach_distance_m,
            c.min_approach_speed_mps,
        )
        extra["curvature_speed_mps"] = curvature_speed
        extra["approach_speed_mps"] = approach_speed
        speed = min(speed_mps, approach_speed)
        if steering.rotating:
            speed = min(speed_mps, c.rotate_speed_mps)
        # The first tick after reset has no period to scale the limits by: it holds the speed.
        return rate_limited(speed, state.speed_mps, c.max_accel_mps2, c.max_decel_mps2, dt_s)

    def _regulation_curvature(
        self, state: VehicleState, projection: Projection, steering: Steering
    ) -> float:
        """κ_r: the carrot's curvature, or that towards the point L_κ ahead [1/m]."""
        lookahead_m = self.config.curvature_lookahead_m
        if lookahead_m is None or steering.rotating:
            return steering.curvature_1pm
        x_m, y_m = self.point_ahead(projection, lookahead_m)
        return pursuit_curvature(self.travel_pose(state.pose), x_m, y_m, self.max_curvature_1pm)


@hookimpl
def localmotion_register_controllers(register: Callable[[type], None]) -> None:
    """Register `regulated_pure_pursuit`."""
    register(RegulatedPurePursuit)
