"""The reductions the metrics make of a logged column, compiled (numba): one pass each, no
temporary arrays, the same for every backend and engine. NaN and inf entries are left out
where a summary says "finite"."""

from __future__ import annotations

import math

import numba
import numpy as np

_jit = numba.njit(cache=True, nogil=True)


@_jit
def rms(values: np.ndarray) -> float:
    """Root mean square of the finite entries (NaN if none)."""
    total, count = 0.0, 0
    for value in values:
        if math.isfinite(value):
            total += value * value
            count += 1
    return math.sqrt(total / count) if count else math.nan


@_jit
def max_abs(values: np.ndarray) -> float:
    """Largest |value| of the finite entries (NaN if none)."""
    largest, count = 0.0, 0
    for value in values:
        if math.isfinite(value):
            largest = max(largest, abs(value))
            count += 1
    return largest if count else math.nan


@_jit
def finite_min(values: np.ndarray) -> float:
    """Smallest finite entry (NaN if none)."""
    smallest = math.inf
    for value in values:
        if math.isfinite(value) and value < smallest:
            smallest = value
    return smallest if math.isfinite(smallest) else math.nan


@_jit
def nan_max(values: np.ndarray) -> float:
    """Largest entry that is not NaN (NaN if all are)."""
    largest = math.nan
    for value in values:
        if not math.isnan(value) and not value <= largest:
            largest = value
    return largest


@_jit
def _rate(values: np.ndarray, time_s: np.ndarray, k: int) -> float:
    """The finite difference from tick k to k + 1 (time steps floored at 1e-12 s)."""
    return (values[k + 1] - values[k]) / max(time_s[k + 1] - time_s[k], 1e-12)


@_jit
def rms_rate(values: np.ndarray, time_s: np.ndarray) -> float:
    """RMS of the finite rates of `values` (NaN with fewer than two ticks)."""
    total, count = 0.0, 0
    for k in range(len(values) - 1):
        rate = _rate(values, time_s, k)
        if math.isfinite(rate):
            total += rate * rate
            count += 1
    return math.sqrt(total / count) if count else math.nan


@_jit
def reversals_per_s(values: np.ndarray, time_s: np.ndarray, deadband: float) -> float:
    """Sign reversals per second of the rate of `values`, ignoring finite rates within
    `deadband` (NaN when the log spans no time)."""
    duration_s = time_s[-1] - time_s[0] if len(time_s) > 1 else 0.0
    if not duration_s > 0.0:
        return math.nan
    reversals, last_sign = 0, 0.0
    for k in range(len(values) - 1):
        rate = _rate(values, time_s, k)
        if math.isfinite(rate) and abs(rate) > deadband:
            sign = 1.0 if rate > 0.0 else -1.0
            if last_sign != 0.0 and sign != last_sign:
                reversals += 1
            last_sign = sign
    return reversals / duration_s


@_jit
def travelled_m(x_m: np.ndarray, y_m: np.ndarray) -> float:
    """Length of the polyline through the logged positions [m]."""
    total = 0.0
    for k in range(len(x_m) - 1):
        total += math.hypot(x_m[k + 1] - x_m[k], y_m[k + 1] - y_m[k])
    return total


@_jit
def brake_onsets(speed_mps: np.ndarray, time_s: np.ndarray, hard_mps2: float) -> int:
    """How many times the deceleration rises above `hard_mps2` (above it from the first
    step does not count)."""
    onsets, was_hard = 0, True
    for k in range(len(speed_mps) - 1):
        hard = -_rate(speed_mps, time_s, k) > hard_mps2
        if hard and not was_hard:
            onsets += 1
        was_hard = hard
    return onsets


@_jit
def min_time_to_collision(
    gap_m: np.ndarray, speed_mps: np.ndarray, leader_mps: np.ndarray, closing_mps: float
) -> float:
    """Smallest finite gap / closing speed over the ticks closing faster than `closing_mps`."""
    smallest = math.inf
    for k in range(len(gap_m)):
        closing = speed_mps[k] - leader_mps[k]
        if closing > closing_mps:
            ttc = gap_m[k] / closing
            if math.isfinite(ttc) and ttc < smallest:
                smallest = ttc
    return smallest if math.isfinite(smallest) else math.nan


@_jit
def mean_and_p95(values: np.ndarray) -> tuple[float, float]:
    """The mean and the 95th percentile (numpy's default, linear interpolation between the
    closest ranks) of `values` (NaN if empty)."""
    if len(values) == 0:
        return math.nan, math.nan
    ordered = np.sort(values)
    rank = (len(values) - 1) * 0.95
    below = math.floor(rank)
    above = min(below + 1, len(values) - 1)
    weight = rank - below
    a, b = ordered[below], ordered[above]
    p95 = a + (b - a) * weight if weight < 0.5 else b - (b - a) * (1.0 - weight)
    return values.sum() / len(values), p95
