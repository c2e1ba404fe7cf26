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
    """

    parameters: LawParameters
    curvature_ranges: bool = False
