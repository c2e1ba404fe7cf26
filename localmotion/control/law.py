"""What a controller declares for the compiled engine: its law, once, in its plugin's file."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from localmotion.control.types import VehicleSpec

LawParameters = Callable[[Any, VehicleSpec], Mapping[str, float]]
# What a law's functions get: the arrays of the path's section being driven (seg, s_vertex,
# vertex, geo) and the state in the travel frame (`PathFollower.travel_pose`): x, y, yaw
# (turned by π when reversing), signed speed, steering angle (negated when reversing), yaw
# rate, the cosine and sine of that yaw, then the direction of travel (1.0, or -1.0 reversing).
PathArrays = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]
TickState = tuple[float, float, float, float, float, float, float, float, float]


def unregulated(
    path: PathArrays,
    lp: np.ndarray,
    state: TickState,
    proj: np.ndarray,
    curvature: float,
    steered: bool,
    speed: float,
    dt_s: float,
    memory: np.ndarray,
    notes: np.ndarray,
) -> float:
    """The `regulate` of a law that leaves the follower's speed as it is."""
    return speed


@dataclass(frozen=True, slots=True)
class CompiledLaw:
    """A controller's law as the compiled engine (`localmotion.run.kernel`) runs it.

    `layout` names the law's parameters in the order of its `lp` vector, and
    `parameters(config, vehicle)` gives their values for one episode. `steer` and `regulate`
    are plain Python functions of arrays and floats, which the engine compiles with numba
    (with every plain function they call: the float math the scalar controller calls too):

    - `steer(path, lp, state, proj, dt_s, memory, notes) -> (curvature, aim_x, aim_y,
      lookahead)`, the law's steering at `state` (`TickState`) given the progress `proj`;
    - `regulate(path, lp, state, proj, curvature, steered, speed, dt_s, memory, notes) ->
      speed`, the law's bound on the follower's speed (`steered`: whether `steer` ran this
      tick; the follower drove back to the end point otherwise).

    `path` (`PathArrays`) and `proj` are those of `localmotion.geometry.arrays`, whose queries
    they call. `memory` (10 floats, NaN after a reset) is the law's own from tick to tick;
    `notes` (3 floats) its diagnostics, named by `notes` in that order; `kept_notes` are
    those it also reports on a tick it did not steer. `curvature_ranges`: the loop reads the
    path's range maxima of |κ| (`vertex`'s columns 3 on). `memory_per_section`: the law's
    memory starts afresh (NaN) on each section of a path with cusps, as its controller's does.
    """

    layout: tuple[str, ...]
    parameters: LawParameters
    steer: Callable[..., tuple[float, float, float, float]]
    regulate: Callable[..., float] = unregulated
    curvature_ranges: bool = False
    notes: tuple[str, ...] = ()
    kept_notes: tuple[str, ...] = ()
    memory_per_section: bool = False

    def __post_init__(self) -> None:
        if len(self.notes) > 3 or not set(self.kept_notes) <= set(self.notes):
            raise ValueError(
                f"CompiledLaw: notes {self.notes} must be at most three names, kept_notes "
                f"{self.kept_notes} some of them"
            )

    def values(self, config: Any, vehicle: VehicleSpec) -> np.ndarray:
        """The law's `lp` vector for one episode, in `layout`'s order."""
        given = self.parameters(config, vehicle)
        return np.array([given[name] for name in self.layout], dtype=float)

    def notes_of(self, values: tuple[float, ...], steered: bool) -> dict[str, float]:
        """The law's notes by name from the loop's `values` (one per name of `notes`)."""
        names = self.notes
        if steered:  # every tick's case, spelt out: a third of what `dict(zip(…))` costs
            count = len(names)
            if count == 3:
                return {names[0]: values[0], names[1]: values[1], names[2]: values[2]}
            if count == 2:
                return {names[0]: values[0], names[1]: values[1]}
            return {names[0]: values[0]} if count else {}
        pairs = zip(names, values, strict=False)
        return {name: value for name, value in pairs if name in self.kept_notes}
