"""The episodes of a benchmark as a lazy sequence: scenarios x controllers x seeds.

Nothing per episode is stored: an `EpisodeSpec` is built when it is asked for, so iterating a
plan of 200,000 episodes holds one at a time. Order: scenario, then controller, then seed (the
order of the benchmark file).
"""

from __future__ import annotations

import bisect
import functools
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from typing import Any, overload

from pydantic import BaseModel

from localmotion.config.speeds import at_cruise_speed
from localmotion.run.log import json_safe
from localmotion.sweep.episodes import EpisodeSpec, cell_text, seeded_key

# The controller entry that names SUMO's own driver: its episodes run each (SUMO) scenario with
# `ego_driver: sumo`, on the same routes, departures and traffic as the controllers'.
SUMO_DRIVER = "sumo_driver"


@dataclass(frozen=True)
class _Planned:
    """A labelled config of the plan."""

    label: str
    config: BaseModel

    @functools.cached_property
    def json(self) -> dict[str, Any]:
        """The config in `json_safe(..., "text")` form (computed once)."""
        return json_safe(self.config, "text")


@dataclass(frozen=True)
class PlannedController(_Planned):
    """A controller of the plan: its label, its config, and the config field that follows a
    scenario's cruise speed (None when its speed is set, or it has no speed field). With
    `baseline`, SUMO's own driver drives its episodes (the controller runs, its commands are
    ignored)."""

    follows: str | None = None
    baseline: bool = False


def own_driver_fields(config: BaseModel) -> dict[str, Any]:
    """The fields that let a scenario's simulator drive the ego itself (none: it cannot)."""
    return dict(getattr(type(config), "own_driver_fields", {}))


@dataclass(frozen=True)
class PlannedScenario(_Planned):
    """A scenario of the plan: its label, config, seeds and declared cruise speed [m/s]."""

    seeds: tuple[int, ...]
    cruise_speed_mps: float | None = None
    files: dict[str, str] = field(default_factory=dict)  # SHA-256 of each input file, by path


def cell_config(controller: PlannedController, scenario: PlannedScenario) -> BaseModel:
    """The controller's config on `scenario`: its speed field set to the scenario's cruise
    speed if it follows one, else unchanged (a `ConfigError` if that does not validate)."""
    field, cruise_mps = controller.follows, scenario.cruise_speed_mps
    if field is None or cruise_mps is None:
        return controller.config
    where = f"controller '{controller.label}' on scenario '{scenario.label}'"
    return at_cruise_speed(controller.config, field, cruise_mps, where)


class EpisodeMatrix(Sequence[EpisodeSpec]):
    """Every episode of a plan, built on demand."""

    def __init__(
        self, controllers: tuple[PlannedController, ...], scenarios: tuple[PlannedScenario, ...]
    ) -> None:
        self.controllers = controllers
        self.scenarios = scenarios
        self._starts: list[int] = []  # index of each scenario's first episode
        total = 0
        for scenario in scenarios:
            self._starts.append(total)
            total += len(controllers) * len(scenario.seeds)
        self._count = total
        self._controller_index = {c.label: i for i, c in enumerate(controllers)}
        self._scenario_index = {s.label: i for i, s in enumerate(scenarios)}
        self._seed_index = [{seed: k for k, seed in enumerate(s.seeds)} for s in scenarios]
        self._last_cell: tuple[tuple[int, int], Any] | None = None

    def __len__(self) -> int:
        return self._count

    @overload
    def __getitem__(self, index: int) -> EpisodeSpec: ...

    @overload
    def __getitem__(self, index: slice) -> list[EpisodeSpec]: ...

    def __getitem__(self, index: int | slice) -> EpisodeSpec | list[EpisodeSpec]:
        if isinstance(index, slice):
            return [self[i] for i in range(*index.indices(self._count))]
        if index < 0:
            index += self._count
        if not 0 <= index < self._count:
            raise IndexError(f"episode {index} of {self._count}")
        s = bisect.bisect_right(self._starts, index) - 1
        c, k = divmod(index - self._starts[s], len(self.scenarios[s].seeds))
        return self._spec(s, c, self.scenarios[s].seeds[k])

    def __iter__(self) -> Iterator[EpisodeSpec]:
        for s, scenario in enumerate(self.scenarios):
            for c in range(len(self.controllers)):
                for seed in scenario.seeds:
                    yield self._spec(s, c, seed)

    def position(self, scenario: str, controller: str, seed: int) -> int | None:
        """The index of the episode with these labels and seed, or None."""
        s = self._scenario_index.get(scenario)
        c = self._controller_index.get(controller)
        if s is None or c is None:
            return None
        k = self._seed_index[s].get(seed)
        if k is None:
            return None
        return self._starts[s] + c * len(self.scenarios[s].seeds) + k

    def cell(self, s: int, c: int) -> BaseModel:
        """The controller config of controller `c` on scenario `s`."""
        return self._cell_json(s, c)[0]

    def _cell_json(self, s: int, c: int) -> tuple[BaseModel, dict[str, Any], dict[str, Any], str]:
        """(config, its JSON, the scenario's JSON, their `cell_text`) of a cell; the last cell
        asked is kept, as iteration asks for each cell once per seed."""
        if self._last_cell is None or self._last_cell[0] != (s, c):
            controller, scenario = self.controllers[c], self.scenarios[s]
            config = cell_config(controller, scenario)
            c_json = controller.json if config is controller.config else json_safe(config, "text")
            s_json = (
                {**scenario.json, **own_driver_fields(scenario.config)}
                if controller.baseline
                else scenario.json
            )
            text = cell_text(c_json, s_json, scenario.files)
            self._last_cell = ((s, c), (config, c_json, s_json, text))
        return self._last_cell[1]

    def _spec(self, s: int, c: int, seed: int) -> EpisodeSpec:
        _, c_json, s_json, text = self._cell_json(s, c)
        return EpisodeSpec(
            key=seeded_key(text, seed),
            controller_label=self.controllers[c].label,
            scenario_label=self.scenarios[s].label,
            seed=seed,
            backend=str(s_json["type"]),
            controller=c_json,
            scenario=s_json,
            files=self.scenarios[s].files,
        )
