"""The episode loop every backend shares, and the per-tick log it writes."""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from enum import IntEnum

from localmotion.control import Command, Controller, VehicleState, reads_progress
from localmotion.errors import ControllerError, clipped
from localmotion.geometry import Path, Pose2D, Progress, SectionTracker
from localmotion.interfaces import Backend, Observation, ScenarioConfig, Status
from localmotion.interfaces.backend import GoalConfig
from localmotion.plugins import backends
from localmotion.run.limits import EpisodeTimeout
from localmotion.run.log import EpisodeLog
from localmotion.run.metrics import episode_metrics
from localmotion.run.traffic import NO_TRAFFIC_ROW, TRAFFIC_COLUMNS, TrafficGuard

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
    last_tick_s = scenario.time_limit_s - 1e-9  # at or past it, the time limit ends the episode
    guard = TrafficGuard(controller, scenario, backend.vehicle, backend.dt_s)
    ending = EpisodeEnd(tracker, scenario.goal_tolerance_m, scenario.goal, scenario.stuck_after_s)
    ask = _asking(controller, guard.reads_surroundings)
    while True:
        if obs.events:  # the usual tick has none
            _record_events(obs, log)
        state = obs.state
        progress = tracker.progress(state.pose.x_m, state.pose.y_m, state.speed_mps)
        seen = state if obs.measured is None else obs.measured  # a sensor's, if any
        start_ns = clock()
        try:
            command = ask(seen, obs, progress if seen is state else None)
        except (Exception, SystemExit) as exc:  # sys.exit() in a controller ends its episode
            raise ControllerError.raised(controller_name(controller), "compute", exc) from exc
        compute_us = (clock() - start_ns) * 1e-3
        if not isinstance(command, Command):
            raise ControllerError(
                controller_name(controller),
                "compute",
                f"returned {type(command).__name__} {clipped(repr(command))}; "
                "a Command was expected",
            )
        applied, traffic_row = guard.bound(obs, command)
        progress_m = _record(obs, command, progress, tracker, compute_us, log, traffic_row)
        held = traffic_row is not NO_TRAFFIC_ROW and _held(traffic_row, command)
        status = ending.status(state, command, obs.status, progress_m, held)
        if status is not None:
            if ending.reason:
                log.events.append((state.time_s, ending.reason))
            return status
        if state.time_s >= last_tick_s:
            return Status.TIME_LIMIT
        obs = backend.step(applied)


Ask = Callable[[VehicleState, Observation, Progress | None], Command]


def _asking(controller: Controller, reads_surroundings: bool) -> Ask:
    """`controller.compute` called with what it reads: the state, the surroundings where it
    reads them, the loop's progress at the state where it reads it (`reads_progress`)."""
    compute = controller.compute
    if reads_progress(type(controller)):
        if reads_surroundings:
            return lambda seen, obs, progress: compute(  # type: ignore[call-arg]
                seen, obs.surroundings, progress=progress
            )
        return lambda seen, obs, progress: compute(seen, progress=progress)  # type: ignore[call-arg]
    if reads_surroundings:
        return lambda seen, obs, progress: compute(seen, obs.surroundings)  # type: ignore[call-arg]
    return lambda seen, obs, progress: compute(seen)


_BOUND = TRAFFIC_COLUMNS.index("speed_bound_mps")
_LEADER, _STOP = TRAFFIC_COLUMNS.index("leader_gap_m"), TRAFFIC_COLUMNS.index("stop_distance_m")


def _held(traffic_row: tuple[float, ...], command: Command) -> bool:
    """Whether traffic holds the ego this tick: the law's speed bound is at or below the
    controller's command; for a controller that answers traffic itself (no bound), any leader
    or stop point reported ahead."""
    bound = traffic_row[_BOUND]
    if math.isnan(bound):
        return not (math.isnan(traffic_row[_LEADER]) and math.isnan(traffic_row[_STOP]))
    return bound <= max(command.speed_mps, STOPPED_MPS)


