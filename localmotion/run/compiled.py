"""An episode on the compiled loop (`localmotion.run.kernel`): each
episode's path, parameters and start laid out as the loop reads them, its log and metrics
made into the `EpisodeResult` the scalar loop would give."""

from __future__ import annotations

import functools
import math
import time
from typing import Any

import numpy as np

from localmotion.backends.kinematic import KinematicScenario
from localmotion.control import CompiledLaw, FollowerConfig, VehicleSpec
from localmotion.control.dynamics import DynamicConfig
from localmotion.control.vehicle import SteeringMap
from localmotion.geometry import Path, Pose2D, ProgressTracker, split_at_cusps
from localmotion.geometry.arrays import END_COS, END_SIN
from localmotion.interfaces import Status
from localmotion.run import compiled_metrics, compiled_traffic, kernel
from localmotion.run.episode import (
    EpisodeResult,
    MissedGoal,
    end_offset,
    missed_reason,
    stuck_reason,
)
from localmotion.run.log import LOG_COLUMNS, TABLE_ROWS, TableLog
from localmotion.run.metrics import FIGURES, Metrics, assemble_metrics, stops
from localmotion.run.tasks import Prepared
from localmotion.run.traffic import quiet_traffic_metrics, traffic_metrics

_ENDS = {  # the loop's ends (`kernel.run_episode`'s status)
    kernel.GOAL: Status.GOAL,
    kernel.TIME_LIMIT: Status.TIME_LIMIT,
    kernel.STUCK: Status.STUCK,
    kernel.COLLISION: Status.COLLISION,
    **{kernel.MISSED + int(why): Status.MISSED_GOAL for why in MissedGoal},
}
_PROGRESS, _SPEED = LOG_COLUMNS.index("progress_m"), LOG_COLUMNS.index("speed_mps")
_POSE = tuple(LOG_COLUMNS.index(name) for name in ("x_m", "y_m", "yaw_rad"))


def run_compiled(m: Prepared, law: CompiledLaw) -> EpisodeResult | None:
    """The episode's result by the compiled loop (`localmotion.run.kernel`) with its
    controller's `law`; None where it
    cannot finish it (a non-finite command), which the scalar loop must run. A tick's
    `compute_us` is the episode's time in the compiled loop (controller, vehicle model,
    episode end) per tick."""
    arguments, vehicle = kernel_arguments(m, law)
    *_, log, _work, _traffic, tlog = arguments
    start_ns = time.perf_counter_ns()
    ticks, code = kernel.loop_for(law, *vehicle).run_episode(*arguments)
    log[kernel.LOGGED, :ticks] = (time.perf_counter_ns() - start_ns) * 1e-3 / ticks
    if code < 0:  # DROPPED or FULL
        return None
    final = _ENDS[code]
    result = TableLog(vehicle_kind=m.vehicle.kind, table=log[:, :ticks].copy())
    if tlog is not _NO_TRAFFIC_LOG:
        _traffic_log(result, tlog[:, :ticks])
    reason = _end_reason(code, result.table[:, -1], arguments[3][-1], m.task.scenario)
    if reason:  # the scalar loop's event, at the last tick
        result.events.append((float(result.table[0, -1]), reason))
    return EpisodeResult(final, _metrics(result, m.path, final), result, m.path)


def _end_reason(code: int, last: np.ndarray, geo: np.ndarray, scenario: KinematicScenario) -> str:
    """The event `EpisodeEnd.reason` says of the loop's end `code` ("" but for a missed goal
    or stuck), from the last tick's row of the log and the last section's `geo`."""
    if code == kernel.STUCK:
        return stuck_reason(last[_PROGRESS], last[_SPEED], scenario.stuck_after_s)
    if code < kernel.MISSED:
        return ""
    why = MissedGoal(code - kernel.MISSED)
    from_end_m = math.nan
    if why is MissedGoal.GAVE_UP:
        pose = Pose2D(*(float(last[row]) for row in _POSE))
        end_xy, direction = (
            (float(geo[1]), float(geo[2])),
            (float(geo[END_COS]), float(geo[END_SIN])),
        )
        from_end_m = end_offset(end_xy, direction, pose).from_end_m
    return missed_reason(why, scenario.goal.recovery_s, from_end_m)


