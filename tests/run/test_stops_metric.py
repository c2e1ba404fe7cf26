"""The `stops` metric: how many times the ego came to a standstill (below 0.1 m/s for 1 s)."""

from __future__ import annotations

import numpy as np

from localmotion.run.metrics import stops

TIME_S = np.arange(100) * 0.1


def _speeds(*standing: tuple[int, int]) -> np.ndarray:
    speed = np.full(100, 5.0)
    for first, end in standing:
        speed[first:end] = 0.05
    return speed


def test_a_standstill_of_a_second_or_more_is_a_stop() -> None:
    assert stops(_speeds(), TIME_S) == 0
    assert stops(_speeds((20, 35)), TIME_S) == 1  # 1.5 s
    assert stops(_speeds((20, 35), (50, 55)), TIME_S) == 1  # 0.5 s is a pause, not a stop
    assert stops(_speeds((20, 30), (50, 70)), TIME_S) == 2


def test_waiting_to_depart_is_no_stop_and_the_last_one_counts_once_long_enough() -> None:
    assert stops(_speeds((0, 30)), TIME_S) == 0
    assert stops(_speeds((0, 30), (40, 60)), TIME_S) == 1
    assert stops(_speeds((91, 100)), TIME_S) == 0  # 0.8 s before the episode ends
    assert stops(_speeds((88, 100)), TIME_S) == 1  # 1.1 s
