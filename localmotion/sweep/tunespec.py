"""Tune files: which controller to tune, on which scenarios, over which parameters, for what.

A tune file (YAML or TOML) looks like::

    name: pp-bends                  # optional; default: the file's stem
    controller: pure_pursuit        # a registered name, or a config whose values stay fixed
    scenarios: [hairpin, s_curve, figure_eight]   # as in a benchmark file
    seeds: [0]
    perturbation: {lateral_std_m: 0.1}            # optional, as in a benchmark file
    parameters:                     # optional; default: the controller's law parameters
      lookahead_m: {low: 0.2, high: 2.0}
      lookahead_gain_s: {}          # bounds from the field's constraints and default
    objective: {metric: rms_cross_track_m, aggregate: mean, direction: minimize}
    constraints:                    # default: every episode reaches its goal
      - {metric: goal_reached, aggregate: min, ge: 1}
      - {metric: rms_steer_rate_radps, aggregate: max, le: 0.05}
    trials: 60
    sampler: tpe                    # or random
    sampler_seed: 0

The search space comes from the controller's pydantic fields: a number's bounds are its
constraints (`ge`/`gt`/`le`/`lt`), and a side they leave open is a decade from the default
(`default/10`, `10·default`); a range spanning a decade or more above zero is sampled on a log
scale. Booleans and literals are choices. Everything is validated before any episode runs.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
from dataclasses import asdict, dataclass
from pathlib import Path as FilePath
from typing import Annotated, Any, Literal, get_args, get_origin

from annotated_types import Ge, Gt, Le, Lt
from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    TypeAdapter,
    ValidationError,
    field_validator,
    model_validator,
)
from pydantic.fields import FieldInfo

from localmotion.config.loading import (
    load_resolved,
    seed_field,
    validate_file_model,
    validate_plugin_config,
)
from localmotion.control.pursuit import FollowerConfig
from localmotion.errors import ConfigError, UsageError
from localmotion.hints import did_you_mean
from localmotion.plugins import ControllerEntry, controllers
from localmotion.plugins.registry import UnknownNameError
from localmotion.sweep.matrix import EpisodeMatrix
from localmotion.sweep.spec import resolve_benchmark

Aggregate = Literal["mean", "min", "max"]
DECADE = 10.0  # an open side of a range lies this factor from the default


class ParameterRange(BaseModel):
    """How one controller field is searched (anything left out comes from the field)."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    low: float | None = Field(None, description="Smallest value tried.")
    high: float | None = Field(None, description="Largest value tried.")
    log: bool | None = Field(
        None, description="Sample on a log scale; default: when the range spans a decade > 0."
    )
    choices: list[Any] | None = Field(
        None, min_length=1, description="Try only these values (instead of a range)."
    )

    @model_validator(mode="after")
    def _range_or_choices(self) -> ParameterRange:
        if self.choices is not None and (self.low, self.high, self.log) != (None, None, None):
            raise ValueError("give either choices or low/high/log, not both")
        if self.low is not None and self.high is not None and self.low > self.high:
            raise ValueError(f"low ({self.low}) must be <= high ({self.high})")
        return self


class Objective(BaseModel):
    """The metric the study optimises, aggregated over every episode of a trial."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    metric: str = Field("rms_cross_track_m", description="An episode metric (see the outputs).")
    aggregate: Aggregate = Field("mean", description="How episodes are combined.")
    direction: Literal["minimize", "maximize"] = Field(
        "minimize", description="Whether smaller or larger is better."
    )


class Constraint(BaseModel):
    """A bound a trial must hold to count: `aggregate(metric) <= le` or `>= ge`."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    metric: str = Field(description="An episode metric; booleans count as 0/1.")
    aggregate: Aggregate = Field("mean", description="How episodes are combined.")
    le: float | None = Field(None, description="Upper bound on the aggregate.")
    ge: float | None = Field(None, description="Lower bound on the aggregate.")

    @model_validator(mode="after")
    def _one_bound(self) -> Constraint:
        if (self.le is None) == (self.ge is None):
            raise ValueError("give exactly one of le (at most) or ge (at least)")
        return self

    def violation(self, value: float) -> float:
        """How far `value` breaks the bound (Optuna's sense: <= 0 holds)."""
        if self.le is not None:
            return value - self.le
        assert self.ge is not None
        return self.ge - value

    def describe(self) -> str:
        """E.g. `max(rms_steer_rate_radps) <= 0.05`."""
        bound = f"<= {self.le:g}" if self.le is not None else f">= {self.ge:g}"
        return f"{self.aggregate}({self.metric}) {bound}"


GOAL_EVERYWHERE = Constraint(metric="goal_reached", aggregate="min", ge=1.0)


