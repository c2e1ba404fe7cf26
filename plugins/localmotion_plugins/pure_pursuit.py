"""Plugin `pure_pursuit`: the classic arclength-lookahead pure pursuit."""

from __future__ import annotations

from collections.abc import Callable
from typing import ClassVar, Literal

from localmotion import hookimpl
from localmotion.control import CompiledLaw, PursuitConfig, PursuitController, VehicleSpec


def pursuit_parameters(config: PursuitConfig, vehicle: VehicleSpec) -> dict[str, float]:
    """The compiled loop's pursuit and its lookahead schedule."""
    return {
        "law": 0.0,  # kernel.PURSUIT
        "lookahead_m": config.lookahead_m,
        "lookahead_gain_s": config.lookahead_gain_s,
        "max_lookahead_m": config.max_lookahead_m,
    }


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
    compiled_law: ClassVar[CompiledLaw] = CompiledLaw(pursuit_parameters)


@hookimpl
def localmotion_register_controllers(register: Callable[[type], None]) -> None:
    """Register `pure_pursuit`."""
    register(PurePursuit)
