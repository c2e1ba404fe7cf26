"""Plugin `pure_pursuit_circle`: pure pursuit with a circle-intersection lookahead point."""

from __future__ import annotations

from collections.abc import Callable
from typing import ClassVar, Literal

from localmotion import hookimpl
from localmotion.control import (
    CompiledLaw,
    PursuitConfig,
    PursuitController,
    VehicleState,
)
from localmotion.geometry import Projection
from localmotion.geometry.arrays import circle_exit, point_ahead
from localmotion_plugins import pure_pursuit
from localmotion_plugins.pure_pursuit import lookahead_of, pursue, pursuit_parameters


def steer_circle(path, lp, state, proj, dt_s, memory, notes) -> tuple[float, float, float, float]:
    """The compiled law's steering: the circle's exit, else the point ahead."""
    seg, s_vertex, _vertex, geo = path
    x, y, _yaw, v, _steer_rad, _yaw_rate, c, s, _direction = state
    lookahead = lookahead_of(lp, v)
    found, tx, ty = circle_exit(seg, s_vertex, geo, x, y, lookahead, proj)
    notes[0] = 0.0 if found else 1.0
    if not found:
        tx, ty = point_ahead(seg, s_vertex, geo, proj[2] + lookahead, int(proj[3]))
    max_curvature, tolerance = lp[pure_pursuit.MAX_CURVATURE], lp[pure_pursuit.TOLERANCE]
    return pursue(geo, x, y, c, s, (tx, ty), max_curvature, tolerance, memory), tx, ty, lookahead


class PurePursuitCircle(PursuitController):
    """Pure pursuit aiming where a circle of radius L_d around the vehicle leaves the path.

    Law: intersect the circle with the segments from the progress segment on, take the first
    segment that meets it and, on a segment cut twice, the point further along it; then
    κ = 2·y_r / (x_r² + y_r²). Fallback when no segment ahead meets the circle (the vehicle is
    further than L_d from the path, or the path ends inside the circle): the arclength point
    s_c + L_d, flagged as `circle_fallback` = 1 in the diagnostics. The original "pursuit"
    geometry; good on sparse waypoint paths.
    """

    class Config(PursuitConfig):
        """Configuration of `pure_pursuit_circle`."""

        type: Literal["pure_pursuit_circle"] = "pure_pursuit_circle"

    compiled_law: ClassVar[CompiledLaw] = CompiledLaw(
        pure_pursuit.LAYOUT, pursuit_parameters, steer_circle, notes=("circle_fallback",)
    )

    def lookahead_point(
        self,
        state: VehicleState,
        projection: Projection,
        lookahead_m: float,
        extra: dict[str, float],
    ) -> tuple[float, float]:
        """The circle's exit from the path ahead, or the arclength point as fallback."""
        pose = state.pose
        hit = self.path.circle_exit(pose.x_m, pose.y_m, lookahead_m, projection)
        extra["circle_fallback"] = float(hit is None)
        if hit is None:
            return self.point_ahead(projection, lookahead_m)
        return hit.x_m, hit.y_m


@hookimpl
def localmotion_register_controllers(register: Callable[[type], None]) -> None:
    """Register `pure_pursuit_circle`."""
    register(PurePursuitCircle)
