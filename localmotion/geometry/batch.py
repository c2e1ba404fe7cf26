"""Many paths queried at once: one path per episode, every query a numpy array operation.

`PathTable` holds the segments of several `Path`s in flat arrays and answers the scalar
`Path`'s queries (`segment_at`, `point_at`, `blended_heading_at`,
`curvature_at`, `max_abs_curvature`, `project_near`) for arrays of (path, value) pairs, with
the same result as the scalar method, value for value: it reads the scalar path's own
per-segment floats and follows the same decisions (the hint guess of `segment_at`, the
tangent jump and polish of `project_near`). The branches that are rare on a densely sampled
path (a search that has to bisect or gallop, a guess that misses) are answered by the scalar
method itself, one episode at a time, so they cannot differ either; so is the acquisition of
a path (an episode's first projection: `ProgressTracker`'s own rule, closed laps included).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from localmotion.geometry.path import Path, ProgressTracker, Projection, range_maxima

IntArray = np.ndarray
FloatArray = np.ndarray


@dataclass
class Projections:
    """Projections of many points, one per entry (the fields of `Projection` as arrays)."""

    x_m: FloatArray
    y_m: FloatArray
    s_m: FloatArray
    segment: IntArray
    distance_m: FloatArray
    lateral_m: FloatArray
    beyond_m: FloatArray

    @classmethod
    def empty(cls, count: int) -> Projections:
        """`count` projections, all zero."""
        return cls(
            *(np.zeros(count) for _ in range(3)),
            np.zeros(count, dtype=np.int64),
            np.zeros(count),
            np.zeros(count),
            np.zeros(count),
        )

    def put(self, where: IntArray, other: Projections) -> None:
        """Overwrite the entries at `where` with `other`'s."""
        for name in self.__dataclass_fields__:
            getattr(self, name)[where] = getattr(other, name)

    def put_one(self, k: int, projection: Projection) -> None:
        """Overwrite entry `k` with a scalar projection."""
        self.x_m[k], self.y_m[k], self.s_m[k] = projection.x_m, projection.y_m, projection.s_m
        self.segment[k] = projection.segment
        self.distance_m[k], self.lateral_m[k] = projection.distance_m, projection.lateral_m
        self.beyond_m[k] = projection.beyond_m

    def take(self, where: IntArray) -> Projections:
        """The entries at `where`."""
        return Projections(*(getattr(self, name)[where] for name in self.__dataclass_fields__))


