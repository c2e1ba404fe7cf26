"""The episode loop every backend shares, and the per-tick log it writes."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from localmotion.control import Command, Controller
from localmotion.geometry import Path, SectionTracker, wrap_angle
from localmotion.interfaces import Backend, Observation, ScenarioConfig, Status
from localmotion.run.metrics import episode_metrics
from localmotion.run.traffic import TRAFFIC_COLUMNS, TrafficGuard

# Per-tick log columns, in order. The row of tick k holds the state the controller saw at
# t_k and the command it returned; the runner's own progress gives cross-track and heading
# error, so every backend and controller is measured the same way.
LOG_COLUMNS: tuple[str, ...] = (
    "time_s",
    "x_m",
    "y_m",
    "yaw_rad",
    "speed_mps",
    "steer_rad",
    "yaw_rate_radps",
    "cmd_speed_mps",
    "cmd_curvature_1pm",
    "progress_m",
    "cross_track_m",
    "heading_error_rad",
    "closest_x_m",
    "closest_y_m",
    "lookahead_x_m",
    "lookahead_y_m",
    "lookahead_m",
    "compute_us",
    *TRAFFIC_COLUMNS,
)


@dataclass
class EpisodeLog:
    """Column-wise per-tick log; backend extras (e.g. SUMO's lane offset) get their own columns."""

    rows: list[tuple[float, ...]] = field(default_factory=list)
    extras: dict[str, list[float]] = field(default_factory=dict)
    events: list[tuple[float, str]] = field(default_factory=list)  # (time [s], event name)

    def columns(self) -> dict[str, np.ndarray]:
        """Every column as a float array (name -> values)."""
        table = np.asarray(self.rows, dtype=float).reshape(-1, len(LOG_COLUMNS))
        cols = {name: table[:, k] for k, name in enumerate(LOG_COLUMNS)}
        cols.update({name: np.asarray(values, dtype=float) for name, values in self.extras.items()})
        return cols


@dataclass
class EpisodeResult:
    """What one episode produced: how it ended, its metrics, its log and the reference path."""

    status: Status
    metrics: dict[str, float | int | bool | str]
    log: EpisodeLog
    path: Path
    error: str | None = None


def run_episode(
    backend: Backend,
    scenario: ScenarioConfig,
    controller: Controller,
    seed: int = 0,
) -> EpisodeResult:
    """Run `controller` on `scenario` until the goal, an event that ends it, or the time limit.

    The backend is always closed. Errors while setting up (a bad scenario, a simulator that
    will not start) propagate; exceptions during the episode end it with status `error` and the
    message in `EpisodeResult.error`, keeping the log so far.
    """
    log = EpisodeLog()
    error: str | None = None
    try:
        obs = backend.reset(scenario, seed)
        path = obs.path
        controller.reset(path, backend.vehicle)
        tracker = SectionTracker(path)
        try:
            status = _loop(backend, scenario, controller, obs, tracker, log)
        except Exception as exc:  # a failing episode is recorded, never fatal to a sweep
            error = f"{type(exc).__name__}: {exc}"
            status = Status.ERROR
    finally:
        backend.close()
    return EpisodeResult(status, episode_metrics(log, path, status), log, path, error)


def _loop(
    backend: Backend,
    scenario: ScenarioConfig,
    controller: Controller,
    obs: Observation,
    tracker: SectionTracker,
    log: EpisodeLog,
) -> Status:
    clock = time.perf_counter_ns
    time_limit_s = scenario.time_limit_s
    guard = TrafficGuard(controller, scenario, backend.vehicle, backend.dt_s)
    while True:
        _record_events(obs, log)
        start_ns = clock()
        command = guard.compute(obs)
        compute_us = (clock() - start_ns) * 1e-3
        applied, traffic_row = guard.bound(obs, command)
        _record(obs, command, tracker, compute_us, log, traffic_row)
        if obs.status is not None:
            return obs.status
        if command.goal_reached:
            return Status.GOAL
        if not (math.isfinite(command.speed_mps) and math.isfinite(command.curvature_1pm)):
            raise FloatingPointError(f"controller returned a non-finite command {command}")
        if obs.state.time_s >= time_limit_s - 1e-9:
            return Status.TIME_LIMIT
        obs = backend.step(applied)


def _record_events(obs: Observation, log: EpisodeLog) -> None:
    for event in sorted(obs.events):
        log.events.append((obs.state.time_s, event))


def _record(
    obs: Observation,
    command: Command,
    tracker: SectionTracker,
    compute_us: float,
    log: EpisodeLog,
    traffic_row: tuple[float, ...],
) -> None:
    state = obs.state
    pose = state.pose
    projection = tracker.update(pose.x_m, pose.y_m, state.speed_mps)
    heading_error = wrap_angle(pose.yaw_rad - tracker.travel_heading())
    diag = command.diagnostics
    log.rows.append(
        (
            state.time_s,
            pose.x_m,
            pose.y_m,
            pose.yaw_rad,
            state.speed_mps,
            state.steer_rad,
            state.yaw_rate_radps,
            command.speed_mps,
            command.curvature_1pm,
            projection.s_m,
            math.copysign(projection.distance_m, projection.lateral_m),  # distance, signed by side
            heading_error,
            projection.x_m,
            projection.y_m,
            diag.lookahead_x_m,
            diag.lookahead_y_m,
            diag.lookahead_m,
            compute_us,
            *traffic_row,
        )
    )
    tick = len(log.rows) - 1
    for name, value in obs.extras.items():
        column = log.extras.setdefault(name, [math.nan] * tick)
        column.append(value)
    for column in log.extras.values():
        if len(column) < len(log.rows):
            column.append(math.nan)
