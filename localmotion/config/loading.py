"""Run files (YAML or TOML) validated against the registered controllers' and backends' models.

A run file holds `scenario:` (a backend scenario, selected by its `type`), `controller:`
(selected by its `type`) and optionally `seed:`. A file without `scenario:` is a bare scenario.
Both sections are pydantic discriminated unions of the registered plugins' models, built once
the plugins are loaded. Every error is one line naming the field path, the bad value and what
is allowed.
"""

from __future__ import annotations

import copy
import functools
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path as FilePath
from types import UnionType
from typing import Annotated, Any, TypeVar, Union, get_args, get_origin

import yaml
from pydantic import BaseModel, ConfigDict, Field, TypeAdapter, ValidationError, create_model

from localmotion.config.files import read_config_file
from localmotion.config.messages import RegistryUnion, format_validation_error, member_fields
from localmotion.control.controller import ControllerConfig
from localmotion.errors import ConfigError
from localmotion.hints import closest_match
from localmotion.interfaces import ScenarioConfig
from localmotion.plugins.registry import Registry, backends, controllers
from localmotion.plugins.registry import default_controller as registered_default

Model = TypeVar("Model", bound=BaseModel)
Resolved = TypeVar("Resolved")

RUN_KEYS = ("scenario", "controller", "seed")
MAX_SEED = 2**31 - 1  # seeds are passed on to SUMO, whose seed is a 32-bit integer


@dataclass(frozen=True)
class RunConfig:
    """A validated run: which scenario, which controller, which seed."""

    scenario: ScenarioConfig
    controller: ControllerConfig
    seed: int = 0


def seed_field(description: str) -> Any:
    """The type of an episode seed: an integer in [0, MAX_SEED]."""
    return Annotated[int, Field(ge=0, le=MAX_SEED, strict=True, description=description)]


@functools.lru_cache(maxsize=8)
def registry_union(registry: Registry) -> Any:
    """The discriminated union (on `type`) of every config model `registry` holds."""
    models = tuple(entry.config for entry in registry)
    if not models:
        raise ConfigError(f"no {registry.kind} is installed")
    return Annotated[Union[models], Field(discriminator="type"), RegistryUnion(registry)]  # noqa: UP007 (a runtime tuple)


@functools.lru_cache(maxsize=8)
def _adapter(registry: Registry) -> TypeAdapter[Any]:
    return TypeAdapter(registry_union(registry))


@functools.lru_cache(maxsize=8)
def _run_model(scenarios: Registry, controls: Registry) -> type[BaseModel]:
    return create_model(
        "RunFile",
        __config__=ConfigDict(extra="forbid", frozen=True),
        scenario=(registry_union(scenarios), Field(description="The scenario, by backend.")),
        controller=(registry_union(controls), Field(description="The controller.")),
        seed=(seed_field("Episode seed."), 0),
    )


def is_run_mapping(data: Mapping[str, Any]) -> bool:
    """Whether `data` is a run mapping (else a bare scenario): it has a run key, or it has no
    `type` and a key that looks like a misspelt run key."""
    if any(key in data for key in RUN_KEYS):
        return True
    return "type" not in data and any(closest_match(str(key), RUN_KEYS) for key in data)


def run_mapping(data: Mapping[str, Any]) -> dict[str, Any]:
    """A run mapping: a copy of `data` if it is one, else `data` as the bare scenario."""
    copied = copy.deepcopy(dict(data))
    return copied if is_run_mapping(copied) else {"scenario": copied}


@dataclass(frozen=True)
class Retyped:
    """A section an override gave another `type`, and what became of its keys."""

    section: str  # its dotted path, e.g. "scenario.vehicle"
    type: str  # the type it now has
    kept: tuple[str, ...]  # the keys the new type has too, sorted
    dropped: tuple[str, ...]  # the keys it lacks, left out, sorted

    def note(self) -> str:
        """What became of the section's keys, in a sentence."""
        kept = f"it keeps {', '.join(self.kept)}; " if self.kept else ""
        lacked = ", ".join(self.dropped)
        return f"{self.section} is now {self.type}: {kept}{self.type} has no {lacked}, not used"


