"""Benchmark files: controllers (with parameter grids) x scenarios x seeds, resolved to episodes.

A benchmark file (YAML or TOML) looks like::

    name: lookahead-study            # optional; default: the file's stem
    controllers:
      - pure_pursuit                 # a registered name ...
      - type: adaptive_pure_pursuit  # ... or a config; a list value is a parameter grid
        lookahead_m: [0.5, 1.0]
        name: adaptive               # optional label
      - sumo_driver                  # SUMO's own driver as the baseline (SUMO scenarios only)
    scenarios:
      - lesson                       # a built-in kinematic scenario ...
      - my_scenario.yaml             # ... a scenario or run file (its scenario part),
      - {file: road.yaml, name: road, seeds: [0]}  # relative to this file (own seeds) ...
      - {file: road.yaml, name: car, set: {ego.max_speed_mps: 20}}  # ... fields set as --set
      - type: kinematic              # ... or an inline scenario (optional `name`)
        path: {type: circle, radius_m: 3}
    seeds: [0, 1, 2]
    speeds_mps: [1.0, 2.0]           # optional: sets each controller's speed field
    perturbation: {lateral_std_m: 0.1, yaw_std_rad: 0.05}  # optional, for backends that have it

A list value of a controller field is a grid (one controller per value; several grids give
their product); a field whose type is itself a list takes the list as its value. The entry
`sumo_driver` runs every scenario with `ego_driver: sumo` (same routes, departures, traffic);
the report compares each controller with it. A controller
whose entry sets no speed (and no `speeds_mps`) drives each scenario at the scenario's cruise
speed where the scenario declares one (`ScenarioConfig.cruise_speed_mps`, e.g. a SUMO route's
speed limit). Scenarios of an optional backend that is not installed are skipped with a
message. Everything is validated before any episode runs; every error is a one-line
`ConfigError`. The episodes are never all built at once: `BenchmarkPlan.episodes` makes each
one when asked, so a plan of any size costs memory in proportion to its controllers and
scenarios only.
"""

from __future__ import annotations

import copy
import itertools
import json
import math
from collections import Counter
from dataclasses import dataclass
from pathlib import Path as FilePath
from typing import Any, get_args, get_origin

from pydantic import BaseModel, ConfigDict, Field, TypeAdapter, ValidationError

from localmotion.config.loading import (
    ConfigError,
    Retyped,
    assign,
    check_inputs,
    check_speed,
    load_resolved,
    seed_field,
    validate_file_model,
    validate_plugin_config,
)
from localmotion.config.speeds import LANE_LIMITS, unset_speed_field
from localmotion.errors import LocalmotionError, clipped
from localmotion.plugins import backends, controllers
from localmotion.plugins.registry import UnknownNameError, default_controller
from localmotion.run.log import json_safe
from localmotion.run.scenarios import BUNDLED_ROOT, bundled_sumo_scenarios, scenario_ref
from localmotion.sweep.episodes import file_digests
from localmotion.sweep.matrix import (
    SUMO_DRIVER,
    EpisodeMatrix,
    PlannedController,
    PlannedScenario,
    own_driver_fields,
)

