"""Plugin `pure_pursuit`: the classic arclength-lookahead pure pursuit."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import ClassVar, Literal

import numpy as np

from localmotion import hookimpl
from localmotion.control import CompiledLaw, PursuitConfig, PursuitController, VehicleSpec
from localmotion.control.law import PathArrays, TickState
from localmotion.control.pursuit import holds_aim, scheduled_lookahead_m
from localmotion.geometry.arrays import point_ahead, pursuit_curvature

# The compiled law's parameters (`lp`), which the pursuit family's laws begin with.
LAYOUT = (
    "lookahead_m",
    "lookahead_gain_s",
    "max_lookahead_m",
    "max_curvature_1pm",
    "goal_tolerance_m",  # the follower's: within it of the end point, the curvature is held
)
LOOKAHEAD, LOOKAHEAD_GAIN, MAX_LOOKAHEAD, MAX_CURVATURE, TOLERANCE = range(len(LAYOUT))
HELD = 0  # in the law's memory: the last curvature it steered (NaN after a reset: none, 0)
# For the compiled loop.
INLINE = frozenset({"aim_ahead", "lookahead_of", "pursue", "steer_pursuit"})


def pursuit_parameters(config: PursuitConfig, vehicle: VehicleSpec) -> dict[str, float]:
    """The compiled law's lookahead schedule, the vehicle's curvature limit, the goal
    tolerance."""
    return {
        "lookahead_m": config.lookahead_m,
        "lookahead_gain_s": config.lookahead_gain_s,
        "max_lookahead_m": config.max_lookahead_m,
        "max_curvature_1pm": vehicle.max_curvature_1pm,
        "goal_tolerance_m": config.goal_tolerance_m,
    }


def lookahead_of(lp: np.ndarray, speed_mps: float) -> float:
    """The compiled law's scheduled lookahead L_d [m] at `speed_mps`."""
    return scheduled_lookahead_m(lp[LOOKAHEAD], lp[LOOKAHEAD_GAIN], lp[MAX_LOOKAHEAD], speed_mps)


def pursue(geo, x, y, c, s, aim, max_curvature_1pm, tolerance_m, memory) -> float:
    """`PursuitController.steer`'s curvature [1/m] towards `aim` (x, y) from (x, y) with the
    yaw's cosine and sine (c, s), for any compiled law of the pursuit family: the pursuit
    law's, or the last one while the aim is the end point within `tolerance_m`
    (`holds_aim`), kept in the law's `memory` (item `HELD`)."""
    tx, ty = aim
    if not holds_aim(x, y, aim, (geo[1], geo[2]), tolerance_m):
        memory[HELD] = pursuit_curvature(x, y, c, s, tx, ty, max_curvature_1pm)
    return 0.0 if math.isnan(memory[HELD]) else memory[HELD]


def aim_ahead(
    path: PathArrays,
    lp: np.ndarray,
    state: TickState,
    proj: np.ndarray,
    lookahead_m: float,
    memory: np.ndarray,
) -> tuple[float, float, float]:
    """`PursuitController.steer` on arrays: (curvature, aim x, aim y) at `lookahead_m` past
    the progress."""
    seg, s_vertex, _vertex, geo = path
    x, y, _yaw, _v, _steer_rad, _yaw_rate, c, s, _direction = state
    tx, ty = point_ahead(seg, s_vertex, geo, proj[2] + lookahead_m, int(proj[3]))
    curvature = pursue(geo, x, y, c, s, (tx, ty), lp[MAX_CURVATURE], lp[TOLERANCE], memory)
    return curvature, tx, ty


def steer_pursuit(path, lp, state, proj, dt_s, memory, notes) -> tuple[float, float, float, float]:
    """The compiled law's steering (`CompiledLaw.steer`): the scheduled lookahead's point."""
    lookahead = lookahead_of(lp, state[3])
    curvature, tx, ty = aim_ahead(path, lp, state, proj, lookahead, memory)
    return curvature, tx, ty, lookahead


class PurePursuit(PursuitController):
    """Pure pursuit with the lookahead point L_d of arclength past the closest point.

    Law: s_L = s_c + L_d, κ = 2·y_r / (x_r² + y_r²) with (x_r, y_r) the lookahead point in the
    body frame; L_d = clip(L_min + k_v·|v|, L_min, L_max). Once s_c + L_d passes the section's
    end the point is that end (the final waypoint, or a cusp), and within the goal tolerance
    of it the law holds its last curvature; a point abeam or behind turns the vehicle at its
    curvature limit towards it. Robust on dense and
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
