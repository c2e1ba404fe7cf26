"""What a controller declares for the compiled engine: its law's parameters on the loop."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from localmotion.control.types import VehicleSpec

LawParameters = Callable[[Any, VehicleSpec], Mapping[str, float]]


@dataclass(frozen=True, slots=True)
class CompiledLaw:
    """A controller's law as the compiled engine (`localmotion.run.kernel`) runs it.

    `parameters(config, vehicle)` gives the values of the loop's law parameters for one
    episode (names of `kernel.LAW_PARAMS`; those it leaves out are 0.0). `curvature_ranges`:
    the loop reads the path's range maxima of |κ| (`Path.max_abs_curvature`'s table).
    `notes`: the names of the law's notes (`Diagnostics.extra`, at most three) in the order
    the loop reports them; `kept_notes`: those of them it also reports on a tick the follower
    drove back to the end point, where the law does not steer.
    """

    parameters: LawParameters
    curvature_ranges: bool = False
    notes: tuple[str, ...] = ()
    kept_notes: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if len(self.notes) > 3 or not set(self.kept_notes) <= set(self.notes):
            raise ValueError(
                f"CompiledLaw: notes {self.notes} must be at most three names, kept_notes "
                f"{self.kept_notes} some of them"
            )

    def notes_of(self, values: tuple[float, ...], steered: bool) -> dict[str, float]:
        """The law's notes by name from the loop's `values` (one per name of `notes`)."""
        return {
            name: value
            for name, value in zip(self.notes, values, strict=False)
            if steered or name in self.kept_notes
        }
