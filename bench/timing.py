"""Wrappers that add up the time a backend or a controller spends, for the benchmarks."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import ClassVar

from localmotion.control import Command, Controller, VehicleSpec, VehicleState, reads_progress
from localmotion.geometry import Path, Progress
from localmotion.interfaces import Backend, Observation, ScenarioConfig


class TimedBackend:
    """Forwards to a backend and adds up the time of its reset, steps and close [s]."""

    def __init__(self, backend: Backend, clock: Callable[[], float] = time.perf_counter) -> None:
        self.backend = backend
        self.Scenario = backend.Scenario
        self.clock = clock
        self.reset_s = self.step_s = self.close_s = 0.0

    @property
    def vehicle(self) -> VehicleSpec:
        return self.backend.vehicle

    @property
    def dt_s(self) -> float:
        return self.backend.dt_s

    def reset(self, scenario: ScenarioConfig, seed: int) -> Observation:
        start = self.clock()
        try:
            return self.backend.reset(scenario, seed)
        finally:
            self.reset_s += self.clock() - start

    def step(self, command: Command) -> Observation:
        start = self.clock()
        try:
            return self.backend.step(command)
        finally:
            self.step_s += self.clock() - start

    def close(self) -> None:
        start = self.clock()
        try:
            self.backend.close()
        finally:
            self.close_s += self.clock() - start


class TimedController:
    """Forwards to a controller and adds up the time of its `compute` calls [s]; the episode
    loop's progress goes through to a controller that takes it (`reads_progress`), so it is
    timed as the loop runs it, without a search of its own."""

    reads_progress: ClassVar[bool] = True

    def __init__(
        self, controller: Controller, clock: Callable[[], float] = time.perf_counter
    ) -> None:
        self.controller = controller
        self.Config = controller.Config
        self.clock = clock
        self.compute_s = 0.0
        self._takes_progress = reads_progress(type(controller))

    def reset(self, path: Path, vehicle: VehicleSpec) -> None:
        self.controller.reset(path, vehicle)

    def compute(self, state: VehicleState, progress: Progress | None = None) -> Command:
        start = self.clock()
        try:
            if self._takes_progress:
                return self.controller.compute(state, progress=progress)  # type: ignore[call-arg]
            return self.controller.compute(state)
        finally:
            self.compute_s += self.clock() - start
