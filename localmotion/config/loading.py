"""Run files (YAML or TOML) validated against the registered controllers' and backends' models.

A run file holds `scenario:` (a backend scenario, selected by its `type`), `controller:`
(selected by its `type`) and optionally `seed:`. A file without `scenario:` is a bare scenario.
Every error is one line naming the field path, the bad value and what is allowed.
"""

from __future__ import annotations

import tomllib
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path as FilePath
from typing import Any, get_args

import yaml
from pydantic import BaseModel, ValidationError

from localmotion.control.controller import ControllerConfig
from localmotion.errors import ConfigError
from localmotion.hints import did_you_mean
from localmotion.interfaces import ScenarioConfig
from localmotion.plugins.registry import (
    Registry,
    UnknownNameError,
    backends,
    controllers,
)
from localmotion.plugins.registry import default_controller as registered_default

RUN_KEYS = ("scenario", "controller", "seed")


@dataclass(frozen=True)
class RunConfig:
    """A validated run: which scenario, which controller, which seed."""

    scenario: ScenarioConfig
    controller: ControllerConfig
    seed: int = 0


def read_config_file(file: FilePath) -> dict[str, Any]:
    """A YAML (.yaml/.yml) or TOML (.toml) file as a mapping."""
    if not file.is_file():
        raise ConfigError(f"{file}: no such file")
    text = file.read_text()
    try:
        if file.suffix.lower() == ".toml":
            data: Any = tomllib.loads(text)
        elif file.suffix.lower() in {".yaml", ".yml"}:
            data = yaml.safe_load(text)
        else:
            raise ConfigError(
                f"{file}: unknown config format '{file.suffix}'; use .yaml, .yml or .toml"
            )
    except (yaml.YAMLError, tomllib.TOMLDecodeError) as exc:
        first_line = str(exc).strip().splitlines()[0]
        raise ConfigError(
            f"{file}: not valid {file.suffix.lstrip('.').upper()}: {first_line}"
        ) from None
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(
            f"{file}: expected a mapping of keys at the top, got {type(data).__name__}"
        )
    return data


def run_mapping(data: Mapping[str, Any]) -> dict[str, Any]:
    """A run mapping: `data` itself if it has `scenario:`, else `data` as the bare scenario."""
    return _deep_copy(data) if "scenario" in data else {"scenario": _deep_copy(data)}


def switch_controller(data: Mapping[str, Any], name: str) -> tuple[dict[str, Any], list[str]]:
    """The run mapping with controller `name`, keeping the file's controller keys that the
    new controller also has; returns it and the keys dropped."""
    result = run_mapping(data)
    section = dict(result.get("controller") or {})
    if section.get("type", name) == name:
        result["controller"] = {**section, "type": name}
        return result, []
    fields = controllers().get(name).config.model_fields
    kept = {k: v for k, v in section.items() if k in fields and k != "type"}
    result["controller"] = {**kept, "type": name}
    return result, sorted(k for k in section if k not in fields)


def apply_overrides(data: Mapping[str, Any], overrides: list[str]) -> dict[str, Any]:
    """Set `dotted.key=value` overrides (values parsed as YAML) on a copy of a run mapping.

    Keys without a `scenario.`, `controller.` or `seed` prefix address the controller.
    """
    result = run_mapping(data)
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
        node = result
        for part in parts[:-1]:
            child = node.setdefault(part, {})
            if not isinstance(child, dict):
                raise ConfigError(f"--set '{item}': '{part}' is not a section")
            node = child
        node[parts[-1]] = value
    return result


def _deep_copy(data: Mapping[str, Any]) -> dict[str, Any]:
    return {k: _deep_copy(v) if isinstance(v, Mapping) else v for k, v in data.items()}


