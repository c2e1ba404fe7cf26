"""The reductions of `localmotion.run.metrics` over a compiled-loop episode's log (numba).

`figures` computes, in one pass per column and without temporaries, what `episode_metrics`
reduces a log to (`metrics.FIGURES`, in that order), plus the hard brakes of
`traffic_metrics`: the compiled loop's episodes would otherwise spend as long in some forty
numpy calls on their log as in the loop itself. `tests/run/test_batch.py` holds the metrics
made from them to the scalar loop's (every metric within 1e-9).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from localmotion.run.log import LOG_COLUMNS
from localmotion.run.metrics import FIGURES, REVERSAL_DEADBAND
from localmotion.run.traffic import HARD_BRAKE_MPS2

FIGURE_COUNT = len(FIGURES) + 1  # and the hard brakes, last
_T, _X, _Y, _SPEED, _STEER, _YAW_RATE, _KAPPA, _PROGRESS, _CROSS, _HEADING, _COMPUTE = (
    LOG_COLUMNS.index(name)
    for name in (
        "time_s",
        "x_m",
        "y_m",
        "speed_mps",
        "steer_rad",
        "yaw_rate_radps",
        "cmd_curvature_1pm",
        "progress_m",
        "cross_track_m",
        "heading_error_rad",
        "compute_us",
    )
)
_MIN_DT_S = 1e-12  # `metrics._rate`'s floor on a tick's duration

_jit = numba.njit(cache=True, nogil=True, error_model="numpy")


@_jit
def _rms(values: np.ndarray) -> float:
    """`metrics._rms`: over the finite values, NaN if none."""
    total, count = 0.0, 0
    for value in values:
        if math.isfinite(value):
            total += value * value
            count += 1
    return math.sqrt(total / count) if count else math.nan


@numba.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _rate(values: np.ndarray, time_s: np.ndarray, k: int) -> float:
    """`metrics._rate`'s k-th value: the finite difference over the tick's duration."""
    return (values[k + 1] - values[k]) / max(time_s[k + 1] - time_s[k], _MIN_DT_S)


@_jit
def _rms_rate(values: np.ndarray, time_s: np.ndarray) -> float:
    """`metrics._rms` of `metrics._rate`."""
    total, count = 0.0, 0
    for k in range(values.size - 1):
        rate = _rate(values, time_s, k)
        if math.isfinite(rate):
            total += rate * rate
            count += 1
    return math.sqrt(total / count) if count else math.nan


@_jit
def _reversals_per_s(values: np.ndarray, time_s: np.ndarray) -> float:
    """`metrics._reversals_per_s`: sign reversals of the rate outside the dead-band."""
    duration_s = time_s[-1] - time_s[0] if time_s.size > 1 else 0.0
    if duration_s <= 0.0:
        return math.nan
    reversals, last = 0, 0.0
    for k in range(values.size - 1):
        rate = _rate(values, time_s, k)
        if math.isfinite(rate) and abs(rate) > REVERSAL_DEADBAND:
            sign = 1.0 if rate > 0.0 else -1.0
            if last != 0.0 and sign != last:
                reversals += 1
            last = sign
    return reversals / duration_s


@_jit
def _p95(values: np.ndarray) -> float:
    """`np.percentile(values, 95)` (linear interpolation, as numpy's `_lerp` rounds it)."""
    if values.min() == values.max():  # the compiled loop's: one time a tick for the episode
        return values[0]
    ordered = np.sort(values)
    index = 0.95 * (values.size - 1)
    below = min(math.floor(index), values.size - 1)
    above = min(below + 1, values.size - 1)
    a, b, t = ordered[below], ordered[above], index - below
    step = b - a
    return b - step * (1.0 - t) if t >= 0.5 else a + step * t


@_jit
def _hard_brakes(speed: np.ndarray, time_s: np.ndarray) -> int:
    """`traffic_metrics`'s hard brakes: onsets of deceleration over `HARD_BRAKE_MPS2`."""
    onsets, braking = 0, False
    for k in range(speed.size - 1):
        now = -_rate(speed, time_s, k) > HARD_BRAKE_MPS2
        if now and not braking and k > 0:
            onsets += 1
        braking = now
    return onsets


@_jit
def figures(log: np.ndarray, unicycle: bool, out: np.ndarray) -> None:
    """`metrics.FIGURES` and the hard brakes of the log `log` (a row per column of
    `LOG_COLUMNS`, a column per tick, at least one tick) into `out`."""
    t, ticks = log[_T], log.shape[1]
    distance, largest, progress = 0.0, -math.inf, -math.inf
    for k in range(ticks):
        if k > 0:  # within an ulp of np.hypot, and cheaper
            dx, dy = log[_X, k] - log[_X, k - 1], log[_Y, k] - log[_Y, k - 1]
            distance += math.sqrt(dx * dx + dy * dy)
        cross = log[_CROSS, k]
        if math.isfinite(cross) and abs(cross) > largest:
            largest = abs(cross)
        if log[_PROGRESS, k] > progress:
            progress = log[_PROGRESS, k]
    out[0], out[1], out[3] = t[ticks - 1], ticks, distance
    out[2] = progress if progress > -math.inf else math.nan  # np.nanmax's
    out[4] = _rms(log[_CROSS])
    out[5] = largest if largest >= 0.0 else math.nan
    out[6] = _rms(log[_HEADING])
    out[7] = _rms_rate(log[_KAPPA], t)
    out[8] = math.nan if unicycle else _rms_rate(log[_STEER], t)  # no steering angle
    out[9] = _reversals_per_s(log[_KAPPA] if unicycle else log[_STEER], t)
    lateral = log[_SPEED] * log[_YAW_RATE]  # `metrics`' lateral acceleration [m/s²]
    out[10] = _rms(lateral)
    out[11] = _rms_rate(lateral, t)
    out[12] = np.mean(log[_COMPUTE])
    out[13] = _p95(log[_COMPUTE])
    out[14] = _hard_brakes(log[_SPEED], t)
