"""What happened when, read from an episode's log: stops, reversing, direction changes.

These are the marks plots and recordings put on the map and on the time axis; each is computed
from the logged columns alone, so it is the same for every backend and controller.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from localmotion.interfaces import StopReason

STOP_SPEED_MPS = 0.1  # below this the vehicle counts as standing [m/s]
MIN_STOP_S = 1.0  # standing shorter than this is not a stop [s]
MOVING_SPEED_MPS = 0.05  # |speed| above this has a direction of travel [m/s]
NEAR_M = 15.0  # a stop point or a leader this close holds a standing vehicle [m]


class Interval(NamedTuple):
    """A stretch of the episode: ticks [first, last] and their times [s]."""

    first: int
    last: int
    start_s: float
    end_s: float

    @property
    def duration_s(self) -> float:
        """Length of the stretch [s]."""
        return self.end_s - self.start_s


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """(first, last) index of every run of True in `mask`."""
    padded = np.concatenate([[False], mask, [False]]).astype(np.int8)
    edges = np.flatnonzero(np.diff(padded))
    return [(int(a), int(b) - 1) for a, b in zip(edges[::2], edges[1::2], strict=True)]


def stops(time_s: np.ndarray, speed_mps: np.ndarray) -> list[Interval]:
    """Where the vehicle stood still for at least `MIN_STOP_S` after it first moved."""
    moving = np.flatnonzero(np.abs(speed_mps) > STOP_SPEED_MPS)
    if not moving.size:
        return []
    standing = np.abs(speed_mps) <= STOP_SPEED_MPS
    standing[: moving[0]] = False  # waiting at the start is not a stop
    found = []
    for first, last in _runs(standing):
        end = min(last + 1, len(time_s) - 1)  # the stop lasts until the next tick moves
        interval = Interval(first, last, float(time_s[first]), float(time_s[end]))
        if interval.duration_s >= MIN_STOP_S - 1e-9:
            found.append(interval)
    return found


def why_stopped(cols: dict[str, np.ndarray], stop: Interval) -> str:
    """What held the vehicle during `stop`, from the logged surroundings: the reason of the
    stop point just ahead ('red light', 'yield'…), a vehicle just ahead, or '' if neither."""
    ticks = slice(stop.first, stop.last + 1)
    reasons, distance = cols.get("stop_reason"), cols.get("stop_distance_m")
    if reasons is not None and distance is not None:
        near = np.isfinite(reasons[ticks]) & (distance[ticks] < NEAR_M)
        if near.any():
            code = int(np.bincount(reasons[ticks][near].astype(int)).argmax())
            return list(StopReason)[code].value.replace("_", " ")
    gap = cols.get("leader_gap_m")
    if gap is not None and np.any(gap[ticks] < NEAR_M):
        return "behind a vehicle"
    return ""


def reversing(time_s: np.ndarray, speed_mps: np.ndarray) -> list[Interval]:
    """Stretches driven backwards (negative speed)."""
    return [
        Interval(a, b, float(time_s[a]), float(time_s[min(b + 1, len(time_s) - 1)]))
        for a, b in _runs(speed_mps < -MOVING_SPEED_MPS)
    ]


def direction_changes(speed_mps: np.ndarray) -> list[int]:
    """Ticks where the direction of travel flips (the vehicle at a cusp), first tick after."""
    direction = np.sign(np.where(np.abs(speed_mps) > MOVING_SPEED_MPS, speed_mps, 0.0))
    changes = []
    last = 0.0
    for k, d in enumerate(direction):
        if d != 0.0:
            if last != 0.0 and d != last:
                changes.append(k)
            last = d
    return changes


def finite_fraction(values: np.ndarray) -> float:
    """Share of finite values (0 for an empty column)."""
    return float(np.isfinite(values).mean()) if len(values) else 0.0


def reference_point_label(lookahead_m: np.ndarray) -> str:
    """What the logged aim points are: a controller that reports a lookahead distance aims at
    lookahead points; one that does not (Stanley) reports the path point its law is
    evaluated at."""
    if finite_fraction(lookahead_m) > 0.0:
        return "lookahead points"
    return "reference points (where the law measures its error)"
