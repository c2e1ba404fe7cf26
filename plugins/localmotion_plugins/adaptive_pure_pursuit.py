"""Plugin `adaptive_pure_pursuit`: lookahead adapted to speed and to the path's curvature ahead."""

from __future__ import annotations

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
from localmotion.geometry import Projection
from localmotion.geometry.arrays import max_abs_curvature
from localmotion_plugins import pure_pursuit
from localmotion_plugins.pure_pursuit import aim_ahead, lookahead_of, pursuit_parameters

LAYOUT = (*pure_pursuit.LAYOUT, "curvature_gain_m", "lookahead_floor_m")
CURVATURE_GAIN, FLOOR = len(pure_pursuit.LAYOUT), len(pure_pursuit.LAYOUT) + 1


def _parameters(config: AdaptivePurePursuit.Config, vehicle: VehicleSpec) -> dict[str, float]:
    """The compiled law's schedule, k_κ and the floor."""
    return {
        **pursuit_parameters(config, vehicle),
        "curvature_gain_m": config.curvature_gain_m,
        "lookahead_floor_m": config.lookahead_floor_m,
    }


def adapted_lookahead(
    speed_term_m: float, kappa_ahead_1pm: float, gain_m: float, floor_m: float
) -> tuple[float, float]:
    """(L_d = max(L_floor, L_v / (1 + k_κ·|κ|_ahead)) [m], the factor 1 + k_κ·|κ|_ahead)."""
    factor = 1.0 + gain_m * kappa_ahead_1pm
    return max(floor_m, speed_term_m / factor), factor


def steer_adaptive(path, lp, state, proj, dt_s, memory, notes) -> tuple[float, float, float, float]:
    """The compiled law's steering: the scheduled lookahead shortened by the curvature ahead."""
    seg, s_vertex, vertex, _geo = path
    speed_term = lookahead_of(lp, state[3])
    ahead = max_abs_curvature(seg, s_vertex, vertex, proj[2], proj[2] + speed_term, int(proj[3]))
    lookahead, factor = adapted_lookahead(speed_term, ahead, lp[CURVATURE_GAIN], lp[FLOOR])
    notes[0], notes[1], notes[2] = speed_term, ahead, factor
    curvature, tx, ty = aim_ahead(path, lp, state, proj, lookahead, memory)
    return curvature, tx, ty, lookahead


class AdaptivePurePursuit(PursuitController):
    """Arclength pure pursuit whose lookahead shrinks on tight curves.

    Law: L_v = clip(L_min + k_v·|v|, L_min, L_max) (speed term), then
    L_d = max(L_floor, L_v / (1 + k_κ·|κ|_ahead)) where |κ|_ahead is the largest path
    curvature over [s_c, s_c + L_v] (exactly, so a sharp corner anywhere in it counts);
    κ = 2·y_r/(x_r² + y_r²) at s_L = s_c + L_d. Use it
    where straights and tight bends alternate: long lookahead for smoothness on the straights,
    short for accuracy in the bends. The lookahead does not depend on the cross-track error:
    shortening it far from the path would aim the vehicle square at the path and overshoot it.
    Each term is reported in the diagnostics (`lookahead_speed_m`, `curvature_ahead_1pm`,
    `curvature_factor`).
    """

    class Config(PursuitConfig):
        """Configuration of `adaptive_pure_pursuit`."""

        type: Literal["adaptive_pure_pursuit"] = "adaptive_pure_pursuit"
        curvature_gain_m: float = Field(
            2.5, ge=0, description="k_κ: lookahead divided by (1 + k_κ·|κ|_ahead) [m]."
        )
        lookahead_floor_m: float = Field(
            0.4, gt=0, description="Shortest lookahead the adaptation may choose [m]."
        )

        @model_validator(mode="after")
        def _floor_below_min(self) -> AdaptivePurePursuit.Config:
            if self.lookahead_floor_m > self.lookahead_m:
                raise ValueError(
                    f"lookahead_floor_m ({self.lookahead_floor_m}) must be <= lookahead_m "
                    f"({self.lookahead_m})"
                )
            return self

    config: Config
    compiled_law: ClassVar[CompiledLaw] = CompiledLaw(
        LAYOUT,
        _parameters,
        steer_adaptive,
        curvature_ranges=True,
        notes=("lookahead_speed_m", "curvature_ahead_1pm", "curvature_factor"),
    )

    def lookahead_distance(
        self, state: VehicleState, projection: Projection, extra: dict[str, float]
    ) -> float:
        """Speed-scheduled lookahead shortened by the curvature term [m]."""
        c = self.config
        speed_term = self.scheduled_lookahead(state.speed_mps)
        kappa_ahead = self.path.max_abs_curvature(
            projection.s_m, projection.s_m + speed_term, hint=projection.segment
        )
        lookahead_m, curvature_factor = adapted_lookahead(
            speed_term, kappa_ahead, c.curvature_gain_m, c.lookahead_floor_m
        )
        extra["lookahead_speed_m"] = speed_term
        extra["curvature_ahead_1pm"] = kappa_ahead
        extra["curvature_factor"] = curvature_factor
        return lookahead_m


@hookimpl
def localmotion_register_controllers(register: Callable[[type], None]) -> None:
    """Register `adaptive_pure_pursuit`."""
    register(AdaptivePurePursuit)
