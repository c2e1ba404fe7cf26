"""Per-episode metrics, computed from the logged episode the same way for every backend."""

from __future__ import annotations

import math
from collections.abc import Collection

import numpy as np

from localmotion.geometry import Path
from localmotion.interfaces import Status
from localmotion.run.log import EpisodeLog
from localmotion.run.traffic import (
    STANDSTILL_MPS,
    hard_brakes,
    quiet_traffic_metrics,
    traffic_metrics,
)

Metrics = dict[str, float | int | bool | str]

# Steering rates smaller than this have no direction for `steer_rate_reversals_per_s`, so the
# numeric noise of a steady turn (~1e-3 rad/s on a polyline) is not counted as chatter
# [rad/s; 1/(m·s) for the curvature command of a unicycle].
REVERSAL_DEADBAND = 0.01
STOP_MIN_S = 1.0  # a standstill this long (speed below STANDSTILL_MPS) is a stop [s]


def _rms(values: np.ndarray) -> float:
    finite = values[np.isfinite(values)]
    return float(np.sqrt(np.mean(finite**2))) if finite.size else math.nan


def _max_abs(values: np.ndarray) -> float:
    finite = values[np.isfinite(values)]
    return float(np.max(np.abs(finite))) if finite.size else math.nan


def _rate(values: np.ndarray, time_s: np.ndarray) -> np.ndarray:
    if len(values) < 2:
        return np.empty(0)
    return np.diff(values) / np.maximum(np.diff(time_s), 1e-12)


def _reversals_per_s(values: np.ndarray, time_s: np.ndarray) -> float:
    """Sign reversals of the rate of `values` per second, ignoring rates inside the dead-band."""
    duration_s = float(time_s[-1] - time_s[0]) if len(time_s) > 1 else 0.0
    if duration_s <= 0.0:
        return math.nan
    rate = _rate(values, time_s)
    signs = np.sign(rate[np.isfinite(rate) & (np.abs(rate) > REVERSAL_DEADBAND)])
    return float(np.count_nonzero(signs[1:] != signs[:-1])) / duration_s


def stops(speed_mps: np.ndarray, time_s: np.ndarray) -> int:
    """How many times the vehicle came to a standstill: its speed below `STANDSTILL_MPS`
    (0.1 m/s) for at least `STOP_MIN_S` (1 s); standing from the first tick (waiting to
    depart) is no stop, and the last one counts once it has lasted `STOP_MIN_S`."""
    still = np.abs(speed_mps) < STANDSTILL_MPS
    edges = np.flatnonzero(np.diff(still.astype(np.int8)))  # the tick before each change
    starts = [int(k) + 1 for k in edges if still[k + 1]]
    ends = [int(k) + 1 for k in edges if not still[k + 1]]  # the first tick moving again
    if still[0]:
        ends = ends[1:]  # the departure's standstill
    last = len(time_s) - 1
    return sum(
        1
        for k, start in enumerate(starts)
        if time_s[ends[k] if k < len(ends) else last] - time_s[start] >= STOP_MIN_S - 1e-9
    )


def episode_metrics(
    log: EpisodeLog, path: Path, status: Status, length_extras: Collection[str] = ()
) -> Metrics:
    """RMS/max cross-track, RMS heading error, goal and time to goal, smoothness, compute cost.

    Rates are finite differences of the logged commands/states; the steering rate is NaN on a
    unicycle, which has no steering angle. Steering chatter counts the
    reversals of the steering angle's rate (of the commanded curvature's on a unicycle, which
    has no steering angle). Comfort: the lateral acceleration v·ω and its rate, the lateral
    jerk (as Nav2's controller benchmarks report them). The backend extras named in
    `length_extras` (what the backend declares lengths, e.g. `lane_offset_m`) also get
    `rms_…` and `max_abs_…` entries.
    """
    cols = log.columns()
    t = cols["time_s"]
    compute = cols["compute_us"]
    unicycle = log.vehicle_kind == "unicycle"
    steering = cols["cmd_curvature_1pm" if unicycle else "steer_rad"]
    xy = np.column_stack([cols["x_m"], cols["y_m"]])
    lateral = cols["speed_mps"] * cols["yaw_rate_radps"]  # lateral acceleration v·ω [m/s²]
    figures = {
        "duration_s": float(t[-1]) if len(t) else 0.0,
        "ticks": len(t),
        "max_progress_m": float(np.nanmax(cols["progress_m"])) if len(t) else 0.0,
        "distance_m": float(np.sum(np.hypot(*np.diff(xy, axis=0).T))) if len(xy) > 1 else 0.0,
        "rms_cross_track_m": _rms(cols["cross_track_m"]),
        "max_cross_track_m": _max_abs(cols["cross_track_m"]),
        "rms_heading_error_rad": _rms(cols["heading_error_rad"]),
        "rms_curvature_rate_1pms": _rms(_rate(cols["cmd_curvature_1pm"], t)),
        # A unicycle has no steering angle: undefined, not 0.
        "rms_steer_rate_radps": math.nan if unicycle else _rms(_rate(cols["steer_rad"], t)),
        "steer_rate_reversals_per_s": _reversals_per_s(steering, t),
        "rms_lateral_accel_mps2": _rms(lateral),
        "rms_lateral_jerk_mps3": _rms(_rate(lateral, t)),
        "mean_compute_us": float(np.mean(compute)) if len(compute) else math.nan,
        "p95_compute_us": float(np.percentile(compute, 95)) if len(compute) else math.nan,
    }
    metrics = assemble_metrics(figures, path, status, log.events)
    if log.traffic:
        metrics.update(traffic_metrics(cols))
        metrics["stops"] = stops(cols["speed_mps"], t)
    else:  # the traffic columns are NaN: only the ego's own braking counts
        metrics.update(quiet_traffic_metrics(hard_brakes(cols["speed_mps"], t)))
    for name in log.extras:
        if name in length_extras:
            metrics[f"rms_{name}"] = _rms(cols[name])
            metrics[f"max_abs_{name}"] = _max_abs(cols[name])
    return metrics


def assemble_metrics(
    figures: dict[str, float], path: Path, status: Status, events: list[tuple[float, str]]
) -> Metrics:
    """An episode's metrics, in their order, from the reductions of its log (`FIGURES`)."""
    reached = status is Status.GOAL
    final_time = figures["duration_s"]
    ticks = int(figures["ticks"])
    return {
        "status": status.value,
        "goal_reached": reached,
        "time_to_goal_s": final_time if reached else math.nan,
        "duration_s": final_time,
        "ticks": ticks,
        "completion": figures["max_progress_m"] / path.length_m if ticks else 0.0,
        **{name: figures[name] for name in _TRACKING},
        "collisions": sum(1 for _, event in events if event == "collision"),
        "red_passes": sum(1 for _, event in events if event == "red_pass"),
        **{name: figures[name] for name in _COMPUTE},
    }


_TRACKING = (
    "distance_m",
    "rms_cross_track_m",
    "max_cross_track_m",
    "rms_heading_error_rad",
    "rms_curvature_rate_1pms",
    "rms_steer_rate_radps",
    "steer_rate_reversals_per_s",
    "rms_lateral_accel_mps2",
    "rms_lateral_jerk_mps3",
)
_COMPUTE = ("mean_compute_us", "p95_compute_us")
# The reductions of a log the metrics are made of (`assemble_metrics` reads them by name;
# `localmotion.run.compiled_metrics` computes them in this order).
FIGURES = ("duration_s", "ticks", "max_progress_m", *_TRACKING, *_COMPUTE)
