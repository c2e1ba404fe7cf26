"""What the batched engine runs: an episode task, and the same set up for the engine."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from localmotion.control import ControllerConfig, VehicleSpec
from localmotion.geometry import Path
from localmotion.interfaces import ScenarioConfig


@dataclass(frozen=True)
class EpisodeTask:
    """One episode to run: a validated scenario and controller config, and a seed."""

    scenario: ScenarioConfig
    controller: ControllerConfig
    seed: int = 0


@dataclass
class Prepared:
    """An episode set up by the kinematic backend for the engine."""

    index: int  # position in the caller's task list
    task: EpisodeTask
    path: Path
    vehicle: VehicleSpec
    state: Any  # VehicleState at t = 0
