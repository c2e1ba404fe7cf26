"""Plugin `pure_pursuit`: the classic arclength-lookahead pure pursuit."""

from __future__ import annotations

from collections.abc import Callable
from typing import ClassVar, Literal

import numpy as np

from localmotion import hookimpl
from localmotion.control import CompiledLaw, PursuitConfig, PursuitController, VehicleSpec
from localmotion.control.pursuit import scheduled_lookahead_m
from localmotion.geometry.arrays import point_ahead, pursuit_curvature

# The compiled law's parameters (`lp`), which the pursuit family's laws begin with.
LAYOUT = ("lookahead_m", "lookahead_gain_s", "max_lookahead_m", "max_curvature_1pm")
LOOKAHEAD, LOOKAHEAD_GAIN, MAX_LOOKAHEAD, MAX_CURVATURE = range(len(LAYOUT))
INLINE = frozenset({"aim_ahead", "lookahead_of", "steer_pursuit"})  # for the compiled loop


def pursuit_parameters(config: PursuitConfig, vehicle: VehicleSpec) -> dict[str, float]:
    """The compiled law's lookahead schedule and the vehicle's curvature limit."""
    return {
        "lookahead_m": config.lookahead_m,
        "lookahead_gain_s": config.lookahead_gain_s,
        "max_lookahead_m": config.max_lookahead_m,
        "max_curvature_1pm": vehicle.max_curvature_1pm,
    }


def lookahead_of(lp: np.ndarray, speed_mps: float) -> float:
    """The compiled law's scheduled lookahead L_d [m] at `speed_mps`."""
    return scheduled_lookahead_m(lp[LOOKAHEAD], lp[LOOKAHEAD_GAIN], lp[MAX_LOOKAHEAD], speed_mps)


def aim_ahead(
    seg: np.ndarray,
    s_vertex: np.ndarray,
    geo: np.ndarray,
    lp: np.ndarray,
    x: float,
    y: float,
    c: float,
    s: float,
    proj: np.ndarray,
    lookahead_m: float,
) -> tuple[float, float, float]:
    """`PursuitController.steer` on arrays: (curvature, aim x, aim y) at `lookahead_m` past
    the progress."""
    tx, ty = point_ahead(seg, s_vertex, geo, proj[2] + lookahead_m, int(proj[3]))
    return pursuit_curvature(x, y, c, s, tx, ty, lp[MAX_CURVATURE]), tx, ty


def steer_pursuit(path, lp, state, proj, dt_s, memory, notes) -> tuple[float, float, float, float]:
    """The compiled law's steering (`CompiledLaw.steer`): the scheduled lookahead's point."""
    seg, s_vertex, _vertex, geo = path
    x, y, _yaw, v, _steer_rad, _yaw_rate, c, s = state
    lookahead = lookahead_of(lp, v)
    curvature, tx, ty = aim_ahead(seg, s_vertex, geo, lp, x, y, c, s, proj, lookahead)
    return curvature, tx, ty, lookahead


class PurePursuit(PursuitController):
    """Pure pursuit with the lookahead point L_d of arclength past the closest point.

    Law: s_L = s_c + L_d, κ = 2·y_r / (x_r² + y_r²) with (x_r, y_r) the lookahead point in the
    body frame; L_d = clip(L_min + k_v·|v|, L_min, L_max). Past the end of the path the point
    continues along the arc of the end's heading and curvature (capped at a cusp); a point
    abeam or behind turns the vehicle at its curvature limit towards it. Robust on dense and
    sparse paths alike; the default choice.
    """

    class Config(PursuitConfig):
        """Configuration of `pure_pursuit`."""

        type: Literal["pure_pursuit"] = "pure_pursuit"

    is_default: ClassVar[bool] = True  # what a run without a `controller:` section uses
    compiled_law: ClassVar[CompiledLaw] = CompiledLaw(LAYOUT, pursuit_parameters, steer_pursuit)


@hookimpl
def localmotion_register_controllers(register: Callable[[type], None]) -> None:
    """Register `pure_pursuit`."""
    register(PurePursuit)
