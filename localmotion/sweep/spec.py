"""Benchmark files: controllers (with parameter grids) x scenarios x seeds, resolved to episodes.

A benchmark file (YAML or TOML) looks like::

    name: lookahead-study            # optional; default: the file's stem
    controllers:
      - pure_pursuit                 # a registered name ...
      - type: adaptive_pure_pursuit  # ... or a config; a list value is a parameter grid
        lookahead_m: [0.5, 1.0]
        name: adaptive               # optional label
    scenarios:
      - lesson                       # a built-in kinematic scenario ...
      - my_scenario.yaml             # ... a scenario or run file (its scenario part),
      - {file: road.yaml, name: road}  #     relative to this file ...
      - type: kinematic              # ... or an inline scenario (optional `name`)
        path: {type: circle, radius_m: 3}
    seeds: [0, 1, 2]
    speeds_mps: [1.0, 2.0]           # optional: sets each controller's speed field
    perturbation: {lateral_std_m: 0.1, yaw_std_rad: 0.05}  # optional, for backends that have it

A list value of a controller field is a grid (one controller per value; several grids give
their product); a field whose type is itself a list takes the list as its value. Scenarios of
an optional backend that is not installed are skipped with a message. Everything is validated
before any episode runs; every error is a one-line `ConfigError`.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from pathlib import Path as FilePath
from typing import Any, get_args, get_origin

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from localmotion.config.files import read_config_file
from localmotion.config.loading import (
    ConfigError,
    check_inputs,
    check_speed,
    seed_field,
    validate_plugin_config,
)
from localmotion.config.messages import format_validation_error
from localmotion.plugins import backends, controllers
from localmotion.plugins.registry import UnknownNameError
from localmotion.run.log import json_safe
from localmotion.run.scenarios import scenario_ref
from localmotion.sweep.episodes import EpisodeSpec, episode_key, file_digests

MAX_EPISODES = 100_000

Entry = str | dict[str, Any]


class BenchmarkFile(BaseModel):
    """The top level of a benchmark file."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    name: str | None = Field(
        None,
        pattern=r"^[A-Za-z0-9_.-]+$",
        description="Benchmark name (output folder bench-<name>); default: the file's stem.",
    )
    controllers: list[Any] = Field(
        min_length=1, description="Controller names or configs; list values are grids."
    )
    scenarios: list[Any] = Field(
        min_length=1, description="Built-in names, scenario/run files, or inline scenarios."
    )
    seeds: list[seed_field("An episode seed.")] = Field(  # type: ignore[valid-type]
        [0], min_length=1, description="Episode seeds."
    )
    speeds_mps: list[float] | None = Field(
        None, min_length=1, description="Speeds set on each controller's speed field [m/s]."
    )
    perturbation: dict[str, Any] | None = Field(
        None, description="Seeded initial perturbation for scenarios of backends that have one."
    )


@dataclass(frozen=True)
class BenchmarkPlan:
    """A validated benchmark: its episodes in matrix order, labels, and what was skipped."""

    name: str
    episodes: tuple[EpisodeSpec, ...]
    controllers: tuple[str, ...]  # controller labels, in file order
    scenarios: tuple[str, ...]  # scenario labels, in file order
    seeds: tuple[int, ...]
    skipped: tuple[str, ...] = ()  # one message per scenario that cannot run here
    notes: tuple[str, ...] = ()  # how the benchmark-wide settings applied

    def to_json(self) -> dict[str, Any]:
        """What `benchmark.json` in the output folder holds."""
        return {
            "name": self.name,
            "controllers": list(self.controllers),
            "scenarios": list(self.scenarios),
            "seeds": list(self.seeds),
            "skipped": list(self.skipped),
            "notes": list(self.notes),
            "episodes": [spec.key for spec in self.episodes],
        }


@dataclass(frozen=True)
class _Resolved:
    label: str
    config: BaseModel


DEFAULT_SCENARIOS = ("lesson", "figure_eight", "s_curve", "hairpin")  # built-in scenario names


def default_suite() -> dict[str, Any]:
    """The built-in suite as a benchmark mapping: every controller that ships with localmotion
    x four built-in scenarios x 3 seeds, with a seeded initial perturbation."""
    return {
        "name": "default",
        "controllers": [entry.name for entry in controllers().builtin()],
        "scenarios": list(DEFAULT_SCENARIOS),
        "seeds": [0, 1, 2],
        "perturbation": {"lateral_std_m": 0.15, "yaw_std_rad": 0.05},
    }


def default_plan() -> BenchmarkPlan:
    """The built-in suite (`default_suite`), resolved."""
    return resolve_benchmark(default_suite(), FilePath.cwd(), "default")


