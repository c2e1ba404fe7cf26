"""The longitudinal law in traffic: IDM+ as pure functions, the same for every backend.

IDM+ (Schakel et al. 2010) takes the tighter of the free-road and the interaction terms,
a = a_max·min(1 − (v/v0)^δ, 1 − (s*/s)²) with s* = s0 + max(0, v·T + v·Δv / (2√(a_max·b))),
so it reaches v0 instead of creeping towards it and follows at the gap s* in steady state.
Here v0 is the allowed speed (the limits ahead, braked for at b), never the controller's own
speed: the law gives a speed that *bounds* the controller's command, so a controller that
ramps its speed up (regulated pure pursuit) is not slowed further by the law.

Something ahead that comes towards the vehicle (a negative speed along the path: a leader
backing up) is kept farther off by the distance it covers in one time gap, |v_lead|·T, added to
s*; and the bound may then turn negative, down to that obstacle's speed, so a vehicle that can
reverse backs away from it rather than waiting to be hit (one that cannot is held at
standstill by its own speed limits). Backing, the vehicle behind is what it follows: the same
law, with speeds and gaps taken rearwards (`reverse_limit`), so it backs only as far and as fast
as the gap behind allows and not at all towards a vehicle closing in from behind.

Everything here works on plain numbers; `localmotion.interfaces.traffic` maps a backend's
surroundings onto them. The functions read a driver's parameters by name, from a
`DriverConfig` or its `DriverLaw` (plain floats), and obstacles by index (a list of pairs, or
an array of rows), so the compiled loop (`localmotion.run.kernel`) compiles them as they are.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from typing import NamedTuple

from pydantic import BaseModel, ConfigDict, Field

MIN_GAP_CLAMP_M = 1e-3  # gaps below this count as this (the law then brakes fully) [m]


class DriverConfig(BaseModel):
    """Parameters of the longitudinal law (IDM+) that bounds every controller's speed."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    time_headway_s: float = Field(1.5, gt=0, description="IDM desired time gap T [s].")
    min_gap_m: float = Field(2.5, ge=0, description="IDM standstill gap s0 [m].")
    comfort_decel_mps2: float = Field(
        2.5, gt=0, description="IDM comfortable braking b, also used ahead of lower limits [m/s²]."
    )
    accel_exponent: float = Field(4.0, gt=0, description="IDM free-road exponent δ.")
    stop_line_margin_m: float = Field(
        1.0, ge=0, description="Distance kept before a stop line (light, yield line) [m]."
    )

    @property
    def law(self) -> DriverLaw:
        """The parameters as plain floats, for compiled code."""
        return DriverLaw(*(getattr(self, name) for name in DriverLaw._fields))


class DriverLaw(NamedTuple):
    """`DriverConfig`'s parameters as plain floats (what compiled code passes as `driver`)."""

    time_headway_s: float  # [s]
    min_gap_m: float  # [m]
    comfort_decel_mps2: float  # [m/s²]
    accel_exponent: float  # [1]
    stop_line_margin_m: float  # [m]


def free_accel(
    driver: DriverConfig, max_accel_mps2: float, speed_mps: float, v0_mps: float
) -> float:
    """IDM's free-road acceleration towards `v0_mps` [m/s²] (a_max when v0 is infinite)."""
    if not math.isfinite(v0_mps):
        return max_accel_mps2
    v = max(speed_mps, 0.0)
    return max_accel_mps2 * (1.0 - (v / max(v0_mps, 1e-3)) ** driver.accel_exponent)


def follow_accel(
    driver: DriverConfig,
    max_accel_mps2: float,
    speed_mps: float,
    gap_m: float,
    lead_speed_mps: float,
) -> float:
    """IDM's interaction term behind something `gap_m` ahead moving at `lead_speed_mps` [m/s²]
    (negative: coming towards the vehicle, which then keeps the distance that covers in one
    time gap in addition)."""
    v = max(speed_mps, 0.0)
    brake = 2.0 * math.sqrt(max_accel_mps2 * driver.comfort_decel_mps2)
    approach_m = max(0.0, -lead_speed_mps) * driver.time_headway_s
    desired_gap = (
        driver.min_gap_m
        + approach_m
        + max(0.0, v * driver.time_headway_s + v * (v - lead_speed_mps) / brake)
    )
    gap = max(gap_m, MIN_GAP_CLAMP_M)
    return max_accel_mps2 * (1.0 - (desired_gap / gap) ** 2)


def idm_accel(
    driver: DriverConfig,
    max_accel_mps2: float,
    speed_mps: float,
    v0_mps: float,
    obstacles: Sequence[Sequence[float]] = (),
) -> float:
    """IDM+ acceleration [m/s²] towards `v0_mps` behind every (gap [m], speed [m/s]) obstacle."""
    accel = free_accel(driver, max_accel_mps2, speed_mps, v0_mps)
    for k in range(len(obstacles)):
        gap_m, lead_mps = obstacles[k][0], obstacles[k][1]
        accel = min(accel, follow_accel(driver, max_accel_mps2, speed_mps, gap_m, lead_mps))
    return accel


