"""Arclength, sampling and cutting of raw polylines (N x 2 arrays of points [m]).

The building blocks `Path` and the backends share when they turn simulator shapes into
reference paths; none of them validates its input (a `Path` does).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike


def segment_lengths(points_m: np.ndarray) -> np.ndarray:
    """Length of each of the polyline's N - 1 segments [m]."""
    deltas = np.diff(points_m, axis=0)
    return np.hypot(deltas[:, 0], deltas[:, 1])


def arclengths(points_m: np.ndarray) -> np.ndarray:
    """Arclength at each of the N points, from 0 at the first [m]."""
    return np.concatenate([[0.0], np.cumsum(segment_lengths(points_m))])


def points_at(points_m: np.ndarray, s_m: np.ndarray, stations_m: ArrayLike) -> np.ndarray:
    """The points (M x 2) at arclengths `stations_m`, given the points' arclengths `s_m`.

    Linear along each segment; stations before the start or past the end give that end.
    """
    return np.column_stack(
        [np.interp(stations_m, s_m, points_m[:, 0]), np.interp(stations_m, s_m, points_m[:, 1])]
    )


def cut_at(points_m: np.ndarray, length_m: float, s_m: np.ndarray | None = None) -> np.ndarray:
    """The polyline up to arclength `length_m`, its last point interpolated there.

    The whole polyline when `length_m` reaches its end. `s_m`: the points' arclengths, if known.
    """
    s = arclengths(points_m) if s_m is None else s_m
    if length_m >= s[-1]:
        return points_m
    keep = s < length_m
    return np.vstack([points_m[keep], points_at(points_m, s, [length_m])])