def kernel_arguments(m: Prepared, law: CompiledLaw) -> tuple[tuple[Any, ...], tuple[Any, ...]]:
    """The episode's arguments of `kernel.run_episode` with its controller's `law` (the log,
    the traffic log and the scratch as empty buffers) and its vehicle model's (`loop_for`'s
    `advance` and `rebound`)."""
    scenario: KinematicScenario = m.task.scenario  # type: ignore[assignment]
    arrays = kernel_path(m.path, law.curvature_ranges)
    params, start, vehicle = _kernel_inputs(m, scenario)
    law_params, work = law.values(m.task.controller, m.vehicle), np.empty(kernel.WORK_SIZE)
    capacity = int(scenario.time_limit_s / scenario.dt_s) + 3
    log = np.empty((TABLE_ROWS, capacity))
    traffic, tlog = _NO_TRAFFIC, _NO_TRAFFIC_LOG
    if not scenario.traffic.empty:
        traffic = compiled_traffic.traffic_inputs(scenario, m.vehicle, m.path.length_m)
        tlog = np.empty((len(compiled_traffic.ROWS), capacity))
    arguments = (*arrays, params, law_params, start, log, work, traffic, tlog)
    return arguments, vehicle


_NO_TRAFFIC = compiled_traffic.no_traffic()
_NO_TRAFFIC_LOG = np.empty((len(compiled_traffic.ROWS), 0))


def _traffic_log(log: TableLog, tlog: np.ndarray) -> None:
    """The traffic rows of a compiled episode into `log`: its traffic columns (NaN at the
    ticks that logged none), whether any tick logged some, and its events."""
    flags = tlog[-1].astype(int)
    log.traffic_table = tlog[:-1].copy()
    log.traffic_logged = bool(np.any(flags & int(compiled_traffic.LOGGED)))
    time_s = log.table[0]
    for tick in np.flatnonzero(flags > int(compiled_traffic.LOGGED)):
        for flag, event in compiled_traffic.EVENTS:
            if flags[tick] & int(flag):
                log.events.append((float(time_s[tick]), event))


def _metrics(log: TableLog, path: Path, status: Status) -> Metrics:
    """`episode_metrics` of the episode, its log reduced in compiled code."""
    out = np.empty(compiled_metrics.FIGURE_COUNT)
    compiled_metrics.figures(log.table, log.vehicle_kind == "unicycle", out)
    values = out.tolist()
    figures = dict(zip(FIGURES, values, strict=False))  # all but the last, the hard brakes
    metrics = assemble_metrics(figures, path, status, log.events)
    if log.traffic_logged:  # as `episode_metrics`
        cols = log.columns()
        metrics.update(traffic_metrics(cols))
        metrics["stops"] = stops(cols["speed_mps"], cols["time_s"])
    else:
        metrics.update(quiet_traffic_metrics(int(values[-1])))
    return metrics


@functools.lru_cache(maxsize=256)
def kernel_path(path: Path, ranges: bool = False) -> tuple[np.ndarray, ...]:
    """A path's arrays as `kernel.run_episode` reads them: seg, s_vertex, vertex, geo of its
    sections (`split_at_cusps`) laid end to end, and their table, `sections` (with `ranges`,
    `vertex` holds the range maxima of |κ| too: only the adaptive law reads them)."""
    sections = split_at_cusps(path)
    parts = [path_arrays(section.path, ranges) for section in sections]
    firsts = np.cumsum([0, *(len(seg) for seg, *_ in parts)])
    table = [
        (first, len(seg), section.s_start_m, float(section.reverse))
        for first, (seg, *_), section in zip(firsts, parts, sections, strict=False)
    ]
    width = max(vertex.shape[1] for _, _, vertex, _ in parts)  # a short section: fewer ranges
    vertex = [
        np.pad(v, ((0, 0), (0, width - v.shape[1])), constant_values=np.nan) for *_, v, _ in parts
    ]
    seg, s_vertex = (np.concatenate([part[j] for part in parts]) for j in (0, 1))
    geo = np.array([part[3] for part in parts])
    return seg, s_vertex, np.concatenate(vertex), geo, np.array(table, dtype=float)


