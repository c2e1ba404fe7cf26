"""The interface every simulation backend implements."""

from __future__ import annotations

import re
from collections.abc import Mapping
from enum import StrEnum
from pathlib import Path as FilePath
from types import MappingProxyType
from typing import ClassVar, Literal, NamedTuple, Protocol, runtime_checkable

from pydantic import BaseModel, ConfigDict, Field, model_validator

from localmotion.control.traffic import DriverConfig
from localmotion.control.types import Command, VehicleSpec, VehicleState
from localmotion.errors import PluginError
from localmotion.geometry import Path
from localmotion.interfaces.traffic import NO_SURROUNDINGS, Surroundings


class Status(StrEnum):
    """How an episode ended."""

    GOAL = "goal"  # the end of the reference path (or of the route) was reached
    MISSED_GOAL = "missed_goal"  # not stopped in the goal box, and no recovery left
    TIME_LIMIT = "time_limit"
    COLLISION = "collision"
    OFF_ROAD = "off_road"
    REMOVED = "removed"  # the simulator removed the ego vehicle (left the network, teleported…)
    STUCK = "stuck"  # no progress for `stuck_after_s` with nothing (leader, light, stop) holding it
    ERROR = "error"  # the controller or the backend raised


MAX_TICKS = 1_000_000  # control ticks an episode may last: time_limit_s / control period


class GoalConfig(BaseModel):
    """What counts as arriving at the end of the reference path."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    mode: Literal["stop", "pass"] = Field(
        "stop",
        description="stop: arrived once at a standstill within goal_tolerance_m of the end; "
        "pass: a drive-through goal, arrived once the end line is crossed within it.",
    )
    recovery_s: float = Field(
        20.0,
        gt=0,
        description="Time after first reaching the end line that a vehicle outside the goal "
        "box has to come back into it (re-approach, or reverse) before the goal is missed [s].",
    )


def drive_through_goal() -> GoalConfig:
    """A road route's goal by default: a drive-through (traffic goes on past its end)."""
    return GoalConfig(mode="pass")


ROAD_GOAL_DESCRIPTION = (
    "Arrival: on a road a drive-through goal by default (mode: pass, as traffic goes on past "
    "the route's end); mode: stop asks for a standstill within goal_tolerance_m."
)


class ScenarioConfig(BaseModel):
    """Base for backend scenario configs: subclasses set `type: Literal["backend_name"]`.

    Floats must be finite unless a field says otherwise. A subclass says what its control
    period is (so that an episode too long to run is refused up front), which files it reads
    and how to check them before any episode starts.
    """

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    # The field(s) that set the control period, for messages.
    control_period_field: ClassVar[str] = "the control period"

    type: str
    time_limit_s: float = Field(
        120.0,
        gt=0,
        description=f"Simulated time after which the episode ends [s]; at most {MAX_TICKS:,} "
        "control periods.",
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
    goal: GoalConfig = Field(
        default_factory=GoalConfig,
        description="Arrival: stopped in the goal box (default), or a drive-through goal.",
    )
    stuck_after_s: float = Field(
        30.0,
        gt=0,
        description="An ego that gains less than 0.1 m of progress for this long while nothing "
        "(leader, light, yield, stop) holds it ends the episode as stuck [s].",
    )

    @property
    def control_period_s(self) -> float:
        """The time between two control ticks of this scenario [s]."""
        raise PluginError(
            f"{type(self).__qualname__} does not define control_period_s (the time between two "
            "control ticks [s]); the backend plugin that registers it must define it"
        )

    def input_files(self) -> tuple[FilePath, ...]:
        """Every file the scenario reads (their contents are part of an episode's identity)."""
        return ()

    def top_speed(self) -> tuple[str, float] | None:
        """The field that sets the vehicle's top speed and its value [m/s], if known."""
        return None

    def check_inputs(self) -> None:
        """Read the input files and check what the fields alone cannot show, without
        starting a simulator; raise a `localmotion.errors.ConfigError` naming the problem."""

    def describe(self) -> str:
        """One line on what this scenario is (`localmotion scenarios`); default: the first
        sentence of the model's docstring."""
        return doc_sentence(type(self))

    @model_validator(mode="after")
    def _ticks_within_limit(self) -> ScenarioConfig:
        period_s = self.control_period_s
        ticks = self.time_limit_s / period_s
        if ticks > MAX_TICKS:
            raise ValueError(
                f"time_limit_s: {self.time_limit_s:g} s at a control period of {period_s:g} s "
                f"is {ticks:.3g} ticks; at most {MAX_TICKS:,} are allowed (lower time_limit_s "
                f"or raise {self.control_period_field})"
            )
        return self

    def cruise_speed_mps(self) -> float | None:
        """The speed the scenario is meant to be driven at [m/s] (a road's speed limit), or
        None if it has none. A benchmark sets it on every controller whose speed is not
        given; backends override this (the base has none)."""
        return None


def doc_sentence(obj: object) -> str:
    """The first sentence of `obj`'s docstring, on one line, without its full stop."""
    paragraph = " ".join((getattr(obj, "__doc__", None) or "").strip().split("\n\n")[0].split())
    return re.split(r"(?<=[.!?])\s", paragraph, maxsplit=1)[0].rstrip(".")


NO_EXTRAS: Mapping[str, float] = MappingProxyType({})


class Observation(NamedTuple):
    """What a backend reports after reset and after each step (a named tuple: immutable, and
    cheap to build every tick)."""

    state: VehicleState
    path: Path  # the reference path the controller tracks
    events: frozenset[str] = frozenset()  # things that happened this step, e.g. "collision"
    status: Status | None = None  # set when the episode must end
    extras: Mapping[str, float] = NO_EXTRAS  # backend-specific per-tick values
    surroundings: Surroundings = NO_SURROUNDINGS  # leader, stop points, limits (traffic.py)
    measured: VehicleState | None = None  # what the controller sees, when not `state` (noise)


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
      lengths [m] (e.g. a lane offset); the metrics add `rms_<name>` and `max_abs_<name>`;
    - `named_scenarios: ClassVar[Mapping[str, Mapping]] = {}` — scenarios a user can give by
      name (`localmotion run lesson`): name -> scenario mapping.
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
