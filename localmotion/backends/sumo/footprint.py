"""The ego's body swept along its reference path, and how close another body comes to it.

In a turn the ego's body does not lie along its path: the front swings out over the path's
side, and the path (the rear axle's) runs inside the line the front bumper follows. Whether a
car standing beside the way can be passed is therefore judged on the ego's body at its poses
along the path (rear axle on the path, heading along it), not on a band around the path.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from localmotion.geometry import Path
from localmotion.geometry.polyline import points_at

SAMPLE_STEP_M = 0.5  # the ego's body is placed along the path this often [m]


def swept_bodies(
    path: Path, s_from_m: float, s_to_m: float, ahead_m: float, behind_m: float, width_m: float
) -> tuple[np.ndarray, np.ndarray]:
    """(rear-axle places along `path` every `SAMPLE_STEP_M` from `s_from_m` to `s_to_m` [m],
    the ego's body at each: corners in driving order around it, shape (N, 4, 2)); the body
    reaches `ahead_m` before and `behind_m` behind the rear axle, `width_m` wide."""
    count = max(2, int(np.ceil((s_to_m - s_from_m) / SAMPLE_STEP_M)) + 1)
    places_m = np.linspace(s_from_m, max(s_to_m, s_from_m), count)
    x, y = points_at(path.points, path.s_m, places_m).T
    segment = np.clip(
        np.searchsorted(path.s_m, places_m, side="right") - 1, 0, path.num_segments - 1
    )
    yaw = path.arrays.segments[segment, 6]  # the heading of the segment holding each place
    along = np.array([ahead_m, ahead_m, -behind_m, -behind_m])
    side = 0.5 * width_m * np.array([1.0, -1.0, -1.0, 1.0])
    cos, sin = np.cos(yaw)[:, None], np.sin(yaw)[:, None]
    corners = np.stack(
        [x[:, None] + along * cos - side * sin, y[:, None] + along * sin + side * cos], axis=-1
    )
    return places_m, corners


def clearances_m(bodies: np.ndarray, other: Sequence[tuple[float, float]]) -> np.ndarray:
    """The gap between each of `bodies` (N, 4, 2; corners in order around) and the rectangle
    `other` (its four corners, in order around) [m]; 0 where they overlap."""
    b = np.broadcast_to(np.asarray(other, dtype=float), bodies.shape)
    gaps = np.minimum(_vertex_to_edges_m(bodies, b), _vertex_to_edges_m(b, bodies))
    return np.where(_overlap(bodies, b), 0.0, gaps)


def could_come_within(bodies: np.ndarray, other: np.ndarray, margin_m: float) -> bool:
    """Whether the rectangle `other` (4, 2) may come within `margin_m` of any of `bodies`
    (N, 4, 2): False when even their circumscribed circles stay that far apart (a cheap,
    exact bound on `clearances_m`)."""
    centres, centre = bodies.mean(axis=1), other.mean(axis=0)
    radii_m = 0.5 * (np.hypot(*(bodies[0, 0] - bodies[0, 2])) + np.hypot(*(other[0] - other[2])))
    return bool(np.hypot(*(centres - centre).T).min() - radii_m < margin_m)


def _vertex_to_edges_m(points: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """The least distance from any corner of `points` to any edge of `polygon`, per row."""
    starts, ends = polygon, np.roll(polygon, -1, axis=1)
    edge = ends - starts  # (N, E, 2)
    rel = points[:, :, None, :] - starts[:, None, :, :]  # (N, P, E, 2)
    t = np.clip((rel * edge[:, None]).sum(-1) / (edge * edge).sum(-1)[:, None], 0.0, 1.0)
    off = rel - t[..., None] * edge[:, None]
    return np.sqrt((off * off).sum(-1)).min(axis=(1, 2))


def _overlap(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Whether rectangles `a` and `b` (N, 4, 2) overlap, per row (separating axes: the
    rectangles' own edge directions)."""
    axes = np.stack([a[:, 1] - a[:, 0], a[:, 3] - a[:, 0], b[:, 1] - b[:, 0], b[:, 3] - b[:, 0]], 1)
    pa = np.einsum("npk,nak->nap", a, axes)  # (N, axes, corners)
    pb = np.einsum("npk,nak->nap", b, axes)
    apart = (pa.max(-1) < pb.min(-1)) | (pb.max(-1) < pa.min(-1))
    return ~apart.any(axis=1)