Entry = str | dict[str, Any]
# A plan holds each controller variant (a validated config), so grids are counted before they
# are expanded and refused beyond MAX_CONTROLLERS; episodes are built on demand, up to
# MAX_EPISODES (the run's ledger keeps a byte for each).
MAX_CONTROLLERS = 10_000
MAX_EPISODES = 10_000_000
# Labels are written verbatim into summary.csv, report.md and figure file names.
MAX_LABEL_CHARS = 120
UNSAFE_LABEL_CHARS = "<>|`\\"  # raw HTML, a Markdown table's cell separator, code, escapes
FORMULA_STARTS = ("=", "+", "-", "@")  # a CSV cell starting so is a formula to a spreadsheet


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
    """A validated benchmark: its episodes (built on demand) in matrix order, labels, and what
    was skipped."""

    name: str
    episodes: EpisodeMatrix
    seeds: tuple[int, ...]  # the benchmark's seeds (a scenario entry may give its own)
    skipped: tuple[str, ...] = ()  # one message per scenario that cannot run here
    notes: tuple[str, ...] = ()  # how the benchmark-wide settings applied

    @property
    def controllers(self) -> tuple[str, ...]:
        """Controller labels, in file order."""
        return tuple(c.label for c in self.episodes.controllers)

    @property
    def scenarios(self) -> tuple[str, ...]:
        """Scenario labels, in file order."""
        return tuple(s.label for s in self.episodes.scenarios)

    def target_speeds(self) -> dict[tuple[str, str], float | None]:
        """(scenario, controller) -> the speed the controller is set to there [m/s], None
        for a controller without a speed field and for SUMO's own driver."""
        speeds: dict[tuple[str, str], float | None] = {}
        for s, scenario in enumerate(self.episodes.scenarios):
            for c, controller in enumerate(self.episodes.controllers):
                field_name = controllers().get(controller.config.type).speed_field
                config = self.episodes.cell(s, c)
                value = (
                    getattr(config, field_name) if field_name and not controller.baseline else None
                )
                speeds[scenario.label, controller.label] = value
        return speeds

    def to_json(self) -> dict[str, Any]:
        """What `benchmark.json` in the output folder holds."""
        return {
            "name": self.name,
            "episodes": len(self.episodes),
            "controllers": [
                {
                    "label": c.label,
                    "config": json_safe(c.config, "text"),
                    "follows_cruise_speed": c.follows,
                }
                for c in self.episodes.controllers
            ],
            "scenarios": [
                {
                    "label": s.label,
                    "config": json_safe(s.config, "text"),
                    "seeds": list(s.seeds),
                    "cruise_speed_mps": s.cruise_speed_mps,
                    "files": s.files,
                }
                for s in self.episodes.scenarios
            ],
            "seeds": list(self.seeds),
            "skipped": list(self.skipped),
            "notes": list(self.notes),
        }


DEFAULT_SCENARIOS = ("lesson", "figure_eight", "s_curve", "hairpin")  # built-in kinematic
DEFAULT_SUMO_SEEDS = [0, 1]  # two traffic seeds per bundled SUMO road: the fewest for a test
# Bundled networks with a benchmark of their own, left out of the default suite: the city's is
# built on the user's machine and its sweep takes many minutes (examples/luxembourg-bench.yaml).
OWN_BENCHMARK_FOLDERS = frozenset({"luxembourg"})


def default_suite() -> dict[str, Any]:
    """The built-in suite as a benchmark mapping (paths relative to `BUNDLED_ROOT`): the
    built-in controllers on four kinematic shapes (3 seeds, seeded start perturbation) and on
    the bundled SUMO scenarios but the city (two traffic seeds, each controller at the road's
    speed)."""
    sumo = [
        {"file": path.relative_to(BUNDLED_ROOT).as_posix(), "seeds": list(DEFAULT_SUMO_SEEDS)}
        for path in bundled_sumo_scenarios()
        if path.parent.name not in OWN_BENCHMARK_FOLDERS
    ]
    return {
        "name": "default",
        "controllers": [entry.name for entry in controllers().builtin()],
        "scenarios": [*DEFAULT_SCENARIOS, *sumo],
        "seeds": [0, 1, 2],
        "perturbation": {"lateral_std_m": 0.15, "yaw_std_rad": 0.05},
    }


def default_plan() -> BenchmarkPlan:
    """The built-in suite (`default_suite`), resolved."""
    return resolve_benchmark(default_suite(), BUNDLED_ROOT, "default")


def load_benchmark(file: FilePath) -> BenchmarkPlan:
    """Read, validate and resolve a benchmark file."""
    return load_resolved(file, resolve_benchmark)


def resolve_benchmark(data: dict[str, Any], base_dir: FilePath, default_name: str) -> BenchmarkPlan:
    """Validate a benchmark mapping and expand it into episodes (no episode runs)."""
    bench = validate_file_model(BenchmarkFile, data)
    _no_repeats(bench.seeds, "seeds")
    if bench.speeds_mps is not None:
        _no_repeats(bench.speeds_mps, "speeds_mps")
        if any(speed <= 0 for speed in bench.speeds_mps):
            raise ConfigError(f"speeds_mps: every speed must be > 0 (got {bench.speeds_mps})")
    speeds = bench.speeds_mps
    entries = bench.controllers
    grids = {k: _controller_grid(e, k, speeds) for k, e in enumerate(entries) if e != SUMO_DRIVER}
    _check_count(
        sum(g.count for g in grids.values()), MAX_CONTROLLERS, "controllers", "controllers"
    )
    ctrl = [
        variant
        for k in range(len(entries))
        for variant in (grids[k].variants() if k in grids else [_sumo_driver(k)])
    ]
    _unique_labels(ctrl, "controllers")
    scen: list[PlannedScenario] = []
    skipped: list[str] = []
    unperturbed: list[str] = []  # scenarios whose backend has no perturbation
    retyped: list[str] = []
    for index, entry in enumerate(bench.scenarios):
        found = _scenario_entry(entry, index, base_dir)
        retyped += [f"scenario '{found.label}': {r.note()}" for r in found.retyped]
        resolved = _scenario(found, index, bench, skipped, unperturbed)
        if resolved is not None:
            scen.append(resolved)
    notes = retyped + [
        f"perturbation does not apply to {', '.join(unperturbed)} (their backends have none)"
    ] * bool(unperturbed)
    if not scen:
        raise ConfigError(f"no scenario can run here: {'; '.join(skipped)}")
    _unique_labels(scen, "scenarios")
    if any(c.baseline for c in ctrl):
        _check_sumo_only(scen)
    episodes = EpisodeMatrix(tuple(ctrl), tuple(scen))
    _check_count(len(episodes), MAX_EPISODES, "episodes", "controllers x scenarios x seeds")
    _check_speeds(episodes)
    _check_distinct(episodes)
    notes += _cruise_notes(episodes)
    return BenchmarkPlan(
        name=bench.name or default_name,
        episodes=episodes,
        seeds=tuple(bench.seeds),
        skipped=tuple(skipped),
        notes=tuple(notes),
    )