class EpisodeEnd:
    """How an episode ends: the one place that decides it, for every backend and controller.

    It reads the loop's own progress (`tracker`, updated for the tick before each `status`
    call). The goal is a box around the end of the path: on its last section, within
    `tolerance_m` of the end point along the last segment and across it. A backend's
    collision, off-road, removal or time limit ends the episode as reported. Otherwise:

    - `goal`: in the box at a standstill (|v| ≤ `STOPPED_MPS`). With `goal.mode: pass` (a
      drive-through goal) also on crossing the end line, either way, within `tolerance_m`
      across, at any speed. An arrival the backend reports (status `goal`: e.g. SUMO took
      the vehicle out at the end of its route) is taken as it is.
    - `missed_goal`: arrival claimed by the controller outside the box; beyond the end line
      outside the box, stopped and commanded no speed for two ticks (no recovery tried);
      or still outside it `goal.recovery_s` after first reaching the end line (a recovery —
      a re-approach, a reverse — that did not succeed). With `pass`: beyond the end line
      outside the box, neither moving nor commanded towards the end point, two ticks in a row.
    - `stuck`: less than `PROGRESS_M` of progress gained in `stuck_after_s` while nothing
      holds the ego (the traffic guard's leader, light, yield or stop).

    `reason` says why an episode ended `missed_goal` or `stuck` (for the log).
    """

    PROGRESS_M = 0.1  # progress that counts as moving on [m]

    def __init__(
        self,
        tracker: SectionTracker,
        tolerance_m: float,
        goal: GoalConfig | None = None,
        stuck_after_s: float = math.inf,
    ) -> None:
        self.tracker = tracker
        self.tolerance_m = tolerance_m
        self.goal = GoalConfig() if goal is None else goal
        self.stuck_after_s = stuck_after_s
        self.reason = ""
        self._last: VehicleState | None = None  # the previous tick's, on the last section
        self._receding = False  # at the previous tick: past the end, outside, not heading back
        self._beyond_s: float | None = None  # when the end line was first reached [s]
        self._anchor = (-math.inf, 0.0)  # (progress [m], time [s]) when last moving on

    def status(
        self,
        state: VehicleState,
        command: Command,
        reported: Status | None = None,
        progress_m: float = math.nan,
        held: bool = False,
    ) -> Status | None:
        """The episode's status after this tick, or None while it goes on (`progress_m`: the
        progress along the whole path; `held`: traffic holds the ego)."""
        if reported is not None:  # the backend's end, an arrival it reports included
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
        if near:
            status = self._near_status(state, last_state, command)
            if status is not None:
                return status
        elif command.goal_reached:
            return self._missed(MissedGoal.CLAIMED_AWAY)
        return self._timed_out(state, progress_m, held)

    def _near_status(
        self, state: VehicleState, last_state: VehicleState | None, command: Command
    ) -> Status | None:
        """`status` near the end, from the offsets from it (this tick's and the last's)."""
        tol = self.tolerance_m
        offset = _end_offset(self.tracker, state)
        inside = offset.inside(tol)
        stopped = abs(state.speed_mps) <= STOPPED_MPS
        if inside and stopped:
            return Status.GOAL
        if command.goal_reached and not inside:
            return self._missed(MissedGoal.CLAIMED_OUTSIDE)
        if self.goal.mode == "pass":
            return self._passed(state, last_state, command, offset)
        if offset.along_m >= 0.0 and self._beyond_s is None:
            self._beyond_s = state.time_s
        gave_up = (
            offset.along_m >= 0.0
            and not inside
            and stopped
            and abs(command.speed_mps) <= CLOSING_MPS
        )
        gave_up, was_giving_up = gave_up, self._receding
        self._receding = gave_up
        if gave_up and was_giving_up:
            return self._missed(MissedGoal.GAVE_UP, offset.from_end_m)
        return None

    def _passed(
        self,
        state: VehicleState,
        last_state: VehicleState | None,
        command: Command,
        offset: _EndOffset,
    ) -> Status | None:
        """`goal.mode: pass` near the end: a crossing of the end line within the tolerance is
        the goal; receding beyond it outside the box, two ticks in a row, misses it."""
        tol = self.tolerance_m
        last = None if last_state is None else _end_offset(self.tracker, last_state)
        if last is not None and (last.along_m < 0.0) != (offset.along_m < 0.0):
            # Crossed the end line (either way) since the last tick: where, across it?
            w = -last.along_m / (offset.along_m - last.along_m)
            if abs(last.across_m + w * (offset.across_m - last.across_m)) <= tol:
                return Status.GOAL
        closing = max(offset.closing * state.speed_mps, offset.closing * command.speed_mps)
        receding, was_receding = (
            offset.along_m >= 0.0 and not offset.inside(tol) and closing <= CLOSING_MPS,
            self._receding,
        )
        self._receding = receding
        # Two ticks in a row: a controller may hold its speed on its first tick.
        if receding and was_receding:
            return self._missed(MissedGoal.PASSED)
        return None

    def _timed_out(self, state: VehicleState, progress_m: float, held: bool) -> Status | None:
        """`missed_goal` once the recovery time is over, `stuck` once no progress is made
        for `stuck_after_s` with nothing holding the ego; else None."""
        time_s = state.time_s
        if self._beyond_s is not None and time_s - self._beyond_s >= self.goal.recovery_s:
            return self._missed(MissedGoal.NOT_BACK)
        anchor_m, anchor_s = self._anchor
        if held or not progress_m < anchor_m + self.PROGRESS_M:  # NaN progress: no timer
            self._anchor = (progress_m, time_s)
        elif time_s - anchor_s >= self.stuck_after_s:
            self.reason = stuck_reason(progress_m, state.speed_mps, self.stuck_after_s)
            return Status.STUCK
        return None

    def _missed(self, why: MissedGoal, from_end_m: float = math.nan) -> Status:
        self.reason = missed_reason(why, self.goal.recovery_s, from_end_m)
        return Status.MISSED_GOAL


