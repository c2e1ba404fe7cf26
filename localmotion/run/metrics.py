"""Per-episode metrics, computed from the logged episode the same way for every backend."""

from __future__ import annotations

import math
from collections.abc import Collection

from localmotion.geometry import Path
from localmotion.interfaces import Status
from localmotion.run import summaries
from localmotion.run.log import EpisodeLog
from localmotion.run.traffic import traffic_metrics

Metrics = dict[str, float | int | bool | str]

# Steering rates smaller than this have no direction for `steer_rate_reversals_per_s`, so the
# numeric noise of a steady turn (~1e-3 rad/s on a polyline) is not counted as chatter
# [rad/s; 1/(m·s) for the curvature command of a unicycle].
REVERSAL_DEADBAND = 0.01


def episode_metrics(
    log: EpisodeLog, path: Path, status: Status, length_extras: Collection[str] = ()
) -> Metrics:
    """RMS/max cross-track, RMS heading error, goal and time to goal, smoothness, compute cost.

    Rates are finite differences of the logged commands/states. Steering chatter counts the
    reversals of the steering angle's rate (of the commanded curvature's on a unicycle, which
    has no steering angle). The backend extras named in `length_extras` (what the backend
    declares lengths, e.g. `lane_offset_m`) also get `rms_…` and `max_abs_…` entries.
    """
    cols = log.columns()
    t = cols["time_s"]
    final_time = float(t[-1]) if len(t) else 0.0
    reached = status is Status.GOAL
    mean_compute_us, p95_compute_us = summaries.mean_and_p95(cols["compute_us"])
    collisions = sum(1 for _, event in log.events if event == "collision")
    steering = cols["cmd_curvature_1pm" if log.vehicle_kind == "unicycle" else "steer_rad"]
    metrics: Metrics = {
        "status": status.value,
        "goal_reached": reached,
        "time_to_goal_s": final_time if reached else math.nan,
        "duration_s": final_time,
        "ticks": len(t),
        "completion": summaries.nan_max(cols["progress_m"]) / path.length_m if len(t) else 0.0,
        "distance_m": summaries.travelled_m(cols["x_m"], cols["y_m"]),
        "rms_cross_track_m": summaries.rms(cols["cross_track_m"]),
        "max_cross_track_m": summaries.max_abs(cols["cross_track_m"]),
        "rms_heading_error_rad": summaries.rms(cols["heading_error_rad"]),
        "rms_curvature_rate_1pms": summaries.rms_rate(cols["cmd_curvature_1pm"], t),
        "rms_steer_rate_radps": summaries.rms_rate(cols["steer_rad"], t),
        "steer_rate_reversals_per_s": summaries.reversals_per_s(steering, t, REVERSAL_DEADBAND),
        "collisions": collisions,
        "mean_compute_us": mean_compute_us,
        "p95_compute_us": p95_compute_us,
    }
    metrics.update(traffic_metrics(cols))
    for name in log.extras:
        if name in length_extras:
            metrics[f"rms_{name}"] = summaries.rms(cols[name])
            metrics[f"max_abs_{name}"] = summaries.max_abs(cols[name])
    return metrics
