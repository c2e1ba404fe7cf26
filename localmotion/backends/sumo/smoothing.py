"""Drivable reference paths: tight spots of a lane polyline smoothed to the ego's turning radius.

SUMO's junction lanes are coarse polylines and can bend tighter than a car turns. Wherever the
path, sampled every `SAMPLE_M`, turns tighter than `RADIUS_MARGIN` times the ego's minimum
turning radius, a window of `WINDOW_MARGIN_M` either side is relaxed (each point moved towards
the midpoint of its neighbours, the two end points at either side held so the path joins on with
its own heading) until it is that wide, never moving a point more than `MAX_SHIFT_M` from the
lane's own line. A turn that stays far tighter than the ego turns (a dead end's turnaround) is
refused. Done once when
the path is built, so a tick costs nothing more.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from localmotion.geometry.polyline import arclengths, points_at

SAMPLE_M = 0.5  # spacing of the samples the tight spots are found and smoothed on [m]
WINDOW_MARGIN_M = 10.0  # smoothed length either side of a tight spot [m]
MAX_SHIFT_M = 1.5  # farthest a smoothed point may move from the lane's line [m]
RADIUS_MARGIN = 1.15  # smooth to this multiple of the ego's minimum radius [1]
# A turn is refused below this share of the ego's minimum radius: tighter than that, the ego
# (which then turns on its own radius) would swing out about a lane's width beyond the shift.
MIN_RADIUS_SHARE = 0.6
RELAX = 0.5  # share of the way to its neighbours' midpoint a point moves per pass [1]
CHECK_EVERY = 5  # passes between checks of curvature and shift
MAX_PASSES = 4000  # passes before a window counts as not smoothable


class TooTightError(Exception):
    """A turn of the path that no smoothing within the lane makes wide enough."""

    def __init__(self, s_m: float, radius_m: float) -> None:
        super().__init__(f"a turn at {s_m:.1f} m of radius {radius_m:.2f} m")
        self.s_m = s_m  # arclength of the tightest point, on the path as built [m]
        self.radius_m = radius_m  # the widest radius reached there within the lane [m]


@dataclass(frozen=True, slots=True)
class Smoothed:
    """A smoothed polyline and how arclengths of the original map onto it."""

    points: np.ndarray  # N x 2 [m]
    old_s_m: np.ndarray  # arclengths on the original where windows start and end, in order [m]
    new_s_m: np.ndarray  # the same places on the smoothed polyline [m]

    def s_on_smoothed(self, s_m: float) -> float:
        """Arclength on the smoothed polyline of the place at `s_m` on the original [m]."""
        return float(np.interp(s_m, self.old_s_m, self.new_s_m))


def turn_curvature(points: np.ndarray) -> np.ndarray:
    """|curvature| at each inner point: its turn over the mean of its two segments [1/m]."""
    d = np.diff(points, axis=0)
    heading = np.arctan2(d[:, 1], d[:, 0])
    turn = np.abs((np.diff(heading) + np.pi) % (2.0 * np.pi) - np.pi)
    seg = np.hypot(d[:, 0], d[:, 1])
    return turn / np.maximum(0.5 * (seg[:-1] + seg[1:]), 1e-9)


def _windows(kappa: np.ndarray, limit: float, margin: int, count: int) -> list[tuple[int, int]]:
    """Sample index ranges [a, b] around every inner sample above `limit`, merged where less
    than `margin` apart (a vertex left between two windows would join them at a kink)."""
    ranges: list[tuple[int, int]] = []
    for i in (np.flatnonzero(kappa > limit) + 1).tolist():
        a, b = max(0, i - margin), min(count - 1, i + margin)
        if ranges and a <= ranges[-1][1] + margin:
            ranges[-1] = (ranges[-1][0], b)
        else:
            ranges.append((a, b))
    return ranges


def _relaxed(original: np.ndarray, goal_1pm: float) -> tuple[np.ndarray, float]:
    """`original` relaxed until no inner point turns tighter than 1/`goal_1pm`, or as far as
    the shift bound lets it; and the tightest curvature left [1/m]."""
    points, best = original, turn_curvature(original).max(initial=0.0)
    state = original.copy()
    for k in range(MAX_PASSES):
        if k % CHECK_EVERY == 0:
            shift = np.sqrt(((state[:, None, :] - original[None, :, :]) ** 2).sum(-1)).min(1)
            if shift.max() > MAX_SHIFT_M:
                break
            peak = turn_curvature(state).max(initial=0.0)
            if peak < best:
                points, best = state.copy(), peak
            if peak <= goal_1pm:
                break
        inner = state[2:-2]
        inner += RELAX * (0.5 * (state[1:-3] + state[3:-1]) - inner)
    return points, float(best)


def smooth_tight_turns(points: np.ndarray, min_radius_m: float) -> Smoothed:
    """`points` with every turn tighter than `RADIUS_MARGIN` × `min_radius_m` widened (see the
    module's docstring), as far as `MAX_SHIFT_M` allows; `TooTightError` where a turn stays
    tighter than `MIN_RADIUS_SHARE` × `min_radius_m`."""
    s = arclengths(points)
    stations = np.append(np.arange(0.0, s[-1], SAMPLE_M), s[-1])
    dense = points_at(points, s, stations)
    goal, limit = 1.0 / (RADIUS_MARGIN * min_radius_m), 1.0 / (MIN_RADIUS_SHARE * min_radius_m)
    margin = round(WINDOW_MARGIN_M / SAMPLE_M)
    windows = _windows(turn_curvature(dense), goal, margin, len(stations))
    if not windows:
        return Smoothed(points, np.array([0.0, s[-1]]), np.array([0.0, s[-1]]))
    pieces, old_s, new_s = [], [0.0], [0.0]
    done = 0.0  # arclength of the original reached so far
    for a, b in windows:
        window = dense[a : b + 1]
        smoothed, peak_1pm = _relaxed(window, goal) if b - a >= 4 else (window, np.inf)
        if peak_1pm > limit:
            worst = int(np.argmax(turn_curvature(smoothed))) + 1
            raise TooTightError(float(stations[a + worst]), 1.0 / peak_1pm)
        pieces.append(points[(s > done) & (s < stations[a])])
        pieces.append(smoothed)
        new_start = new_s[-1] + stations[a] - old_s[-1]
        old_s += [float(stations[a]), float(stations[b])]
        new_s += [new_start, new_start + float(arclengths(smoothed)[-1])]
        done = float(stations[b])
    pieces.append(points[s > done])
    old_s.append(float(s[-1]))
    new_s.append(new_s[-1] + float(s[-1]) - old_s[-2])
    head = points[:1] if windows[0][0] > 0 else np.empty((0, 2))
    return Smoothed(np.vstack([head, *pieces]), np.array(old_s), np.array(new_s))