def _sumo_driver(index: int) -> PlannedController:
    """The `sumo_driver` entry: SUMO's own driver, beside the default controller, whose
    commands it ignores (an episode needs a controller)."""
    chosen = {"type": default_controller().name}
    config = validate_plugin_config(chosen, controllers(), f"controllers[{index}]")
    return PlannedController(SUMO_DRIVER, config, baseline=True)


def _check_sumo_only(scenarios: list[PlannedScenario]) -> None:
    for scenario in scenarios:
        if not own_driver_fields(scenario.config):
            raise ConfigError(
                f"controllers: {SUMO_DRIVER} (SUMO's own driver) drives SUMO scenarios only; "
                f"scenario '{scenario.label}' is {scenario.json['type']!r}"
            )


def _dump(value: Any) -> str:
    """A hashable stand-in for a YAML or JSON value (mappings and lists included)."""
    return json.dumps(value, sort_keys=True, default=str)


def _check_distinct(episodes: EpisodeMatrix) -> None:
    """No two entries may give the same episode (same configs and seed): one would never run."""
    seen: dict[str, tuple[str, set[int]]] = {}
    for scenario in episodes.scenarios:
        text = _dump(scenario.json)
        if text in seen and seen[text][1] & set(scenario.seeds):
            seed = min(seen[text][1] & set(scenario.seeds))
            raise ConfigError(
                f"scenarios: '{scenario.label}' is the same scenario as '{seen[text][0]}' "
                f"(seed {seed} in both); list it once"
            )
        seen.setdefault(text, (scenario.label, set()))[1].update(scenario.seeds)
    own = [_dump({"driven_by_sumo": c.baseline, **c.json}) for c in episodes.controllers]
    if len(set(own)) < len(episodes.controllers):
        _same_controllers(episodes.controllers, own, "")
    for s, scenario in enumerate(episodes.scenarios):
        if scenario.cruise_speed_mps is None:
            continue  # every controller keeps its own config, checked above
        texts = [
            _dump({"driven_by_sumo": planned.baseline, **json_safe(episodes.cell(s, c), "text")})
            for c, planned in enumerate(episodes.controllers)
        ]
        _same_controllers(episodes.controllers, texts, f" on {scenario.label}")


def _check_speeds(episodes: EpisodeMatrix) -> None:
    """Every controller's speed on every scenario (its own, or the cruise speed it follows)
    within the scenario's vehicle's top speed."""
    for s, scenario in enumerate(episodes.scenarios):
        for c, controller in enumerate(episodes.controllers):
            where = f"{controller.label} on {scenario.label}: "
            check_speed(episodes.cell(s, c), scenario.config, where)  # type: ignore[arg-type]


def _same_controllers(
    controllers: tuple[PlannedController, ...], texts: list[str], where: str
) -> None:
    owners: dict[str, str] = {}
    for controller, text in zip(controllers, texts, strict=True):
        if text in owners:
            raise ConfigError(
                f"{controller.label}{where} is the same episode as {owners[text]}{where}; "
                "list it once"
            )
        owners[text] = controller.label