class PathTable:
    """The segments of `paths` in flat arrays; path `p`'s segment `j` is row `first[p] + j`."""

    def __init__(self, paths: Sequence[Path]) -> None:
        self.paths = list(paths)
        counts = np.array([p.num_segments for p in self.paths], dtype=np.int64)
        self.first = np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.int64)
        self.first_vertex = self.first + np.arange(len(self.paths))
        self.num_segments = counts
        seg = np.array([row for p in self.paths for row in p._seg], dtype=float)
        self.ax, self.ay, self.ux, self.uy, self.len, self.s0 = seg.T.copy()
        self.end = self.s0 + self.len  # seg[5] + seg[4], as the scalar bound test adds them
        self.heading = np.array([h for p in self.paths for h in p.segment_heading_rad])
        self.vertex_curvature = np.array([k for p in self.paths for k in p._vertex_curvature])
        blend = np.array([b for p in self.paths for b in p._vertex_blend], dtype=float)
        self.blend_half, self.blend_turn = blend.T.copy()
        self.length = np.array([p.length_m for p in self.paths])
        self.s1 = np.array([p._s[1] for p in self.paths])
        self.s_before_last = np.array([p._s[-2] for p in self.paths])
        self.end_x = np.array([p.end_xy[0] for p in self.paths])
        self.end_y = np.array([p.end_xy[1] for p in self.paths])
        self.end_heading = np.array([p.heading_at(p.length_m) for p in self.paths])
        self.end_curvature = np.array([p.curvature_at(p.length_m) for p in self.paths])

    @cached_property
    def range_table(self) -> np.ndarray:
        """`range_maxima` of every path's |vertex curvature| (a query's run stays in its path;
        built when first asked for)."""
        return range_maxima(np.abs(self.vertex_curvature))

    # --- queries at an arclength -------------------------------------------------------------

    def segment_at(self, path: IntArray, s_m: FloatArray, hint: IntArray | None) -> IntArray:
        """`Path.segment_at` for each (path, s, hint): the local index of the segment."""
        last = self.num_segments[path] - 1
        if hint is None:
            found = self._bisect(path, s_m, np.ones(path.size, dtype=bool))
        else:
            h = self.first[path] + hint
            with np.errstate(invalid="ignore"):
                guess = hint + np.floor((s_m - self.s0[h]) / self.len[h]).astype(np.int64)
            found = np.minimum(np.maximum(guess, 0), last)
            g = self.first[path] + found
            ok = (guess == found) & (self.s0[g] <= s_m) & (s_m < self.end[g])
            if not ok.all():
                found = self._next_guesses(path, s_m, guess, last, found, ~ok)
        inner = np.where(s_m >= self.s_before_last[path], last, found)
        return np.where(s_m < self.s1[path], 0, inner)

    def _next_guesses(
        self,
        path: IntArray,
        s_m: FloatArray,
        guess: IntArray,
        last: IntArray,
        found: IntArray,
        miss: np.ndarray,
    ) -> IntArray:
        """`segment_at` where the guess missed: one segment either side of it, as the scalar
        method tries next, then its bisection."""
        todo = np.flatnonzero(miss)
        for shift in (1, -1):
            j = guess[todo] + shift
            safe = np.minimum(np.maximum(j, 0), last[todo])
            g = self.first[path[todo]] + safe
            s = s_m[todo]
            ok = (j == safe) & (self.s0[g] <= s) & (s < self.end[g])
            found[todo[ok]] = j[ok]
            todo = todo[~ok]
            if not todo.size:
                return found
        rest = np.zeros(path.size, dtype=bool)
        rest[todo] = True
        return np.where(rest, self._bisect(path, s_m, rest), found)

    def _bisect(self, path: IntArray, s_m: FloatArray, where: np.ndarray) -> IntArray:
        """The scalar method's bisection of the vertex arclengths, at the entries `where`."""
        found = np.zeros(path.size, dtype=np.int64)
        rows = np.flatnonzero(where)
        for p in np.unique(path[rows]).tolist():
            mine = rows[path[rows] == p]
            found[mine] = np.searchsorted(self.paths[p].s_m, s_m[mine], side="right") - 1
        return found

    def point_at(
        self, path: IntArray, s_m: FloatArray, hint: IntArray | None
    ) -> tuple[FloatArray, FloatArray]:
        """`Path.point_at`: the point at arclength s, clamped to the ends [m]."""
        g = self.first[path] + self.segment_at(path, s_m, hint)
        u = s_m - self.s0[g]
        x, y = self.ax[g] + u * self.ux[g], self.ay[g] + u * self.uy[g]
        start = s_m <= 0.0
        beyond = ~start & (s_m >= self.length[path])
        g0 = self.first[path]
        x = np.where(start, self.ax[g0], np.where(beyond, self.end_x[path], x))
        y = np.where(start, self.ay[g0], np.where(beyond, self.end_y[path], y))
        return x, y

    def blended_heading_at(
        self, path: IntArray, s_m: FloatArray, hint: IntArray | None
    ) -> FloatArray:
        """`Path.blended_heading_at`: the heading turned linearly across each vertex [rad]."""
        i = self.segment_at(path, s_m, hint)
        g = self.first[path] + i
        v = self.first_vertex[path] + i
        heading = self.heading[g]
        from_start, to_end = s_m - self.s0[g], self.end[g] - s_m
        half_a, half_b = self.blend_half[v], self.blend_half[v + 1]
        with np.errstate(divide="ignore", invalid="ignore"):
            into = wrap_angle(heading - 0.5 * self.blend_turn[v] * (1.0 - from_start / half_a))
            out = wrap_angle(heading + 0.5 * self.blend_turn[v + 1] * (1.0 - to_end / half_b))
        inner = np.where(from_start < half_a, into, np.where(to_end < half_b, out, heading))
        first = self.heading[self.first[path]]
        last = self.heading[self.first[path] + self.num_segments[path] - 1]
        return np.where(s_m <= 0.0, first, np.where(s_m >= self.length[path], last, inner))

    def curvature_at(self, path: IntArray, s_m: FloatArray, hint: IntArray | None) -> FloatArray:
        """`Path.curvature_at`: vertex curvatures interpolated along the segment [1/m]."""
        return self._curvature_on(path, self.segment_at(path, s_m, hint), s_m)

    def _curvature_on(self, path: IntArray, i: IntArray, s_m: FloatArray) -> FloatArray:
        """`curvature_at` given i, the segments `segment_at` finds."""
        g = self.first[path] + i
        v = self.first_vertex[path] + i
        w = (s_m - self.s0[g]) / self.len[g]
        inner = (1.0 - w) * self.vertex_curvature[v] + w * self.vertex_curvature[v + 1]
        first = self.vertex_curvature[self.first_vertex[path]]
        last = self.vertex_curvature[self.first_vertex[path] + self.num_segments[path]]
        return np.where(s_m <= 0.0, first, np.where(s_m >= self.length[path], last, inner))

    def max_abs_curvature(
        self, path: IntArray, s_from_m: FloatArray, s_to_m: FloatArray, hint: IntArray | None
    ) -> FloatArray:
        """`Path.max_abs_curvature`: the largest |κ| on [from, to], at its ends or a vertex
        inside (from the table of range maxima over every path's vertices)."""
        first = self.segment_at(path, s_from_m, hint)
        last = self.segment_at(path, s_to_m, first)
        at_ends = np.maximum(
            np.abs(self._curvature_on(path, first, s_from_m)),
            np.abs(self._curvature_on(path, last, s_to_m)),
        )
        count = last - first  # vertices first + 1 .. last lie inside
        level = np.frexp(np.maximum(count, 1))[1] - 1  # floor(log2(count))
        vertex = self.first_vertex[path]
        inside = np.maximum(
            self.range_table[level, vertex + first + 1],
            self.range_table[level, vertex + last + 1 - np.left_shift(1, level)],
        )
        return np.where(count > 0, np.maximum(at_ends, inside), at_ends)

    # --- projections ------------------------------------------------------------------------

    def _foot(self, g: IntArray, x: FloatArray, y: FloatArray) -> FloatArray:
        return (x - self.ax[g]) * self.ux[g] + (y - self.ay[g]) * self.uy[g]

    def _dist_sq(self, g: IntArray, along: FloatArray, x: FloatArray, y: FloatArray) -> FloatArray:
        dx = x - (self.ax[g] + along * self.ux[g])
        dy = y - (self.ay[g] + along * self.uy[g])
        return dx * dx + dy * dy

    def project_near(
        self,
        path: IntArray,
        x: FloatArray,
        y: FloatArray,
        hint: IntArray,
        window_m: float,
    ) -> Projections:
        """`Path.project_near` for each (path, x, y, hint segment)."""
        last = self.num_segments[path] - 1
        i = np.minimum(np.maximum(hint, 0), last)
        along = self._foot(self.first[path] + i, x, y)
        length = self.len[self.first[path] + i]
        scalar = np.zeros(i.size, dtype=bool)
        for forward in (True, False):
            off = np.flatnonzero(along > length if forward else along < 0.0)
            if off.size:
                j, a, hard = self._descend(
                    path[off], i[off], along[off], x[off], y[off], window_m, forward
                )
                i[off], along[off], scalar[off] = j, a, hard
        i, along = self._polish(path, i, along, x, y)
        out = self._projection(path, i, along, x, y)
        for k in np.flatnonzero(scalar):
            out.put_one(
                int(k), self.paths[path[k]].project_near(x[k], y[k], int(hint[k]), window_m)
            )
        return out

    def _descend(
        self,
        path: IntArray,
        i: IntArray,
        along: FloatArray,
        x: FloatArray,
        y: FloatArray,
        window_m: float,
        forward: bool,
    ) -> tuple[IntArray, FloatArray, np.ndarray]:
        """The scalar descent from segment i, whose foot lies beyond its end (`forward`) or
        before its start, in its common outcomes: the segment the tangent jump lands on holds
        the foot; or it is the neighbour with the foot on the near side (the vertex between
        them is closest); or the path ends. Anything else is marked for the scalar search."""
        g = self.first[path] + i
        last = self.num_segments[path] - 1
        target = self.segment_at(path, self.s0[g] + along, i)
        # The scalar search stays within `window_m` of the segment; a jump that far is rare,
        # so the bound is only looked up for those (segment_at grows with s).
        far = np.flatnonzero(along - self.len[g] > window_m if forward else along < -window_m)
        if far.size:
            edge = self.s0[g[far]] + (self.len[g[far]] + window_m if forward else -window_m)
            bound = self.segment_at(path[far], edge, i[far])
            clip = np.minimum if forward else np.maximum
            target[far] = clip(target[far], bound)
        jg = self.first[path] + target
        along_j = self._foot(jg, x, y)
        inside = (target != i) & (along_j >= 0.0) & (along_j <= self.len[jg])
        step = 1 if forward else -1
        vertex = (target == i + step) & (along_j < 0.0 if forward else along_j > self.len[jg])
        at_end = target == i  # the jump cannot leave segment i: the path or window ends
        end_along = np.where(forward, self.len[g], 0.0)
        j = np.where(vertex, i + 1 if forward else i, np.where(inside, target, i))
        a = np.where(inside, along_j, np.where(vertex, 0.0, end_along))
        hard = ~(inside | vertex | (at_end & ((i == last) if forward else (i == 0))))
        return j, a, hard

    def _polish(
        self, path: IntArray, i: IntArray, along: FloatArray, x: FloatArray, y: FloatArray
    ) -> tuple[IntArray, FloatArray]:
        """`Path._polish`: move to neighbours while they are strictly closer (back, then on).

        The first move of every entry is one array step; the few that moved go on alone."""
        first = self.first[path]
        best = self._dist_sq(first + i, along, x, y)
        last = self.num_segments[path] - 1
        for step in (-1, 1):
            j = i + step
            valid = (j >= 0) & (j <= last)
            g = first + np.minimum(np.maximum(j, 0), last)
            a = np.minimum(np.maximum(self._foot(g, x, y), 0.0), self.len[g])
            d = self._dist_sq(g, a, x, y)
            moving = np.flatnonzero(valid & (d < best))
            i[moving], along[moving], best[moving] = j[moving], a[moving], d[moving]
            while moving.size:
                j = i[moving] + step
                ok = (j >= 0) & (j <= last[moving])
                moving, j = moving[ok], j[ok]
                g = first[moving] + j
                a = np.minimum(np.maximum(self._foot(g, x[moving], y[moving]), 0.0), self.len[g])
                d = self._dist_sq(g, a, x[moving], y[moving])
                closer = d < best[moving]
                moving = moving[closer]
                i[moving], along[moving], best[moving] = j[closer], a[closer], d[closer]
        return i, along

    def _projection(
        self, path: IntArray, i: IntArray, along: FloatArray, x: FloatArray, y: FloatArray
    ) -> Projections:
        """`Path._projection`: the closest point, its arclength and the signed offsets."""
        g = self.first[path] + i
        ax, ay, ux, uy = self.ax[g], self.ay[g], self.ux[g], self.uy[g]
        qx, qy = ax + along * ux, ay + along * uy
        dx, dy = x - qx, y - qy
        distance = np.hypot(dx, dy)
        lateral = np.copysign(distance, ux * dy - uy * dx)
        t = (x - ax) * ux + (y - ay) * uy
        length = self.len[g]
        beyond = np.where((i == 0) & (t < 0.0), t, 0.0)
        beyond = np.where((i == self.num_segments[path] - 1) & (t > length), t - length, beyond)
        lateral = np.where(beyond != 0.0, ux * (y - ay) - uy * (x - ax), lateral)
        return Projections(qx, qy, self.s0[g] + along, i, distance, lateral, beyond)


