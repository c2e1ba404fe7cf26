"""Planar poses (REP-103: body x forward, y left, yaw counter-clockwise from world x)."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from localmotion.errors import ConfigError

TWO_PI = 2.0 * math.pi


class PoseError(ConfigError):
    """A pose or point with a coordinate that is NaN or infinite."""


def require_finite(what: str, **values: float) -> None:
    """Raise `PoseError` naming `what` and the first of `values` that is NaN or infinite."""
    for name, value in values.items():
        if not math.isfinite(value):
            raise PoseError(f"{what}: {name}={value} is not finite; it must be a finite number")


def wrap_angle(angle_rad: float) -> float:
    """Map an angle to [-pi, pi)."""
    return (angle_rad + math.pi) % TWO_PI - math.pi


def arc_curvature(x_r: float, y_r: float, max_curvature_1pm: float) -> float:
    """Curvature [1/m] of the lesson's pursuit towards the body-frame point (x_r, y_r) [m]:
    κ = 2·y_r / (x_r² + y_r²) ahead (x_r > 0); abeam or behind, the tightest turn towards the
    point's side (±κ_max, or ±2/ℓ when unlimited; straight behind turns left); 0 at the
    vehicle (see `localmotion.control.pursuit_curvature`)."""
    dist_sq = x_r * x_r + y_r * y_r
    if dist_sq <= 1e-18:
        return 0.0
    if x_r > 0.0:
        return 2.0 * y_r / dist_sq
    distance_m = math.sqrt(dist_sq)
    turn = max_curvature_1pm if math.isfinite(max_curvature_1pm) else 2.0 / distance_m
    return -turn if y_r < -1e-9 * distance_m else turn


def slot_setters(cls: type, *names: str) -> tuple[Callable[[Any, Any], None], ...]:
    """The slots' own setters of a frozen slotted dataclass, for an `__init__` of its own: a
    frozen dataclass's generated one sets each field through `object.__setattr__`, which
    costs about as much again as the values' checks (these run every tick)."""
    return tuple(getattr(cls, name).__set__ for name in names)


@dataclass(frozen=True, slots=True, init=False)
class Pose2D:
    """Position [m] and yaw [rad] of a vehicle in the world frame.

    Raises `PoseError` when a value is NaN or infinite.
    """

    x_m: float
    y_m: float
    yaw_rad: float

    def __init__(self, x_m: float, y_m: float, yaw_rad: float) -> None:
        if not (math.isfinite(x_m) and math.isfinite(y_m) and math.isfinite(yaw_rad)):
            require_finite("Pose2D", x_m=x_m, y_m=y_m, yaw_rad=yaw_rad)
        _SET_X(self, x_m)
        _SET_Y(self, y_m)
        _SET_YAW(self, yaw_rad)

    def to_body(self, x_m: float, y_m: float) -> tuple[float, float]:
        """World point -> body frame (x forward, y left) [m]."""
        dx = x_m - self.x_m
        dy = y_m - self.y_m
        c = math.cos(self.yaw_rad)
        s = math.sin(self.yaw_rad)
        return c * dx + s * dy, -s * dx + c * dy

    def to_world(self, x_body_m: float, y_body_m: float) -> tuple[float, float]:
        """Body-frame point -> world frame [m]."""
        c = math.cos(self.yaw_rad)
        s = math.sin(self.yaw_rad)
        return self.x_m + c * x_body_m - s * y_body_m, self.y_m + s * x_body_m + c * y_body_m


_SET_X, _SET_Y, _SET_YAW = slot_setters(Pose2D, "x_m", "y_m", "yaw_rad")
