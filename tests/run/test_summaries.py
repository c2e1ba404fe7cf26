"""The compiled reductions of the metrics against their numpy statements, on columns with NaN
and infinite entries, empty and one-tick columns included."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from localmotion.run import summaries

VALUE = st.one_of(st.floats(-1e6, 1e6), st.just(math.nan), st.just(math.inf), st.just(-math.inf))
COLUMN = st.integers(0, 40).flatmap(lambda n: arrays(np.float64, n, elements=VALUE))


def _same(a: float, b: float) -> bool:
    if a == b:
        return True
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    return abs(a - b) <= 1e-12 * max(1.0, abs(a))


def _times(n: int, seed: int) -> np.ndarray:
    steps = np.random.default_rng(seed).choice([0.0, 1e-13, 0.02, 0.05], size=n)
    return np.cumsum(steps)


def _rate(values: np.ndarray, t: np.ndarray) -> np.ndarray:
    with np.errstate(invalid="ignore", over="ignore"):
        return np.diff(values) / np.maximum(np.diff(t), 1e-12)


@given(COLUMN)
def test_finite_reductions(values: np.ndarray) -> None:
    finite = values[np.isfinite(values)]
    rms = float(np.sqrt(np.mean(finite**2))) if finite.size else math.nan
    largest = float(np.max(np.abs(finite))) if finite.size else math.nan
    smallest = float(np.min(finite)) if finite.size else math.nan
    assert _same(summaries.rms(values), rms)
    assert _same(summaries.max_abs(values), largest)
    assert _same(summaries.finite_min(values), smallest)
    not_nan = values[~np.isnan(values)]
    assert _same(summaries.nan_max(values), float(not_nan.max()) if not_nan.size else math.nan)


@given(COLUMN, st.integers(0, 3))
def test_rates_reversals_and_brakes(values: np.ndarray, seed: int) -> None:
    t = _times(values.size, seed)
    with np.errstate(invalid="ignore", over="ignore"):
        rate = _rate(values, t) if values.size > 1 else np.empty(0)
    finite = rate[np.isfinite(rate)]
    rms = float(np.sqrt(np.mean(finite**2))) if finite.size else math.nan
    assert _same(summaries.rms_rate(values, t), rms)
    signs = np.sign(rate[np.isfinite(rate) & (np.abs(rate) > 0.01)])
    duration = float(t[-1] - t[0]) if t.size > 1 else 0.0
    expected = np.count_nonzero(signs[1:] != signs[:-1]) / duration if duration > 0 else math.nan
    assert _same(summaries.reversals_per_s(values, t, 0.01), expected)
    with np.errstate(invalid="ignore"):
        hard = -rate > 3.0
    assert summaries.brake_onsets(values, t, 3.0) == np.count_nonzero(hard[1:] & ~hard[:-1])


@given(st.integers(0, 30), st.integers(0, 5))
def test_travelled_distance_and_time_to_collision(n: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    x, y = rng.normal(size=(2, n))
    steps = np.hypot(np.diff(x), np.diff(y))
    assert _same(summaries.travelled_m(x, y), float(np.sum(steps)))
    gap, speed, lead = rng.normal(5.0, 3.0, size=(3, n))
    gap[rng.random(n) < 0.3] = math.nan
    closing = speed - lead
    with np.errstate(invalid="ignore", divide="ignore"):
        ttc = np.where(closing > 0.1, gap / closing, math.nan)
    finite = ttc[np.isfinite(ttc)]
    expected = float(finite.min()) if finite.size else math.nan
    assert _same(summaries.min_time_to_collision(gap, speed, lead, 0.1), expected)


@given(arrays(np.float64, st.integers(0, 50), elements=st.floats(-1e6, 1e6)))
def test_mean_and_95th_percentile_as_numpy(values: np.ndarray) -> None:
    mean, p95 = summaries.mean_and_p95(values)
    if not values.size:
        assert math.isnan(mean) and math.isnan(p95)
        return
    scale = max(1.0, float(np.max(np.abs(values))))
    assert abs(mean - float(np.mean(values))) <= 1e-12 * scale
    assert abs(p95 - float(np.percentile(values, 95))) <= 1e-12 * scale
