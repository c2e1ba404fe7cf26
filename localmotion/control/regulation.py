"""Speed heuristics of the path followers as pure functions (in the manner of Nav2's
`regulation_functions`): each maps plain numbers to a speed [m/s], so a batched engine can
reproduce them exactly and a controller composes them without hidden state.
"""

from __future__ import annotations

import math


def stopping_speed(distance_m: float, decel_mps2: float) -> float:
    """Fastest speed that can still stop within `distance_m` at `decel_mps2`: √(2·a·d) [m/s]."""
    return math.sqrt(2.0 * decel_mps2 * max(distance_m, 0.0))


def curvature_constraint(
    speed_mps: float, curvature_1pm: float, min_radius_m: float, min_speed_mps: float
) -> float:
    """Slow down in tight turns: with R = 1/|κ| < R_min, v·R/R_min, but not below
    `min_speed_mps` (nor above `speed_mps`) [m/s]."""
    radius_m = 1.0 / max(abs(curvature_1pm), 1e-9)
    return _scaled(speed_mps, min(radius_m / min_radius_m, 1.0), min_speed_mps)


def approach_constraint(
    speed_mps: float,
    goal_distance_m: float,
    remaining_m: float,
    approach_distance_m: float,
    min_speed_mps: float,
) -> float:
    """Slow down approaching the goal: once less than d_a of path is left (`remaining_m`),
    v·d/d_a with d the straight-line distance to the goal, but not below `min_speed_mps`
    (nor above `speed_mps`) [m/s]. Scaling on d rather than on the path left keeps it smooth
    however dense the path, and lets a vehicle past the end drive back at speed. A d_a of 0
    disables it."""
    if remaining_m >= approach_distance_m or approach_distance_m <= 0.0:
        return speed_mps
    return _scaled(speed_mps, goal_distance_m / approach_distance_m, min_speed_mps)


def _scaled(speed_mps: float, factor: float, min_speed_mps: float) -> float:
    """speed·factor, not below `min_speed_mps` nor above `speed_mps` [m/s]."""
    return min(speed_mps, max(speed_mps * factor, min_speed_mps))


def rate_limited(
    speed_mps: float,
    current_mps: float,
    max_accel_mps2: float,
    max_decel_mps2: float,
    dt_s: float,
) -> float:
    """`speed_mps` moved no further from the current speed magnitude than the limits allow in
    `dt_s`: |v| − a_dec·Δt ≤ v ≤ |v| + a_acc·Δt, and never negative [m/s]."""
    current = abs(current_mps)
    limited = min(max(speed_mps, current - max_decel_mps2 * dt_s), current + max_accel_mps2 * dt_s)
    return max(limited, 0.0)


def rotation_curvature(
    yaw_rate_radps: float, speed_mps: float, crawl_mps: float, max_curvature_1pm: float
) -> float:
    """Curvature [1/m] that turns at `yaw_rate_radps` while crawling: κ = ω/max(|v|, v_crawl),
    within the vehicle's limit (the yaw rate holds while the vehicle brakes to the crawl)."""
    return min(yaw_rate_radps / max(abs(speed_mps), crawl_mps), max_curvature_1pm)