Assignment = tuple[list[str], Any, str]
"""A field to set: its key's parts from the run mapping's top, the value, and how the user
wrote it (for messages)."""


def with_overrides(
    data: Mapping[str, Any], overrides: Sequence[str]
) -> tuple[dict[str, Any], list[Retyped]]:
    """`apply_overrides`, and the sections the overrides gave another type that left keys
    out (`--controller NAME` is `controller.type=NAME`)."""
    return assign(run_mapping(data), _parsed(overrides))


def apply_overrides(data: Mapping[str, Any], overrides: Sequence[str]) -> dict[str, Any]:
    """Set `dotted.key=value` overrides (values parsed as YAML) on a copy of a run mapping.

    Keys without a `scenario.`, `controller.` or `seed` prefix address the controller. A
    section an override gives another `type` keeps only the keys that type has too, whatever
    the order of the overrides; a type no model has is left to the validation to report.
    """
    return with_overrides(data, overrides)[0]


def assign(
    data: dict[str, Any], assignments: Sequence[Assignment]
) -> tuple[dict[str, Any], list[Retyped]]:
    """`data` (a run mapping, changed in place) with `assignments` made, each section given
    another `type` first cut down to the keys that type has too; and those sections that
    left keys out."""
    retyped = _retyped(data, assignments)
    for parts, value, given in assignments:
        node = data
        for part in parts[:-1]:
            child = node.setdefault(part, {})
            if not isinstance(child, dict):
                raise ConfigError(f"{given}: '{part}' is not a section")
            node = child
        node[parts[-1]] = value
    return data, retyped


def _retyped(data: dict[str, Any], assignments: Sequence[Assignment]) -> list[Retyped]:
    """Each section of `data` an assignment gives another type cut down, in place; those of
    them that left keys out."""
    root = _run_model(backends(), controllers())
    retyped: list[Retyped] = []
    for parts, value, _ in assignments:
        section = _section_at(data, parts[:-1])
        if parts[-1] != "type" or section is None or section.get("type") == value:
            continue
        fields = member_fields(root, parts[:-1], data, value)
        if fields is None:
            continue
        kept = tuple(sorted(k for k in section if k in fields and k != "type"))
        dropped = tuple(sorted(k for k in section if k not in fields))
        for key in dropped:
            del section[key]
        if dropped:
            retyped.append(Retyped(".".join(parts[:-1]), str(value), kept, dropped))
    return retyped


def _parsed(overrides: Sequence[str]) -> list[Assignment]:
    """Each `key=value` override as an assignment (its key prefixed `controller.` where it
    names no run key, its value parsed as YAML)."""
    parsed = []
    for item in overrides:
        key, sep, raw = item.partition("=")
        if not sep or not key.strip():
            raise ConfigError(f"--set '{item}': expected key=value, e.g. controller.lookahead_m=2")
        parts = key.strip().split(".")
        if parts[0] not in RUN_KEYS:
            parts.insert(0, "controller")
        try:
            value = yaml.safe_load(raw)
        except yaml.YAMLError:
            value = raw
        parsed.append((parts, value, f"--set '{item}'"))
    return parsed


def _section_at(data: dict[str, Any], parts: Sequence[str]) -> dict[str, Any] | None:
    """The mapping at the dotted path `parts` of `data`, if there is one."""
    node: Any = data
    for part in parts:
        node = node.get(part) if isinstance(node, dict) else None
    return node if isinstance(node, dict) else None


def validate_plugin_config(
    data: Any, registry: Registry, loc: str, context: Mapping[str, Any] | None = None
) -> BaseModel:
    """Validate `data` against the model of the registered entry its `type` names."""
    adapter, shown = _adapter(registry), registry_union(registry)
    return _validated(
        lambda: adapter.validate_python(data, context=dict(context or {})), data, shown, loc
    )


def _validated(validate: Callable[[], Model], data: Any, shown: Any, loc: str) -> Model:
    """`validate()` (of `data`), a failure as a one-line `ConfigError` located at `loc` (in
    terms of `shown`, the model or type validated), a boolean given for a number refused."""
    try:
        validated = validate()
    except ValidationError as exc:
        raise ConfigError(format_validation_error(exc, shown, loc).lstrip(".")) from None
    refuse_booleans_as_numbers(validated, data, loc)
    return validated


