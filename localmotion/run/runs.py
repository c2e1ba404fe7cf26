"""One run as `localmotion run` does it: a scenario reference, a controller, overrides, a seed.

The CLI and the Python API share this, so the same arguments give the same episode::

    from localmotion.run import prepare_run

    run = prepare_run("lesson")                 # a built-in name or a run file
    result = run.execute()
    print(result.status, result.metrics["rms_cross_track_m"])
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path as FilePath
from typing import Any

from localmotion.backends.recording import check_record_file
from localmotion.config.loading import (
    ConfigError,
    Retyped,
    RunConfig,
    apply_overrides,
    check_inputs,
    load_run,
    with_overrides,
)
from localmotion.config.speeds import road_speed
from localmotion.errors import LocalmotionError, UsageError
from localmotion.interfaces import Backend
from localmotion.plugins import backends, make_backend, make_controller
from localmotion.run.episode import EpisodeResult, run_episode
from localmotion.run.limits import EPISODE_LIMIT_S, EpisodeTimeout, wall_clock_limit
from localmotion.run.scenarios import scenario_ref


@dataclass(frozen=True)
class PreparedRun:
    """A validated run and the names it is known by."""

    name: str  # the scenario's short name: a built-in name or the file's stem
    config: RunConfig
    retyped: tuple[Retyped, ...] = ()  # sections given another type, and the keys they lost
    speed_note: str | None = None  # which speed the controller drives a road at, and why
    record: FilePath | None = None  # animation drawn by localmotion (backends without their own)

    @property
    def title(self) -> str:
        """'CONTROLLER on SCENARIO', as figures and tables call the run."""
        return f"{self.config.controller.type} on {self.name}"

    def execute(
        self, backend: Backend | None = None, limit_s: float | None = EPISODE_LIMIT_S
    ) -> EpisodeResult:
        """Run the episode (on `backend`, else a new one of the scenario's type) within
        `limit_s` [s] of wall time (None: no limit); past it, the result is an error, or,
        before the first tick, a `UsageError`."""
        config = self.config
        if backend is None:
            backend = make_backend(config.scenario.type)
        controller = make_controller(config.controller)
        if self.record is not None:
            from localmotion.run.recording import RecordingBackend  # matplotlib: only if asked

            backend = RecordingBackend(backend, self.record, self.title)
        try:
            with wall_clock_limit(limit_s):
                return run_episode(backend, config.scenario, controller, config.seed)
        except EpisodeTimeout as exc:
            raise UsageError(f"{self.title}: {exc} before its first tick") from None


def prepare_run(
    scenario: str = "lesson",
    *,
    controller: str | None = None,
    overrides: Sequence[str] = (),
    seed: int | None = None,
    record: FilePath | None = None,
    gui: bool = False,
    base_dir: FilePath | None = None,
) -> PreparedRun:
    """Resolve and validate a run like `localmotion run SCENARIO -c CONTROLLER --set ... --seed`.

    `scenario` is a run or scenario file (relative to `base_dir`, default the working folder)
    or a built-in scenario name; `overrides` are `key=value` strings as for `--set`. `record`
    names a GIF or MP4 of the episode: a backend that renders itself (a `record_path` field)
    writes it, otherwise localmotion draws it. `gui` opens the simulator's own window.
    """
    try:
        name, data, file_dir = scenario_ref(scenario, base_dir or FilePath.cwd())
    except ConfigError as exc:
        raise ConfigError(f"SCENARIO: {exc}") from None
    switch = [f"controller.type={controller}"] if controller is not None else []
    sets = [*switch, *overrides, *([f"seed={seed}"] if seed is not None else [])]
    data, retyped = with_overrides(data, sets)
    flags, drawn = _flags(data, record, gui)
    config = load_run(apply_overrides(data, flags), file_dir)
    check_inputs(config.scenario, "scenario")
    try:
        cruise_mps = config.scenario.cruise_speed_mps()
    except LocalmotionError as exc:
        raise ConfigError(f"scenario: {exc}") from None
    controller, note = road_speed(config.controller, cruise_mps)
    config = dataclasses.replace(config, controller=controller)
    return PreparedRun(name, config, tuple(retyped), note, drawn)


def _flags(
    data: Mapping[str, Any], record: FilePath | None, gui: bool
) -> tuple[list[str], FilePath | None]:
    """Overrides for `gui` and a native `record`, and the file localmotion draws, if any."""
    section = data.get("scenario")
    kind = str(section.get("type", "")) if isinstance(section, Mapping) else ""
    if kind not in backends():  # the run file's validation reports the unknown backend
        return [], None
    fields = backends().get(kind).config.model_fields
    sets = [_flag_override("--gui", "gui", "true", fields, kind)] if gui else []
    if record is None:
        return sets, None
    record = check_record_file(record).resolve()
    if "record_path" in fields:  # the backend renders the episode itself
        return [*sets, f"scenario.record_path={record}"], None
    return sets, record


def _flag_override(flag: str, field: str, value: str, fields: Mapping[str, Any], kind: str) -> str:
    """`scenario.FIELD=VALUE` if the scenario's backend has `field`, else a clear error."""
    if field not in fields:
        able = [e.name for e in backends() if field in e.config.model_fields]
        raise UsageError(
            f"{flag}: backend '{kind}' does not support it; backends that do: "
            f"{', '.join(able) or 'none installed'}"
        )
    return f"scenario.{field}={value}"