class TuneFile(BaseModel):
    """The top level of a tune file."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    name: str | None = Field(
        None,
        pattern=r"^[A-Za-z0-9_.-]+$",
        description="Study name (output folder tune-<name>); default: the file's stem.",
    )
    controller: str | dict[str, Any] = Field(
        description="Controller name, or a config whose values are kept fixed."
    )
    scenarios: list[Any] = Field(
        min_length=1, description="Built-in names, scenario/run files, or inline scenarios."
    )
    seeds: list[seed_field("An episode seed.")] = Field(  # type: ignore[valid-type]
        [0], min_length=1, description="Episode seeds."
    )
    perturbation: dict[str, Any] | None = Field(
        None, description="Seeded initial perturbation for scenarios of backends that have one."
    )
    parameters: dict[str, ParameterRange] | None = Field(
        None, description="Fields to tune (names, or ranges); default: the law's parameters."
    )
    objective: Objective = Field(default_factory=Objective, description="What to optimise.")
    constraints: list[Constraint] = Field(
        default_factory=lambda: [GOAL_EVERYWHERE],
        description="Bounds a trial must hold; default: every episode reaches its goal.",
    )
    trials: int = Field(50, ge=1, le=100_000, description="Trials to run (the defaults count).")
    sampler: Literal["tpe", "random"] = Field("tpe", description="Optuna sampler.")
    sampler_seed: int = Field(0, description="Seed of the sampler.")

    @field_validator("parameters", mode="before")
    @classmethod
    def _names_are_open_ranges(cls, value: Any) -> Any:
        """A list of names means each with the range its field gives."""
        if isinstance(value, list) and all(isinstance(name, str) for name in value):
            return {name: {} for name in value}
        return value


@dataclass(frozen=True)
class Dimension:
    """One searched field: a range of numbers or a set of choices."""

    name: str
    low: float | None = None
    high: float | None = None
    log: bool = False
    integer: bool = False
    choices: tuple[Any, ...] | None = None

    def contains(self, value: Any) -> bool:
        """Whether `value` lies in this dimension."""
        if self.choices is not None:
            return value in self.choices
        assert self.low is not None and self.high is not None
        return isinstance(value, int | float) and self.low <= value <= self.high


@dataclass(frozen=True)
class TunePlan:
    """A validated tune file: the controller's fixed part, the space, the goal, the episodes."""

    name: str
    controller: dict[str, Any]  # type and fixed values
    space: tuple[Dimension, ...]
    objective: Objective
    constraints: tuple[Constraint, ...]
    episodes: EpisodeMatrix  # the defaults' episodes (scenarios x seeds)
    trials: int
    sampler: str
    sampler_seed: int
    notes: tuple[str, ...] = ()  # fields left out of the default space, and why

    def to_json(self) -> dict[str, Any]:
        """What `tune.json` in the output folder holds."""
        return {
            "name": self.name,
            "controller": self.controller,
            "space": [asdict(d) for d in self.space],
            "objective": self.objective.model_dump(),
            "constraints": [c.model_dump() for c in self.constraints],
            "scenarios": list(dict.fromkeys(s.scenario_label for s in self.episodes)),
            "seeds": list(dict.fromkeys(s.seed for s in self.episodes)),
            "episodes": [s.key for s in self.episodes],
            "trials": self.trials,
            "sampler": self.sampler,
            "sampler_seed": self.sampler_seed,
        }

    def with_trials(self, trials: int) -> TunePlan:
        """The same plan with another trial budget."""
        if trials < 1:
            raise UsageError(f"--trials must be at least 1 (got {trials})")
        return dataclasses.replace(self, trials=trials)

    def fingerprint(self) -> str:
        """A hash of what makes two studies comparable (not the trial budget)."""
        data = {k: v for k, v in self.to_json().items() if k not in ("trials", "name")}
        return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()[:20]


def load_tune(file: FilePath) -> TunePlan:
    """Read, validate and resolve a tune file."""
    return load_resolved(file, resolve_tune)


def resolve_tune(data: dict[str, Any], base_dir: FilePath, default_name: str) -> TunePlan:
    """Validate a tune mapping and resolve its controller, space and episodes."""
    tune = validate_file_model(TuneFile, data)
    fixed = {"type": tune.controller} if isinstance(tune.controller, str) else tune.controller
    kind = fixed.get("type")
    try:
        entry = controllers().get(str(kind))
    except UnknownNameError as exc:
        raise ConfigError(f"controller.type: {exc}") from None
    validate_plugin_config(fixed, controllers(), "controller")  # the defaults must be valid
    space, notes = _space(entry, fixed, tune.parameters)
    bench = {
        "controllers": [{**fixed, "name": "defaults"}],
        "scenarios": tune.scenarios,
        "seeds": tune.seeds,
        "perturbation": tune.perturbation,
    }
    try:
        plan = resolve_benchmark(bench, base_dir, default_name)
    except ValueError as exc:  # the benchmark's ConfigError names controllers[0] for ours
        raise ConfigError(str(exc).replace("controllers[0]", "controller")) from None
    return TunePlan(
        name=tune.name or default_name,
        controller=dict(fixed),
        space=space,
        objective=tune.objective,
        constraints=tuple(tune.constraints),
        episodes=plan.episodes,
        trials=tune.trials,
        sampler=tune.sampler,
        sampler_seed=tune.sampler_seed,
        notes=(*plan.skipped, *plan.notes, *notes),
    )