def refuse_booleans_as_numbers(model: BaseModel, data: Any, loc: str) -> None:
    """A `ConfigError` for a `true`/`false` given to a number field of `model` (validated
    from `data`), which pydantic would take as 1 or 0; nested models are checked too."""
    if not isinstance(data, Mapping):
        return
    for name, value in data.items():
        field = type(model).model_fields.get(name)
        if field is None:
            continue
        where = f"{loc}.{name}" if loc else str(name)
        if isinstance(value, bool) and _is_number(field.annotation):
            raise ConfigError(f"{where}: expected a number, got the boolean {str(value).lower()}")
        nested = getattr(model, name, None)
        if isinstance(nested, BaseModel):
            refuse_booleans_as_numbers(nested, value, where)


def _is_number(annotation: Any) -> bool:
    """Whether a field's type takes numbers and not booleans (through Optional, Annotated)."""
    if annotation in (int, float):
        return True
    args = get_args(annotation)
    if get_origin(annotation) is Annotated:
        return _is_number(args[0])
    if get_origin(annotation) in (Union, UnionType):
        return bool not in args and any(_is_number(arg) for arg in args)
    return False


def check_inputs(scenario: ScenarioConfig, loc: str) -> None:
    """Run the scenario's own input checks (files read, paths built, nets parsed); an error
    is located at `loc` (`scenario`, `scenarios[2]`…)."""
    try:
        scenario.check_inputs()
    except ConfigError as exc:
        message = str(exc)
        field = message.partition(": ")[0].split(".")[0]
        joined = f"{loc}.{message}" if field in type(scenario).model_fields else f"{loc}: {message}"
        raise ConfigError(joined) from None


def check_speed(controller: ControllerConfig, scenario: ScenarioConfig, where: str = "") -> None:
    """The controller's cruise speed (its declared `speed_field`) within the vehicle's top
    speed; `where` prefixes the message (e.g. which benchmark entries)."""
    field = controllers().get(controller.type).speed_field
    top = scenario.top_speed()
    speed = getattr(controller, field, None) if field is not None else None
    if top is None or not isinstance(speed, int | float) or speed <= top[1]:
        return
    raise ConfigError(
        f"{where}controller.{field}: {speed:g} m/s is above the vehicle's top speed "
        f"(scenario.{top[0]} = {top[1]:g} m/s)"
    )


def load_run(
    data: Mapping[str, Any],
    base_dir: FilePath | None = None,
    default_controller: str | None = None,
) -> RunConfig:
    """Validate a run mapping (or a bare scenario mapping) into a `RunConfig`.

    Without a `controller.type`, the controller is `default_controller`, or else the
    registered controller that declares `is_default`.
    """
    data = run_mapping(data)
    controller = data.get("controller")
    if controller is None:
        data["controller"] = controller = {}
    if isinstance(controller, dict) and "type" not in controller:
        controller["type"] = default_controller or registered_default().name
    model = _run_model(backends(), controllers())
    context = {"base_dir": base_dir} if base_dir is not None else {}
    run = _validated(lambda: model.model_validate(data, context=context), data, model, "")
    check_speed(run.controller, run.scenario)
    return RunConfig(run.scenario, run.controller, run.seed)


def validate_file_model(model: type[Model], data: Any) -> Model:
    """`model` validated from a file's top-level mapping, or a `ConfigError` naming the
    fields (top-level keys as they are written, without a leading dot)."""
    return _validated(lambda: model.model_validate(data), data, model, "")


def load_resolved(
    file: FilePath, resolve: Callable[[dict[str, Any], FilePath, str], Resolved]
) -> Resolved:
    """Read `file` and `resolve(data, its folder, its stem)`; an error names the file."""
    data = read_config_file(file)
    try:
        return resolve(data, file.parent.resolve(), file.stem)
    except ConfigError as exc:
        raise ConfigError(f"{file}: {exc}") from None
