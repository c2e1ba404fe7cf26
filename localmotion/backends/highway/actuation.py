"""From a controller's command to highway-env's vehicle inputs (steering angle, acceleration).

highway-env's kinematic vehicle is a bicycle about its centre of gravity with lf = lr = L/2:
the centre moves at the slip angle β = atan(tan(δ)/2) off the body heading and turns at
dψ/dt = v·sin(β)/(L/2), so its path has curvature κ = 2·sin(β)/L. Inverting,
δ = atan(2·tan(asin(κ·L/2))). The rear axle (L/2 behind the centre) does not slip: it moves
along the heading on a path of curvature tan(δ)/L, the classic δ = atan(L·κ). Either point can
be the one whose path a command's curvature describes (`ReferencePoint`).
"""

from __future__ import annotations

import math
from typing import Literal

ReferencePoint = Literal["centre", "rear_axle"]


def slip_angle_rad(steer_rad: float) -> float:
    """β = atan(tan(δ)/2): direction of the centre's velocity relative to the body [rad]."""
    return math.atan(0.5 * math.tan(steer_rad))


def steering_for_curvature(curvature_1pm: float, length_m: float, max_steer_rad: float) -> float:
    """Front-wheel angle δ = atan(2·tan(asin(κ·L/2))) driving the centre along curvature κ,
    saturated to |δ| ≤ max_steer_rad [rad]."""
    sin_beta = max(-1.0, min(1.0, 0.5 * curvature_1pm * length_m))
    steer = math.atan(2.0 * math.tan(math.asin(sin_beta)))
    return max(-max_steer_rad, min(max_steer_rad, steer))


def steering_for(
    curvature_1pm: float, length_m: float, max_steer_rad: float, reference: ReferencePoint
) -> float:
    """Front-wheel angle [rad] driving the `reference` point along curvature κ, saturated:
    the centre's δ = atan(2·tan(asin(κ·L/2))) or the rear axle's δ = atan(L·κ)."""
    if reference == "centre":
        return steering_for_curvature(curvature_1pm, length_m, max_steer_rad)
    steer = math.atan(length_m * curvature_1pm)
    return max(-max_steer_rad, min(max_steer_rad, steer))


def max_curvature_1pm(length_m: float, max_steer_rad: float, reference: ReferencePoint) -> float:
    """Largest curvature of the reference point's path that the steering limit allows [1/m]:
    2·sin(β(δmax))/L for the centre, tan(δmax)/L for the rear axle."""
    if reference == "centre":
        return 2.0 * math.sin(slip_angle_rad(max_steer_rad)) / length_m
    return math.tan(max_steer_rad) / length_m


def reference_xy(
    x_m: float, y_m: float, heading_rad: float, length_m: float, reference: ReferencePoint
) -> tuple[float, float]:
    """The reference point [m] of a vehicle whose centre is at (x, y)."""
    if reference == "centre":
        return x_m, y_m
    back_m = 0.5 * length_m
    return x_m - back_m * math.cos(heading_rad), y_m - back_m * math.sin(heading_rad)


def acceleration_for_speed(
    target_mps: float,
    speed_mps: float,
    dt_s: float,
    *,
    max_speed_mps: float,
    max_accel_mps2: float,
    max_decel_mps2: float,
    max_reverse_speed_mps: float = 0.0,
) -> float:
    """Acceleration [m/s²] that reaches `target_mps` in one tick of `dt_s` within the limits.

    The target is clamped to [-max_reverse_speed_mps, max_speed_mps], so braking to a target
    of 0 ends at standstill and the vehicle reverses only when told to (highway-env's own
    MIN_SPEED is negative: braking past standstill would reverse).
    """
    target = max(-max_reverse_speed_mps, min(max_speed_mps, target_mps))
    accel = (target - speed_mps) / dt_s
    return max(-max_decel_mps2, min(max_accel_mps2, accel))
