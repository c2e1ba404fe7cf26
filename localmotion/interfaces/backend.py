"""The interface every simulation backend implements."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from enum import StrEnum
from types import MappingProxyType
from typing import ClassVar, Protocol, runtime_checkable

from pydantic import BaseModel, ConfigDict, Field

from localmotion.control.traffic import DriverConfig
from localmotion.control.types import Command, VehicleSpec, VehicleState
from localmotion.geometry import Path
from localmotion.interfaces.traffic import NO_SURROUNDINGS, Surroundings


class Status(StrEnum):
    """How an episode ended."""

    GOAL = "goal"  # the end of the reference path (or of the route) was reached
    MISSED_GOAL = "missed_goal"  # passed the end outside the goal tolerance, not heading back
    TIME_LIMIT = "time_limit"
    COLLISION = "collision"
    OFF_ROAD = "off_road"
    REMOVED = "removed"  # the simulator removed the ego vehicle (left the network, teleported…)
    ERROR = "error"  # the controller or the backend raised


class ScenarioConfig(BaseModel):
    """Base for backend scenario configs: subclasses set `type: Literal["backend_name"]`."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    type: str
    time_limit_s: float = Field(
        120.0, gt=0, description="Simulated time after which the episode ends [s]."
    )
    driver: DriverConfig = Field(
        default_factory=DriverConfig,
        description="The longitudinal law in traffic (IDM+) that bounds every controller's "
        "speed by the surroundings the backend reports.",
    )
    goal_tolerance_m: float = Field(
        0.2,
        gt=0,
        description="The goal is reached within this distance of the reference path's end, "
        "along the last segment and across it [m].",
    )


@dataclass(frozen=True, slots=True)
class Observation:
    """What a backend reports after reset and after each step."""

    state: VehicleState
    path: Path  # the reference path the controller tracks
    events: frozenset[str] = frozenset()  # things that happened this step, e.g. "collision"
    status: Status | None = None  # set when the episode must end
    extras: Mapping[str, float] = field(default_factory=lambda: MappingProxyType({}))
    surroundings: Surroundings = NO_SURROUNDINGS  # leader, stop points, limits (traffic.py)


@runtime_checkable
class Backend(Protocol):
    """Turns a scenario into a reference path and an initial state, then applies commands.

    A backend class has a nested pydantic `Scenario` (a `ScenarioConfig` whose `type` literal is
    the backend's registered name) and is built with no arguments. It imports its simulator
    only when used.

    What the rest of localmotion needs to know of a backend it declares as optional class
    attributes, read through the registry's `BackendEntry` (absent ones take the default):

    - `runs_in_own_process: ClassVar[bool] = False` — one simulation per process (libsumo):
      every episode then runs in a fresh interpreter, whichever executor runs the sweep;
    - `extra: ClassVar[str | None] = None` — the localmotion extra that installs the
      simulator (`pip install 'localmotion[<extra>]'`), named when a module is missing;
    - `requires: ClassVar[tuple[str, ...]] = ()` — the modules it imports when used; a
      benchmark skips the backend's scenarios, with the install line, if one is absent;
    - `length_extras: ClassVar[tuple[str, ...]] = ()` — the `Observation.extras` that are
      lengths [m] (e.g. a lane offset); the metrics add `rms_<name>` and `max_abs_<name>`.
    """

    Scenario: ClassVar[type[ScenarioConfig]]

    def reset(self, scenario: ScenarioConfig, seed: int) -> Observation:
        """Start an episode of `scenario`; `seed` fixes every random choice."""
        ...

    @property
    def vehicle(self) -> VehicleSpec:
        """The ego vehicle of the current episode, as controllers see it."""
        ...

    @property
    def dt_s(self) -> float:
        """Control period [s]."""
        ...

    def step(self, command: Command) -> Observation:
        """Apply `command` for one control period."""
        ...

    def close(self) -> None:
        """Release the simulator (safe to call more than once)."""
        ...