def _cruise_notes(episodes: EpisodeMatrix) -> list[str]:
    """One note naming the controllers that follow the scenarios' cruise speeds, if any."""
    followers = [c.label for c in episodes.controllers if c.follows is not None]
    speeds = [
        f"{s.label} {s.cruise_speed_mps:.3g} m/s"
        for s in episodes.scenarios
        if s.cruise_speed_mps is not None
    ]
    if not followers or not speeds:
        return []
    return [
        f"controllers without a set speed ({', '.join(followers)}) drive at each scenario's "
        f"cruise speed, a ceiling (the roads' top limit, at most the ego's top speed; "
        f"{LANE_LIMITS}): {', '.join(speeds)}"
    ]


def _no_repeats(values: list[Any], loc: str) -> None:
    """A `ConfigError` naming the values listed more than once (in linear time)."""
    counts = Counter(_dump(v) for v in values)
    repeated = sorted({v for v in values if counts[_dump(v)] > 1}, key=_dump)
    if repeated:
        raise ConfigError(f"{loc}: repeated value(s) {', '.join(map(str, repeated))}")


def _unique_labels(items: list[PlannedController] | list[PlannedScenario], loc: str) -> None:
    """Labels that are unique and safe to write: see `_check_label`."""
    labels = [item.label for item in items]
    for label in labels:
        _check_label(label, loc)
    repeated = sorted({label for label in labels if labels.count(label) > 1})
    if repeated:
        raise ConfigError(
            f"{loc}: two entries are both called '{repeated[0]}'; give one a different `name`"
        )


def _check_label(label: str, loc: str) -> None:
    """A label goes verbatim into CSV cells, Markdown tables and file names: at most
    MAX_LABEL_CHARS printable characters, none of `UNSAFE_LABEL_CHARS`, not starting like a
    spreadsheet formula."""
    problem = None
    if len(label) > MAX_LABEL_CHARS:
        problem = f"is {len(label)} characters long; at most {MAX_LABEL_CHARS} are allowed"
    elif not label.isprintable() or set(label) & set(UNSAFE_LABEL_CHARS):
        problem = f"holds a control character or one of {UNSAFE_LABEL_CHARS}"
    elif label.startswith(FORMULA_STARTS):
        problem = f"starts with {label[0]!r}, which a spreadsheet reads as a formula"
    if problem is not None:
        raise ConfigError(f"{loc}: the label {clipped(label)!r} {problem}; give it another `name`")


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


def _check_count(count: int, limit: int, what: str, where: str) -> None:
    """A `ConfigError` if `count` is above `limit`."""
    if count > limit:
        raise ConfigError(
            f"{where}: {count:,} {what} is more than the limit of {limit:,}; split the "
            "benchmark or use fewer grid values"
        )


@dataclass(frozen=True)
class _Grid:
    """A controller entry before its grid is expanded: its fields, and each grid's values."""

    loc: str
    name: str | None
    kind: str
    data: dict[str, Any]
    axes: dict[str, list[Any]]

    @property
    def count(self) -> int:
        """How many controllers the grid expands to."""
        return math.prod(len(values) for values in self.axes.values())

    def variants(self) -> list[PlannedController]:
        """One validated controller per combination of the grid's values."""
        variants = []
        for combo in itertools.product(*self.axes.values()):
            values = dict(zip(self.axes, combo, strict=True))
            config = validate_plugin_config({**self.data, **values}, controllers(), self.loc)
            _round_trips(config, self.loc)
            shown = [f"{k}={_format_value(v)}" for k, v in values.items() if len(self.axes[k]) > 1]
            label = (self.name or self.kind) + (f"({', '.join(shown)})" if shown else "")
            variants.append(PlannedController(label, config, unset_speed_field(config)))
        return variants


def _controller_grid(entry: Entry, index: int, speeds: list[float] | None) -> _Grid:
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
    field_name = controllers().get(kind).speed_field
    if speeds is not None:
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
    return _Grid(loc, name, kind, data, axes)


def _round_trips(config: BaseModel, loc: str) -> None:
    """Workers rebuild configs from JSON; refuse one that would come back different."""
    try:
        same = type(config).model_validate(json_safe(config, "text")) == config
    except ValidationError:
        same = False
    if not same:
        raise ConfigError(f"{loc}: the config does not survive a JSON round trip: {config!r}")


@dataclass(frozen=True)
class _ScenarioEntry:
    label: str
    data: dict[str, Any]  # the scenario mapping
    folder: FilePath  # where its relative paths start
    seeds: Any = None  # its own seeds, if the entry gives them
    retyped: tuple[Retyped, ...] = ()  # the sections its `set` gave another type