def load_benchmark(file: FilePath) -> BenchmarkPlan:
    """Read, validate and resolve a benchmark file."""
    data = read_config_file(file)
    try:
        return resolve_benchmark(data, file.parent.resolve(), file.stem)
    except ConfigError as exc:
        raise ConfigError(f"{file}: {exc}") from None


def resolve_benchmark(data: dict[str, Any], base_dir: FilePath, default_name: str) -> BenchmarkPlan:
    """Validate a benchmark mapping and expand it into episodes (no episode runs)."""
    try:
        bench = BenchmarkFile.model_validate(data)
    except ValidationError as exc:
        raise ConfigError(format_validation_error(exc, BenchmarkFile, "").lstrip(".")) from None
    _no_repeats(bench.seeds, "seeds")
    if bench.speeds_mps is not None:
        _no_repeats(bench.speeds_mps, "speeds_mps")
        if any(speed <= 0 for speed in bench.speeds_mps):
            raise ConfigError(f"speeds_mps: every speed must be > 0 (got {bench.speeds_mps})")
    ctrl = [
        variant
        for index, entry in enumerate(bench.controllers)
        for variant in _controller_variants(entry, index, bench.speeds_mps)
    ]
    _unique_labels(ctrl, "controllers")
    scen: list[_Resolved] = []
    skipped: list[str] = []
    notes: list[str] = []
    for index, entry in enumerate(bench.scenarios):
        resolved = _scenario(entry, index, base_dir, bench.perturbation, skipped, notes)
        if resolved is not None:
            scen.append(resolved)
    if not scen:
        raise ConfigError(f"no scenario can run here: {'; '.join(skipped)}")
    _unique_labels(scen, "scenarios")
    count = len(ctrl) * len(scen) * len(bench.seeds)
    if count > MAX_EPISODES:
        raise ConfigError(f"the matrix has {count} episodes; the limit is {MAX_EPISODES}")
    episodes = _episodes(ctrl, scen, bench.seeds)
    return BenchmarkPlan(
        name=bench.name or default_name,
        episodes=tuple(episodes),
        controllers=tuple(c.label for c in ctrl),
        scenarios=tuple(s.label for s in scen),
        seeds=tuple(bench.seeds),
        skipped=tuple(skipped),
        notes=tuple(notes),
    )


def _episodes(ctrl: list[_Resolved], scen: list[_Resolved], seeds: list[int]) -> list[EpisodeSpec]:
    episodes: list[EpisodeSpec] = []
    owners: dict[str, str] = {}
    digests = {s.label: file_digests(s.config) for s in scen}
    for scenario, controller in itertools.product(scen, ctrl):
        where = f"{controller.label} on {scenario.label}: "
        check_speed(controller.config, scenario.config, where)
    for scenario, controller, seed in itertools.product(scen, ctrl, seeds):
        c_json, s_json = json_safe(controller.config, "text"), json_safe(scenario.config, "text")
        files = digests[scenario.label]
        key = episode_key(c_json, s_json, seed, files)
        where = f"{controller.label} on {scenario.label}, seed {seed}"
        if key in owners:
            raise ConfigError(f"{where} is the same episode as {owners[key]}; list it once")
        owners[key] = where
        episodes.append(
            EpisodeSpec(
                key=key,
                controller_label=controller.label,
                scenario_label=scenario.label,
                seed=seed,
                backend=str(s_json["type"]),
                controller=c_json,
                scenario=s_json,
                files=files,
            )
        )
    return episodes


def _no_repeats(values: list[Any], loc: str) -> None:
    repeated = sorted({v for v in values if values.count(v) > 1})
    if repeated:
        raise ConfigError(f"{loc}: repeated value(s) {', '.join(map(str, repeated))}")


def _unique_labels(items: list[_Resolved], loc: str) -> None:
    labels = [item.label for item in items]
    repeated = sorted({label for label in labels if labels.count(label) > 1})
    if repeated:
        raise ConfigError(
            f"{loc}: two entries are both called '{repeated[0]}'; give one a different `name`"
        )


def _check_entry(entry: Any, loc: str, names: str) -> None:
    if not isinstance(entry, str | dict):
        raise ConfigError(f"{loc}: expected {names} or a mapping with 'type' (got {entry!r})")


def _takes_sequence(annotation: Any) -> bool:
    """Whether a field's type accepts a list (then a list value is a value, not a grid)."""
    if get_origin(annotation) in (list, tuple, set, frozenset):
        return True
    return any(_takes_sequence(arg) for arg in get_args(annotation))


def _format_value(value: Any) -> str:
    return f"{value:g}" if isinstance(value, float) else str(value)


