"""The compiled loop's metrics (`localmotion.run.compiled._metrics`, reduced in compiled code)
against `episode_metrics` on logs no episode made: random values with NaNs, varying tick
lengths and compute times, hard brakes, one and two ticks, and no time passing."""

from __future__ import annotations

import math

import numpy as np
import pytest

from localmotion.geometry import Path
from localmotion.interfaces import Status
from localmotion.run import episode_metrics
from localmotion.run.compiled import _metrics
from localmotion.run.log import LOG_COLUMNS, TABLE_ROWS, TableLog

PATH = Path([(0.0, 0.0), (10.0, 0.0)])


def _log(ticks: int, seed: int, kind: str) -> TableLog:
    """A table of random columns: time steps of 0 to 0.2 s, speeds that drop hard at times,
    some NaN cross-track and heading errors."""
    rng = np.random.default_rng(seed)
    table = rng.normal(size=(TABLE_ROWS, ticks))
    column = {name: k for k, name in enumerate(LOG_COLUMNS)}
    table[column["time_s"]] = np.cumsum(rng.choice([0.0, 0.05, 0.2], size=ticks))
    table[column["speed_mps"]] = np.cumsum(rng.choice([-2.0, 0.1, 0.3], size=ticks))
    table[column["steer_rad"]] *= 0.01  # rates near the reversal dead-band
    table[column["compute_us"]] = rng.exponential(5.0, size=ticks)
    for name in ("cross_track_m", "heading_error_rad", "progress_m"):
        table[column[name], rng.random(ticks) < 0.1] = math.nan
    return TableLog(vehicle_kind=kind, table=table)


def _same(a: object, b: object) -> bool:
    if isinstance(a, float) and isinstance(b, float):
        if math.isnan(a) or math.isnan(b):
            return math.isnan(a) and math.isnan(b)
        return abs(a - b) <= 1e-9 * max(1.0, abs(a))
    return type(a) is type(b) and a == b


@pytest.mark.parametrize("kind", ["bicycle", "unicycle"])
@pytest.mark.parametrize("ticks", [1, 2, 3, 50, 1001])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_compiled_metrics_equal_episode_metrics(kind: str, ticks: int, seed: int) -> None:
    log = _log(ticks, seed, kind)
    for status in (Status.GOAL, Status.TIME_LIMIT):
        expected = episode_metrics(log, PATH, status)
        ours = _metrics(log, PATH, status)
        assert list(ours) == list(expected)
        differ = {k: (v, ours[k]) for k, v in expected.items() if not _same(v, ours[k])}
        assert not differ, f"{ticks} ticks, seed {seed}, {kind}: {differ}"


def test_a_log_without_time_passing_has_no_reversal_rate() -> None:
    log = _log(20, 0, "bicycle")
    log.table[LOG_COLUMNS.index("time_s")] = 3.0
    assert math.isnan(_metrics(log, PATH, Status.TIME_LIMIT)["steer_rate_reversals_per_s"])
    assert math.isnan(episode_metrics(log, PATH, Status.TIME_LIMIT)["steer_rate_reversals_per_s"])


def test_comfort_is_the_lateral_acceleration_and_its_rate() -> None:
    """On a circle of radius 5 m at 2 m/s the lateral acceleration is v²/R = 0.8 m/s² and
    steady (no jerk); a yaw rate that flips sign each 0.1 s tick is 16 m/s³ of jerk."""
    log = _log(101, 0, "bicycle")
    column = {name: k for k, name in enumerate(LOG_COLUMNS)}
    log.table[column["time_s"]] = np.arange(101) * 0.1
    log.table[column["speed_mps"]] = 2.0
    log.table[column["yaw_rate_radps"]] = 2.0 / 5.0
    for metrics in (episode_metrics(log, PATH, Status.GOAL), _metrics(log, PATH, Status.GOAL)):
        assert metrics["rms_lateral_accel_mps2"] == pytest.approx(0.8)
        assert metrics["rms_lateral_jerk_mps3"] == pytest.approx(0.0, abs=1e-12)
    log.table[column["yaw_rate_radps"]] = 0.4 * (-1.0) ** np.arange(101)
    assert _metrics(log, PATH, Status.GOAL)["rms_lateral_jerk_mps3"] == pytest.approx(16.0)