class TrackerBatch:
    """`ProgressTracker` for many episodes: the first update of an episode acquires its path
    (the scalar `ProgressTracker`'s own first update), later ones search locally from the
    previous segment."""

    def __init__(
        self, table: PathTable, path: IntArray, window_m: float = 10.0, margin_m: float = 0.5
    ) -> None:
        self.table = table
        self.path = path  # the path id of each episode
        self.window_m = window_m
        self.margin_m = margin_m
        self.acquired = np.zeros(path.size, dtype=bool)
        self.last = Projections.empty(path.size)
        self._acquirers = [ProgressTracker(p, window_m, margin_m) for p in table.paths]

    def update(self, rows: IntArray, x: FloatArray, y: FloatArray) -> Projections:
        """Projections of the points of episodes `rows`, continuing from their previous ones."""
        path = self.path[rows]
        out = self.table.project_near(path, x, y, self.last.segment[rows], self.window_m)
        for k in np.flatnonzero(~self.acquired[rows]).tolist():
            acquirer = self._acquirers[path[k]]
            acquirer.reset()
            out.put_one(k, acquirer.update(float(x[k]), float(y[k])))
        self.acquired[rows] = True
        self.last.put(rows, out)
        return out


def wrap_angle(angle_rad: FloatArray) -> FloatArray:
    """`localmotion.geometry.wrap_angle` on an array: to [-π, π)."""
    return np.mod(angle_rad + math.pi, 2.0 * math.pi) - math.pi