def _controller_variants(entry: Entry, index: int, speeds: list[float] | None) -> list[_Resolved]:
    loc = f"controllers[{index}]"
    _check_entry(entry, loc, "a controller name")
    data: dict[str, Any] = {"type": entry} if isinstance(entry, str) else dict(entry)
    name = data.pop("name", None)
    if name is not None and not isinstance(name, str):
        raise ConfigError(f"{loc}.name: must be a string (got {name!r})")
    kind = data.get("type")
    if not isinstance(kind, str):
        raise ConfigError(
            f"{loc}.type: expected one controller name (got {kind!r}); "
            f"installed controllers: {', '.join(controllers().names())}"
        )
    try:
        model = controllers().get(kind).config
    except UnknownNameError as exc:
        raise ConfigError(f"{loc}.type: {exc}") from None
    if speeds is not None:
        field_name = controllers().get(kind).speed_field
        if field_name is None:
            raise ConfigError(
                f"speeds_mps: controller '{kind}' ({loc}) has no speed field (it declares no "
                "`speed_field`); drop speeds_mps or list it elsewhere"
            )
        if field_name in data:
            raise ConfigError(
                f"{loc}.{field_name}: also set by speeds_mps; give the speed in one place"
            )
        data[field_name] = list(speeds)
    axes = {}
    for key, value in data.items():
        known = model.model_fields.get(key)
        if isinstance(value, list) and known is not None and not _takes_sequence(known.annotation):
            if not value:
                raise ConfigError(f"{loc}.{key}: empty grid; give one or more values")
            _no_repeats(value, f"{loc}.{key}")
            axes[key] = value
    variants = []
    for combo in itertools.product(*axes.values()):
        values = dict(zip(axes, combo, strict=True))
        config = validate_plugin_config({**data, **values}, controllers(), loc)
        _round_trips(config, loc)
        shown = [f"{k}={_format_value(v)}" for k, v in values.items() if len(axes[k]) > 1]
        label = (name or kind) + (f"({', '.join(shown)})" if shown else "")
        variants.append(_Resolved(label, config))
    return variants


def _round_trips(config: BaseModel, loc: str) -> None:
    """Workers rebuild configs from JSON; refuse one that would come back different."""
    try:
        same = type(config).model_validate(json_safe(config, "text")) == config
    except ValidationError:
        same = False
    if not same:
        raise ConfigError(f"{loc}: the config does not survive a JSON round trip: {config!r}")


def _scenario_entry(
    entry: Entry, index: int, base_dir: FilePath
) -> tuple[str, dict[str, Any], FilePath]:
    """(label, scenario mapping, folder its relative paths start from)."""
    loc = f"scenarios[{index}]"
    _check_entry(entry, loc, "a built-in scenario name, a file")
    if isinstance(entry, dict) and "type" not in entry and "file" in entry:
        extra = sorted(set(entry) - {"file", "name"})
        if extra:
            raise ConfigError(f"{loc}.{extra[0]}: unknown key. Allowed with 'file': file, name")
        label, data, folder = _scenario_entry(str(entry["file"]), index, base_dir)
        return str(entry.get("name") or label), data, folder
    if isinstance(entry, dict):
        data = dict(entry)
        name = data.pop("name", None)
        return str(name or f"{data.get('type')}_{index}"), data, base_dir
    try:
        label, data, folder = scenario_ref(entry, base_dir)
    except ConfigError as exc:
        raise ConfigError(f"{loc}: {exc}") from None
    return label, data["scenario"], folder or base_dir


def _unavailable(kind: str) -> str | None:
    """Why backend `kind` cannot run here (a module it requires is missing), or None."""
    if kind not in backends():
        return None  # validating the scenario reports the unknown name
    missing = backends().get(kind).missing()
    return None if missing is None else str(missing)


def _scenario(
    entry: Entry,
    index: int,
    base_dir: FilePath,
    perturbation: dict[str, Any] | None,
    skipped: list[str],
    notes: list[str],
) -> _Resolved | None:
    loc = f"scenarios[{index}]"
    label, data, folder = _scenario_entry(entry, index, base_dir)
    kind = str(data.get("type"))
    reason = _unavailable(kind)
    if reason is not None:
        skipped.append(f"scenario '{label}' skipped: {reason}")
        return None
    if perturbation is not None and kind in backends():
        if "perturbation" in backends().get(kind).config.model_fields:
            data = {"perturbation": perturbation, **data}
        else:
            notes.append(f"perturbation does not apply to '{label}' (backend '{kind}')")
    config = validate_plugin_config(data, backends(), loc, {"base_dir": folder})
    _round_trips(config, loc)
    check_inputs(config, loc)
    return _Resolved(label, config)