def path_arrays(path: Path, ranges: bool = False) -> tuple[np.ndarray, ...]:
    """A path's seg, s_vertex, vertex and geo, as `kernel_path` lays them out."""
    arrays = path.arrays
    heading = path.heading_at(path.length_m)
    end_x, end_y = path.end_xy
    tracker = ProgressTracker(path)  # its defaults: the follower's 10 m window, 0.5 m margin
    geo = (path.length_m, end_x, end_y, math.cos(heading), math.sin(heading), float(tracker.closed))
    geo += (tracker.window_m, tracker.acquire_margin_m)
    maxima = [path.curvature_range_maxima().T] if ranges else []
    vertex = np.column_stack([arrays.vertices, *maxima])
    return np.array(arrays.segments), np.array(arrays.s_vertex_m), vertex, np.array(geo)


def _kernel_inputs(
    m: Prepared, scenario: KinematicScenario
) -> tuple[np.ndarray, np.ndarray, tuple[Any, ...]]:
    """An episode's `params` and `start` vectors (`kernel.PARAMS`, `START`) and its vehicle
    model's code, `kernel.loop_for`'s `advance` and `rebound` (none: the kinematic models')."""
    vehicle = scenario.vehicle
    fields = vars(vehicle)
    values = {
        "dt_s": scenario.dt_s,
        "time_limit_s": scenario.time_limit_s,
        "goal_tolerance_m": scenario.goal_tolerance_m,
        "goal_pass": float(scenario.goal.mode == "pass"),
        "recovery_s": scenario.goal.recovery_s,
        "stuck_after_s": scenario.stuck_after_s,
        "max_speed_mps": vehicle.max_speed_mps,
        "max_reverse_speed_mps": vehicle.max_reverse_speed_mps,
        "max_accel_mps2": vehicle.max_accel_mps2,
        "max_decel_mps2": vehicle.max_decel_mps2,
        "max_curvature_1pm": vehicle.max_curvature_1pm,
        # the fields of one model only (a missing field costs pydantic ~60 µs to report)
        "max_yaw_rate_radps": fields.get("max_yaw_rate_radps", math.inf),
        "wheelbase_m": fields.get("wheelbase_m", 1.0),
        "max_steer_rad": fields.get("max_steer_rad", math.inf),
        "max_steer_rate_radps": fields.get("max_steer_rate_radps", math.inf),
        **controller_values(m.task.controller, m.vehicle),
        "model": 0.0,
        **dict(zip(kernel.STEERING_MAP, SteeringMap(1.0)[1:], strict=True)),  # kinematic
        "substep_s": 0.0,
    }
    car: tuple[float, ...] = ()
    code: tuple[Any, ...] = ()
    if isinstance(vehicle, DynamicConfig):
        # Imported here: CommonRoad's models are an extra, compiled only where one drives.
        from localmotion.run import compiled_vehicle

        dynamic, car = compiled_vehicle.kernel_values(vehicle)
        values.update(dynamic)
        code = (compiled_vehicle.advance, compiled_vehicle.REBOUND)
    s = m.state
    start = (s.pose.x_m, s.pose.y_m, s.pose.yaw_rad, s.speed_mps, s.time_s, s.steer_rad)
    params = np.array([*(values[name] for name in kernel.PARAMS), *car])
    return params, np.array((*start, s.yaw_rate_radps, s.slip_rad)), code


def controller_values(config: FollowerConfig, spec: VehicleSpec) -> dict[str, float]:
    """The parameters of `kernel.PARAMS` a controller's tick reads: the follower's and the
    vehicle spec's."""
    return {
        "bicycle": float(spec.kind == "bicycle"),
        "spec_curvature_1pm": spec.max_curvature_1pm,
        "target_speed_mps": config.target_speed_mps,
        "follower_tolerance_m": config.goal_tolerance_m,
        "stop_speed_mps": config.cusp_stop_speed_mps,
        "goal_decel_mps2": min(config.goal_decel_mps2, spec.max_decel_mps2),
    }
