"""A built-in controller's tick in compiled code, for a control loop of one's own.

`CompiledTick` runs a controller's law as the compiled loop (`localmotion.run.kernel`) states
it, one tick per `compute` call: 3.3-4.3 µs a tick where the controller's own takes 13-30 µs.
Importing this module imports numba (~0.6 s); the first tick in a process loads the compiled
law (~0.5 s), and the first on a machine compiles it (~23 s of CPU, then cached on disk).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, ClassVar

import numpy as np

from localmotion.control import (
    Command,
    CompiledLaw,
    Controller,
    ControllerConfig,
    Diagnostics,
    FollowerConfig,
    VehicleSpec,
    VehicleState,
    reads_progress,
)
from localmotion.geometry import Path, Progress, split_at_cusps
from localmotion.plugins import controllers
from localmotion.run import kernel
from localmotion.run.batch import tracks_sections
from localmotion.run.compiled import controller_values, kernel_path

_ROWS = 17  # the log rows `kernel.tick` writes its command and aim into: 7, 8, 14-16
# `kernel.tick`'s progress when the caller has none: on a section of -1, searched there.
_NOT_FOUND = (math.nan, math.nan, math.nan, -1, math.nan, math.nan, math.nan, -1)


class CompiledTick:
    """`controller`, its ticks run in compiled code where its law is compiled.

    That is where the controller's class is the one registered for its config's `type` (so
    no override of a subclass is skipped), it declares a `compiled_law`, and, on a path with
    cusps, it reverses at them. There `compute` returns the controller's own command (speed,
    curvature, arrival, diagnostics and the law's notes) to 1e-9, from the episode loop's
    progress where it is given (`reads_progress`); elsewhere it calls the controller's own
    `compute`.
    """

    reads_progress: ClassVar[bool] = True

    def __init__(self, controller: Controller) -> None:
        self.controller = controller
        self.Config = controller.Config
        self._arrays: tuple[np.ndarray, ...] | None = None
        self._law: CompiledLaw | None = None
        self._tick: Callable[..., tuple[Any, ...]] | None = None  # the law's compiled tick
        self._sections: dict[int, int] = {}  # id of a section's path -> its index

    @property
    def compiled(self) -> bool:
        """Whether the ticks since the last `reset` run in compiled code."""
        return self._arrays is not None

    def reset(self, path: Path, vehicle: VehicleSpec) -> None:
        """Reset the controller on `path`; lay out the compiled law's arrays where it applies."""
        self.controller.reset(path, vehicle)
        self._law = _compiled_law(self.controller, path)
        self._arrays = (
            None if self._law is None else _tick_arrays(self.controller, path, vehicle, self._law)
        )
        self._sections = {id(s.path): k for k, s in enumerate(split_at_cusps(path))}
        if self._arrays is not None:
            self._tick = kernel.direct_tick(kernel.loop_for(self._law), self._arrays)

    def compute(self, state: VehicleState, progress: Progress | None = None) -> Command:
        """The controller's command for this tick (`progress`: the episode loop's at `state`,
        taken instead of searching again where it lies on the path)."""
        arrays = self._arrays
        if arrays is None:
            if reads_progress(type(self.controller)):
                return self.controller.compute(state, progress=progress)  # type: ignore[call-arg]
            return self.controller.compute(state)
        pose = state.pose
        k = -1 if progress is None else self._sections.get(id(progress.section), -1)
        at = _NOT_FOUND if k < 0 else (*progress.local, k)  # type: ignore[union-attr]
        out = self._tick(  # type: ignore[misc]
            *arrays,
            (
                pose.x_m,
                pose.y_m,
                pose.yaw_rad,
                state.speed_mps,
                state.time_s,
                state.steer_rad,
                state.yaw_rate_radps,
                *at,
            ),
        )
        # (arrived, speed, curvature, aim x, aim y, lookahead, progress x, y, s, lateral, ...)
        law: CompiledLaw = self._law  # type: ignore[assignment]
        extra = law.notes_of(out[11:14], bool(out[10]))
        if len(self._sections) > 1:
            extra["section"], extra["direction"] = float(out[14]), out[15]
        diagnostics = Diagnostics(out[6], out[7], out[8], out[3], out[4], out[5], out[9], extra)
        return Command(out[1], out[2], out[0], diagnostics)


def _compiled_law(controller: Controller, path: Path) -> CompiledLaw | None:
    """The controller's compiled law where it applies on `path`, else None."""
    config = getattr(controller, "config", None)
    if not isinstance(config, ControllerConfig) or config.type not in controllers():
        return None
    entry = controllers().get(config.type)
    if entry.cls is not type(controller) or entry.compiled_law is None:
        return None
    if not (isinstance(config, FollowerConfig) and tracks_sections(config, path)):
        return None
    return entry.compiled_law


def _tick_arrays(
    controller: Controller, path: Path, vehicle: VehicleSpec, law: CompiledLaw
) -> tuple[np.ndarray, ...]:
    """`kernel.tick`'s arrays for the controller on `path`."""
    config: FollowerConfig = controller.config  # type: ignore[attr-defined]
    values = controller_values(config, vehicle)
    spec_fields = ("max_speed_mps", "max_accel_mps2", "max_decel_mps2", "wheelbase_m")
    values.update({name: getattr(vehicle, name) for name in spec_fields})
    # The scenario's and the vehicle config's parameters: the tick reads none of them.
    params = np.array([values.get(name, np.nan) for name in kernel.PARAMS])
    law_params = law.values(config, vehicle)
    proj, memory = np.empty(len(kernel.PROJECTION)), kernel.fresh_memory()
    scratch = (np.empty(len(kernel.START)), np.empty((_ROWS, 1)))
    arrays = kernel_path(path, law.curvature_ranges)
    return (*arrays, params, law_params, proj, memory, *scratch)