class MissedGoal(IntEnum):
    """Which of `EpisodeEnd`'s rules missed the goal (the compiled loop reports its value)."""

    CLAIMED_AWAY = 0  # the controller claimed arrival away from the end
    CLAIMED_OUTSIDE = 1  # ... near the end, outside the goal box
    GAVE_UP = 2  # stopped beyond the end line, outside the box, commanded no speed
    PASSED = 3  # goal.mode pass: receding beyond the end line outside the box
    NOT_BACK = 4  # still outside the box goal.recovery_s after reaching the end line


def missed_reason(why: MissedGoal, recovery_s: float, from_end_m: float = math.nan) -> str:
    """The log's event of an episode ended `missed_goal` by the rule `why` (`recovery_s`: the
    scenario's `goal.recovery_s` [s]; `from_end_m`: the distance from the end point [m], which
    `GAVE_UP` reports)."""
    texts = {
        MissedGoal.CLAIMED_AWAY: "arrival claimed away from the goal",
        MissedGoal.CLAIMED_OUTSIDE: "arrival claimed outside the goal box",
        MissedGoal.GAVE_UP: f"stopped {from_end_m:.3g} m from the end, outside the goal box, "
        "and not moving on",
        MissedGoal.PASSED: "passed the end line outside the goal box",
        MissedGoal.NOT_BACK: f"not back in the goal box {recovery_s:g} s after reaching the "
        "end line",
    }
    return f"missed_goal: {texts[why]}"


def stuck_reason(progress_m: float, speed_mps: float, stuck_after_s: float) -> str:
    """The log's event of an episode ended `stuck` at `progress_m` [m] and `speed_mps`."""
    return (
        f"stuck: less than {EpisodeEnd.PROGRESS_M:g} m of progress in {stuck_after_s:g} s "
        f"at {progress_m:.1f} m, {speed_mps:.2f} m/s, nothing holding the ego"
    )


@dataclass(frozen=True, slots=True)
class _EndOffset:
    """The vehicle relative to the end of the path, in the frame of the last segment."""

    along_m: float  # + beyond the end line [m]
    across_m: float  # + left of the last segment's line [m]
    closing: float  # rate of approach to the end point per unit of signed speed [1]

    def inside(self, tolerance_m: float) -> bool:
        """Within the goal box."""
        return abs(self.along_m) <= tolerance_m and abs(self.across_m) <= tolerance_m

    @property
    def from_end_m(self) -> float:
        """The distance from the end point [m]."""
        return math.hypot(self.along_m, self.across_m)


def _end_offset(tracker: SectionTracker, state: VehicleState) -> _EndOffset:
    section = tracker.section.path
    heading = section.heading_at(section.length_m)
    pose = state.pose
    return end_offset(section.end_xy, (math.cos(heading), math.sin(heading)), pose)


def end_offset(
    end_xy: tuple[float, float], direction: tuple[float, float], pose: Pose2D
) -> _EndOffset:
    """The offset of `pose` from the end point `end_xy` of a path whose last segment points
    along the unit vector `direction`."""
    (end_x, end_y), (ux, uy) = end_xy, direction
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
    progress: Progress,
    tracker: SectionTracker,
    compute_us: float,
    log: EpisodeLog,
    traffic_row: tuple[float, ...],
) -> float:
    """Log the tick (`progress`: the tracker's at it); the progress along the whole path [m]."""
    state = obs.state
    pose = state.pose
    projection = progress.whole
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
    return projection.s_m


def _record_extras(obs: Observation, log: EpisodeLog) -> None:
    """The tick's backend extras into their columns (NaN where a column has no value)."""
    tick = len(log.rows) - 1
    for name, value in obs.extras.items():
        column = log.extras.setdefault(name, [math.nan] * tick)
        column.append(value)
    for column in log.extras.values():
        if len(column) < len(log.rows):
            column.append(math.nan)