def allowed_speed(limits: Iterable[tuple[float, float]], decel_mps2: float) -> float:
    """Highest speed from which every (distance ahead [m], limit [m/s]) can be met braking at
    `decel_mps2` [m/s]; inf without limits. A distance ≤ 0 is the limit here."""
    allowed = math.inf
    for distance_m, limit_mps in limits:
        if distance_m <= 0.0:
            allowed = min(allowed, limit_mps)
        else:
            allowed = min(allowed, math.sqrt(limit_mps * limit_mps + 2.0 * decel_mps2 * distance_m))
    return allowed


def braking_needed(distance_m: float, speed_mps: float) -> float:
    """Constant deceleration that stops from `speed_mps` within `distance_m` [m/s²]."""
    v = max(speed_mps, 0.0)
    return v * v / (2.0 * max(distance_m, MIN_GAP_CLAMP_M))


def room_to_stop(
    driver: DriverConfig, distance_m: float, speed_mps: float, decel_mps2: float
) -> bool:
    """Whether braking at `decel_mps2` stops from `speed_mps` `stop_line_margin_m` before a
    line `distance_m` ahead."""
    return braking_needed(distance_m - driver.stop_line_margin_m, speed_mps) <= decel_mps2


def line_gap(driver: DriverConfig, distance_m: float) -> float:
    """The IDM gap that makes the vehicle stop `stop_line_margin_m` before a line `distance_m`
    ahead (IDM itself keeps s0 to whatever it stops behind) [m]."""
    return max(distance_m - driver.stop_line_margin_m + driver.min_gap_m, 0.0)


def backing_speed(
    driver: DriverConfig,
    max_accel_mps2: float,
    speed_mps: float,
    obstacles: Sequence[Sequence[float]],
) -> float:
    """The speed ≤ 0 [m/s] of the fastest (gap [m], speed [m/s]) obstacle that comes towards
    the vehicle closer than the gap the vehicle wants to it; 0 when there is none. Only such an
    obstacle is a reason to back away: a far one, or a stop point, is not."""
    backing_mps = 0.0
    for k in range(len(obstacles)):
        gap_m, lead_mps = obstacles[k][0], obstacles[k][1]
        if lead_mps < 0.0 and (
            follow_accel(driver, max_accel_mps2, speed_mps, gap_m, lead_mps) < 0.0
        ):
            backing_mps = min(backing_mps, lead_mps)
    return backing_mps


def reverse_limit(
    driver: DriverConfig, max_accel_mps2: float, gap_m: float, follower_mps: float
) -> float:
    """The fastest backing [m/s, ≥ 0] the vehicle behind allows: the speed at which the gap
    behind is the one IDM wants, s0 + v_f⁺·T + u·T + u·(u + v_f) / (2√(a·b)) = gap, for the
    gap from the back to its front `gap_m` and its speed along the path `follower_mps`
    (positive when it comes towards the back); inf when nothing is behind (a NaN gap)."""
    if math.isnan(gap_m):
        return math.inf
    room_m = gap_m - driver.min_gap_m - max(0.0, follower_mps) * driver.time_headway_s
    if room_m <= 0.0:
        return 0.0
    brake = 2.0 * math.sqrt(max_accel_mps2 * driver.comfort_decel_mps2)
    linear = driver.time_headway_s + follower_mps / brake  # u²/B + linear·u − room = 0
    return 0.5 * brake * (math.sqrt(linear * linear + 4.0 * room_m / brake) - linear)


def bounded_speed(
    driver: DriverConfig,
    max_accel_mps2: float,
    speed_mps: float,
    v0_mps: float,
    obstacles: Sequence[Sequence[float]],
    dt_s: float,
    behind: Sequence[float] = (math.nan, math.nan),
) -> float:
    """The speed [m/s] the law allows after one period `dt_s`: v + a·dt, never below 0 nor
    below `backing_speed` (negative: back away), backing no faster than `reverse_limit`
    allows for the vehicle `behind` (its gap and speed, see there; NaN: nothing known)."""
    accel = idm_accel(driver, max_accel_mps2, speed_mps, v0_mps, obstacles)
    backing_mps = backing_speed(driver, max_accel_mps2, speed_mps, obstacles)
    if backing_mps < 0.0:  # from the speed it has, which may be backing already
        bound = max(backing_mps, speed_mps + accel * dt_s)
        return max(bound, -reverse_limit(driver, max_accel_mps2, behind[0], behind[1]))
    return max(0.0, max(speed_mps, 0.0) + accel * dt_s)


def time_to_cover(
    distance_m: float, speed_mps: float, accel_mps2: float, max_speed_mps: float
) -> float:
    """Time to drive `distance_m` from `speed_mps`, accelerating at `accel_mps2` up to
    `max_speed_mps` [s] (inf when standing with no way to accelerate)."""
    if distance_m <= 0.0:
        return 0.0
    v, top = max(speed_mps, 0.0), max(max_speed_mps, speed_mps, 1e-3)
    if accel_mps2 <= 0.0 or v >= top:
        return distance_m / v if v > 0.0 else math.inf
    ramp_m = (top * top - v * v) / (2.0 * accel_mps2)
    if distance_m <= ramp_m:
        return (math.sqrt(v * v + 2.0 * accel_mps2 * distance_m) - v) / accel_mps2
    return (top - v) / accel_mps2 + (distance_m - ramp_m) / top