def _scenario_entry(entry: Entry, index: int, base_dir: FilePath) -> _ScenarioEntry:
    """The label, scenario mapping, folder and own seeds of a `scenarios` entry."""
    loc = f"scenarios[{index}]"
    _check_entry(entry, loc, "a built-in scenario name, a file")
    if isinstance(entry, dict) and "type" not in entry and "file" in entry:
        extra = sorted(set(entry) - {"file", "name", "seeds", "set"})
        if extra:
            raise ConfigError(
                f"{loc}.{extra[0]}: unknown key. Allowed with 'file': file, name, seeds, set"
            )
        inner = _scenario_entry(str(entry["file"]), index, base_dir)
        label = str(entry.get("name") or inner.label)
        data, retyped = _with_set(inner.data, entry.get("set"), f"{loc}.set")
        return _ScenarioEntry(label, data, inner.folder, entry.get("seeds"), retyped)
    if isinstance(entry, dict):
        data = dict(entry)
        name, seeds = data.pop("name", None), data.pop("seeds", None)
        return _ScenarioEntry(str(name or f"{data.get('type')}_{index}"), data, base_dir, seeds)
    try:
        label, data, folder = scenario_ref(entry, base_dir)
    except ConfigError as exc:
        raise ConfigError(f"{loc}: {exc}") from None
    if not isinstance(data.get("scenario"), dict):
        keys = ", ".join(map(str, data)) or "none"
        raise ConfigError(
            f"{loc}: '{entry}' is not a scenario or run file (no 'scenario' section; its keys: "
            f"{keys})"
        )
    return _ScenarioEntry(label, data["scenario"], folder or base_dir)


def _with_set(
    scenario: dict[str, Any], fields: Any, loc: str
) -> tuple[dict[str, Any], tuple[Retyped, ...]]:
    """The scenario of a file entry with its `set` fields ({dotted key: value}, as `--set`
    sets them: a section given another `type` keeps the keys that type has too), and the
    sections given another type."""
    if fields is None:
        return scenario, ()
    if not isinstance(fields, dict) or not fields:
        raise ConfigError(f"{loc}: expected a mapping of dotted keys to values (got {fields!r})")
    made = [(["scenario", *str(k).split(".")], v, f"{loc}.{k}") for k, v in fields.items()]
    data, retyped = assign({"scenario": copy.deepcopy(scenario)}, made)
    return data["scenario"], tuple(retyped)


_SEEDS = TypeAdapter(list[seed_field("An episode seed.")])  # type: ignore[misc]


def _own_seeds(value: Any, loc: str, default: list[int]) -> tuple[int, ...]:
    """A scenario entry's own `seeds`, validated like the benchmark's, or the benchmark's."""
    if value is None:
        return tuple(default)
    try:
        seeds = _SEEDS.validate_python(value)
    except ValidationError as exc:
        error = exc.errors()[0]
        where = "".join(f"[{part}]" for part in error["loc"])
        raise ConfigError(f"{loc}.seeds{where}: {error['msg']} (got {value!r})") from None
    if not seeds:
        raise ConfigError(f"{loc}.seeds: give one or more seeds")
    _no_repeats(seeds, f"{loc}.seeds")
    return tuple(seeds)


def _unavailable(kind: str) -> str | None:
    """Why backend `kind` cannot run here (a module it requires is missing), or None."""
    if kind not in backends():
        return None  # validating the scenario reports the unknown name
    missing = backends().get(kind).missing()
    return None if missing is None else str(missing)


def _scenario(
    found: _ScenarioEntry,
    index: int,
    bench: BenchmarkFile,
    skipped: list[str],
    unperturbed: list[str],
) -> PlannedScenario | None:
    loc = f"scenarios[{index}]"
    label, data = found.label, found.data
    seeds = _own_seeds(found.seeds, loc, bench.seeds)
    kind = str(data.get("type"))
    reason = _unavailable(kind)
    if reason is not None:
        skipped.append(f"scenario '{label}' skipped: {reason}")
        return None
    if bench.perturbation is not None and kind in backends():
        if "perturbation" in backends().get(kind).config.model_fields:
            data = {"perturbation": bench.perturbation, **data}
        else:
            unperturbed.append(label)
    config = validate_plugin_config(data, backends(), loc, {"base_dir": found.folder})
    _round_trips(config, loc)
    check_inputs(config, loc)
    try:
        cruise = config.cruise_speed_mps()
    except LocalmotionError as exc:
        raise ConfigError(f"{loc}: {exc}") from None
    return PlannedScenario(label, config, seeds, cruise, file_digests(config))
