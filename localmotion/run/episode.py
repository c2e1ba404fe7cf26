"""The episode loop every backend shares, and the per-tick log it writes."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

from localmotion.control import Command, Controller, VehicleState
from localmotion.errors import ControllerError
from localmotion.geometry import Path, SectionTracker
from localmotion.interfaces import Backend, Observation, ScenarioConfig, Status
from localmotion.plugins import backends
from localmotion.run.limits import EpisodeTimeout
from localmotion.run.log import EpisodeLog
from localmotion.run.metrics import episode_metrics
from localmotion.run.traffic import NO_TRAFFIC_ROW, TrafficGuard

STOPPED_MPS = 0.05  # at or below this speed the vehicle counts as stopped [m/s]
CLOSING_MPS = 1e-3  # moving towards the goal faster than this counts as heading for it [m/s]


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
    """Run `controller` on `scenario` until `EpisodeEnd` says it is over, or the time limit.

    The backend is always closed. Errors while setting up (a bad scenario, a simulator that
    will not start) propagate; exceptions during the episode end it with status `error` and the
    message in `EpisodeResult.error`, keeping the log so far.
    """
    log = EpisodeLog()
    error: str | None = None
    try:
        obs = backend.reset(scenario, seed)
        path = obs.path
        vehicle = backend.vehicle
        log.vehicle_kind = vehicle.kind
        try:
            controller.reset(path, vehicle)
        except (Exception, SystemExit) as exc:
            raise ControllerError.raised(controller_name(controller), "reset", exc) from exc
        tracker = SectionTracker(path)
        try:
            status = _loop(backend, scenario, controller, obs, tracker, log)
        except (ControllerError, EpisodeTimeout) as exc:  # the message says it all
            error, status = str(exc), Status.ERROR
        except Exception as exc:  # a failing episode is recorded, never fatal to a sweep
            error = f"{type(exc).__name__}: {exc}"
            status = Status.ERROR
    finally:
        backend.close()
    metrics = episode_metrics(log, path, status, _length_extras(scenario))
    return EpisodeResult(status, metrics, log, path, error)


def controller_name(controller: Controller) -> str:
    """The name a controller is registered by (its config's `type`), else its class name."""
    kind = getattr(getattr(controller, "config", None), "type", None)
    return kind if isinstance(kind, str) else type(controller).__name__


def _length_extras(scenario: ScenarioConfig) -> tuple[str, ...]:
    """The observation extras that the scenario's registered backend declares lengths [m]."""
    registered = backends()
    return registered.get(scenario.type).length_extras if scenario.type in registered else ()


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
    ending = EpisodeEnd(tracker, scenario.goal_tolerance_m)
    compute, reads = controller.compute, guard.reads_surroundings
    while True:
        if obs.events:  # the usual tick has none
            _record_events(obs, log)
        seen = obs.state if obs.measured is None else obs.measured  # a sensor's, if any
        start_ns = clock()
        try:
            command = (
                compute(seen, obs.surroundings)  # type: ignore[call-arg]
                if reads
                else compute(seen)
            )
        except (Exception, SystemExit) as exc:  # sys.exit() in a controller ends its episode
            raise ControllerError.raised(controller_name(controller), "compute", exc) from exc
        compute_us = (clock() - start_ns) * 1e-3
        if not isinstance(command, Command):
            raise ControllerError(
                controller_name(controller),
                "compute",
                f"returned {type(command).__name__} {_short(command)}; a Command was expected",
            )
        applied, traffic_row = guard.bound(obs, command)
        _record(obs, command, tracker, compute_us, log, traffic_row)
        status = ending.status(obs.state, command, obs.status)
        if status is not None:
            return status
        if not (math.isfinite(command.speed_mps) and math.isfinite(command.curvature_1pm)):
            raise FloatingPointError(f"controller returned a non-finite command {command}")
        if obs.state.time_s >= time_limit_s - 1e-9:
            return Status.TIME_LIMIT
        obs = backend.step(applied)


def _short(value: object) -> str:
    """`repr(value)`, cut to a few dozen characters."""
    text = repr(value)
    return text if len(text) <= 40 else text[:37] + "..."


class EpisodeEnd:
    """How an episode ends: the one place that decides it, for every backend and controller.

    It reads the loop's own progress (`tracker`, updated for the tick before each `status`
    call). The goal is a box around the end of the path: on its last section, within
    `tolerance_m` of the end point along the last segment and across it. A backend's
    collision, off-road, removal or time limit ends the episode as reported. Otherwise the
    vehicle reaches the goal (`goal`) when

    - it is inside the box and has stopped, or its controller says it has arrived;
    - it crosses the end line (through the end point, normal to the last segment), either
      way, within `tolerance_m` across, even without slowing down;
    - the backend reports the end of its route (lanes and road edges are the backend's to
      judge) while the progress is within `tolerance_m` of the path's end.

    It misses the goal (`missed_goal`) when, for two ticks in a row, it is beyond the end line
    outside the box and neither moves nor is commanded towards the end point, or when its
    controller (or the backend) declares arrival elsewhere.
    """

    def __init__(self, tracker: SectionTracker, tolerance_m: float) -> None:
        self.tracker = tracker
        self.tolerance_m = tolerance_m
        self._last: VehicleState | None = None  # the previous tick's, on the last section
        self._receding = False  # at the previous tick: past the end, outside, not heading back

    def status(
        self, state: VehicleState, command: Command, reported: Status | None = None
    ) -> Status | None:
        """The episode's status after this tick, or None while it goes on."""
        if reported is not None and reported is not Status.GOAL:
            return reported
        tracker = self.tracker
        last_state, self._last = self._last, state if tracker.is_last else None
        # Near the end: progress on the last section within the tolerance of its end (so the
        # start of a closed path, which is also its end point, is not near it).
        local = tracker.local
        near = (
            tracker.is_last
            and local is not None
            and local.s_m >= tracker.section.path.length_m - self.tolerance_m
        )
        if reported is Status.GOAL:  # the end of the route: the backend knows its lanes
            return Status.GOAL if near else Status.MISSED_GOAL
        if not near:  # the usual tick
            return Status.MISSED_GOAL if command.goal_reached else None
        return self._near_status(state, last_state, command)

    def _near_status(
        self, state: VehicleState, last_state: VehicleState | None, command: Command
    ) -> Status | None:
        """`status` near the end, from the offsets from it (this tick's and the last's)."""
        tol = self.tolerance_m
        offset = _end_offset(self.tracker, state)
        inside = offset.inside(tol)
        if command.goal_reached:
            return Status.GOAL if inside else Status.MISSED_GOAL
        if inside and abs(state.speed_mps) <= STOPPED_MPS:
            return Status.GOAL
        last = None if last_state is None else _end_offset(self.tracker, last_state)
        if last is not None and (last.along_m < 0.0) != (offset.along_m < 0.0):
            # Crossed the end line (either way) since the last tick: where, across it?
            w = -last.along_m / (offset.along_m - last.along_m)
            if abs(last.across_m + w * (offset.across_m - last.across_m)) <= tol:
                return Status.GOAL
        closing = max(offset.closing * state.speed_mps, offset.closing * command.speed_mps)
        receding, was_receding = (
            offset.along_m >= 0.0 and not inside and closing <= CLOSING_MPS,
            self._receding,
        )
        self._receding = receding
        # Two ticks in a row: a controller may hold its speed on its first tick.
        return Status.MISSED_GOAL if receding and was_receding else None


@dataclass(frozen=True, slots=True)
class _EndOffset:
    """The vehicle relative to the end of the path, in the frame of the last segment."""

    along_m: float  # + beyond the end line [m]
    across_m: float  # + left of the last segment's line [m]
    closing: float  # rate of approach to the end point per unit of signed speed [1]

    def inside(self, tolerance_m: float) -> bool:
        """Within the goal box."""
        return abs(self.along_m) <= tolerance_m and abs(self.across_m) <= tolerance_m


def _end_offset(tracker: SectionTracker, state: VehicleState) -> _EndOffset:
    section = tracker.section.path
    end_x, end_y = section.end_xy
    heading = section.heading_at(section.length_m)
    ux, uy = math.cos(heading), math.sin(heading)
    pose = state.pose
    dx, dy = pose.x_m - end_x, pose.y_m - end_y
    distance_m = math.hypot(dx, dy)
    cos_yaw, sin_yaw = math.cos(pose.yaw_rad), math.sin(pose.yaw_rad)
    closing = 0.0 if distance_m == 0.0 else -(cos_yaw * dx + sin_yaw * dy) / distance_m
    return _EndOffset(dx * ux + dy * uy, dy * ux - dx * uy, closing)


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
    heading_error = pose.yaw_rad - tracker.travel_heading()  # wrapped by EpisodeLog.columns
    diag = command.diagnostics
    row = (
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
    )
    log.rows.append(row)
    if traffic_row is not NO_TRAFFIC_ROW:
        log.traffic[len(log.rows) - 1] = traffic_row
    if obs.extras or log.extras:  # the kinematic backend's ticks have none
        _record_extras(obs, log)


def _record_extras(obs: Observation, log: EpisodeLog) -> None:
    """The tick's backend extras into their columns (NaN where a column has no value)."""
    tick = len(log.rows) - 1
    for name, value in obs.extras.items():
        column = log.extras.setdefault(name, [math.nan] * tick)
        column.append(value)
    for column in log.extras.values():
        if len(column) < len(log.rows):
            column.append(math.nan)