def law_parameters(entry: ControllerEntry) -> list[str]:
    """The fields tuned by default: all but the shared follower settings (speed, goal, cusps)
    and the controller's speed field."""
    model = entry.config
    shared = set(FollowerConfig.model_fields) if issubclass(model, FollowerConfig) else set()
    shared |= {"type", entry.speed_field}
    return [name for name in model.model_fields if name not in shared]


def _space(
    entry: ControllerEntry, fixed: dict[str, Any], parameters: dict[str, ParameterRange] | None
) -> tuple[tuple[Dimension, ...], tuple[str, ...]]:
    fields = entry.config.model_fields
    if parameters is None:
        dims, notes = [], []
        for name in law_parameters(entry):
            if name in fixed:
                continue
            try:
                dims.append(dimension(name, fields[name], ParameterRange()))
            except ConfigError as exc:
                notes.append(f"not tuned: {exc}")
        if not dims:
            raise ConfigError(f"parameters: '{fixed['type']}' has no field to tune; list some")
        return tuple(dims), tuple(notes)
    dims = []
    for name, given in parameters.items():
        if name not in fields or name == "type":
            allowed = [n for n in fields if n != "type"]
            raise ConfigError(
                f"parameters.{name}: controller '{fixed['type']}' has no such field."
                f"{did_you_mean(name, allowed)} Fields: {', '.join(allowed)}"
            )
        if name in fixed:
            raise ConfigError(f"controller.{name}: also in parameters; fix it or tune it")
        dims.append(dimension(name, fields[name], given))
    if not dims:
        raise ConfigError("parameters: empty; list the fields to tune or leave it out")
    return tuple(dims), ()


def _bounds(field: FieldInfo) -> dict[str, float]:
    found: dict[str, float] = {}
    for item in field.metadata:
        for kind in (Ge, Gt, Le, Lt):
            if isinstance(item, kind):
                key = kind.__name__.lower()
                found[key] = float(getattr(item, key))
    return found


def _checked(name: str, field: FieldInfo, value: Any, what: str) -> Any:
    """`value` validated against the field's own type and constraints."""
    adapter: TypeAdapter[Any] = TypeAdapter(Annotated[(field.annotation, *field.metadata)])
    try:
        return adapter.validate_python(value)
    except ValidationError as exc:
        problem = exc.errors()[0]["msg"]
        raise ConfigError(
            f"parameters.{name}.{what}: {value!r} is not allowed ({problem})"
        ) from None


def _choices_of(annotation: Any) -> tuple[Any, ...] | None:
    if annotation is bool:
        return (False, True)
    if get_origin(annotation) is Literal:
        return get_args(annotation)
    return None


def dimension(name: str, field: FieldInfo, given: ParameterRange) -> Dimension:
    """The searched range of field `name`: the tune file's, completed from the field."""
    if given.choices is not None:
        values = tuple(_checked(name, field, v, "choices") for v in given.choices)
        return Dimension(name, choices=values)
    choices = _choices_of(field.annotation)
    if choices is not None and (given.low, given.high) == (None, None):
        return Dimension(name, choices=choices)
    integer = field.annotation is int
    low = given.low if given.low is not None else _open_side(name, field, "low")
    high = given.high if given.high is not None else _open_side(name, field, "high")
    low, high = _checked(name, field, low, "low"), _checked(name, field, high, "high")
    if low > high:
        raise ConfigError(f"parameters.{name}: low {low} is above high {high}")
    log = given.log if given.log is not None else low > 0 and high >= DECADE * low
    if log and low <= 0:
        raise ConfigError(f"parameters.{name}.log: a log scale needs low > 0 (got {low})")
    return Dimension(name, low, high, log, integer)


def _open_side(name: str, field: FieldInfo, side: str) -> float:
    """A range's side from the field's constraint, or a decade from its default."""
    bounds = _bounds(field)
    default = field.default
    inclusive, exclusive = ("ge", "gt") if side == "low" else ("le", "lt")
    if inclusive in bounds:
        return bounds[inclusive]
    usable = isinstance(default, int | float) and not isinstance(default, bool)
    if not usable or not math.isfinite(default) or default <= 0:
        raise ConfigError(
            f"parameters.{name}: no {side} bound from its constraints or its default "
            f"({default!r}); give `{side}`"
        )
    value = default / DECADE if side == "low" else default * DECADE
    if exclusive in bounds:
        inside = math.nextafter(bounds[exclusive], math.inf if side == "low" else -math.inf)
        value = max(value, inside) if side == "low" else min(value, inside)
    if field.annotation is int:
        value = math.ceil(value) if side == "low" else math.floor(value)
    return value