def validate_plugin_config(
    data: Any, registry: Registry, loc: str, context: Mapping[str, Any] | None = None
) -> BaseModel:
    """Validate `data` against the model of the registered entry its `type` names."""
    if not isinstance(data, Mapping):
        raise ConfigError(f"{loc}: expected a mapping with a 'type' key, got {data!r}")
    name = data.get("type")
    if name is None:
        raise ConfigError(
            f"{loc}.type: missing; installed {registry.kind}s: {', '.join(registry.names())}"
        )
    try:
        model = registry.get(str(name)).config
    except UnknownNameError as exc:
        raise ConfigError(f"{loc}.type: {exc}") from None
    try:
        return model.model_validate(dict(data), context=dict(context or {}))
    except ValidationError as exc:
        raise ConfigError(format_validation_error(exc, model, loc)) from None


def format_validation_error(exc: ValidationError, model: type[BaseModel], loc: str) -> str:
    """The first validation error as one line: `field.path: problem (got value)`."""
    err = exc.errors()[0]
    target, parts = _walk(model, err["loc"])
    path = ".".join([loc, *parts])
    if err["type"] == "extra_forbidden":
        allowed = sorted(getattr(target, "model_fields", {}))
        key = str(err["loc"][-1])
        return f"{path}: unknown key.{did_you_mean(key, allowed)} Allowed: {', '.join(allowed)}"
    if err["type"] == "union_tag_invalid":
        tag, expected = str(err["ctx"]["tag"]), _quoted(str(err["ctx"]["expected_tags"]))
        return (
            f"{path}.type: unknown type '{tag}'.{did_you_mean(tag, expected)} "
            f"Allowed: {', '.join(expected)}"
        )
    message = err["msg"].removeprefix("Value error, ")
    if err["type"].startswith(("missing", "union_tag")):
        return f"{path}: {message}"
    return f"{path}: {message} (got {err['input']!r})"


def _quoted(listing: str) -> list[str]:
    """["a", "b"] from pydantic's "'a', 'b'"."""
    return [part.strip().strip("'") for part in listing.split(",")]


def _walk(model: type[BaseModel], loc: tuple[Any, ...]) -> tuple[Any, list[str]]:
    """Follow an error location through nested models, dropping union tags from the path.

    Returns the model holding the location's last part and the parts to show.
    """
    current: Any = model
    parts: list[str] = []
    pending: list[type[BaseModel]] = []  # members of a tagged union awaiting their tag
    for k, part in enumerate(loc):
        if pending:
            current = next((m for m in pending if _tag(m) == part), current)
            pending = []
            continue
        parts.append(str(part))
        fields = getattr(current, "model_fields", None)
        if k == len(loc) - 1 or fields is None or part not in fields:
            continue  # the last part, a list index, or an unknown key
        members = _models_in(fields[part].annotation)
        if len(members) > 1:
            pending = members
        elif members:
            current = members[0]
    return current, parts


def _tag(model: type[BaseModel]) -> Any:
    field = model.model_fields.get("type")
    return field.default if field is not None else None


def _models_in(annotation: Any) -> list[type[BaseModel]]:
    """The pydantic models an annotation can hold (through Optional, unions, lists)."""
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return [annotation]
    found: list[type[BaseModel]] = []
    for arg in get_args(annotation):
        found.extend(m for m in _models_in(arg) if m not in found)
    return found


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
    unknown = [k for k in data if k not in RUN_KEYS]
    if unknown:
        hint = did_you_mean(unknown[0], RUN_KEYS)
        raise ConfigError(f"{unknown[0]}: unknown key.{hint} Allowed: {', '.join(RUN_KEYS)}")
    context = {"base_dir": base_dir} if base_dir is not None else {}
    controller_data = dict(data.get("controller") or {})
    if "type" not in controller_data:
        controller_data["type"] = default_controller or registered_default().name
    scenario = validate_plugin_config(data["scenario"], backends(), "scenario", context)
    controller = validate_plugin_config(controller_data, controllers(), "controller", context)
    seed = data.get("seed", 0)
    if not isinstance(seed, int) or isinstance(seed, bool):
        raise ConfigError(f"seed: must be an integer (got {seed!r})")
    assert isinstance(scenario, ScenarioConfig) and isinstance(controller, ControllerConfig)
    return RunConfig(scenario, controller, seed)
