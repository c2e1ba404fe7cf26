"""A validated polyline path parameterised by arclength.

Hot-path queries (`point_at`, `project_near`, `circle_exit`) use plain Python floats on
per-segment lists and binary search, so their cost does not grow with the number of points.
Whole-path queries (`project`) are vectorised with numpy and used only to (re)acquire a path.
"""

from __future__ import annotations

import math
from bisect import bisect_left, bisect_right
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from localmotion.errors import ConfigError
from localmotion.geometry.polyline import arclengths, points_at, segment_lengths
from localmotion.geometry.pose import require_finite, wrap_angle

# Coordinates and lengths up to this size keep float64 resolving 1.2e-7 m, and squared distances
# far from overflow; beyond it arclengths and projections lose the precision tracking needs [m].
MAX_EXTENT_M = 1e9
_DUPLICATE_TOLERANCE_M = 1e-12  # consecutive points closer than this are one point [m]
# Share of the arclength a vertex lies inside (or outside) a circle that the exit search skips
# without testing: below 1, so rounding never skips a vertex at the circle.
SKIP_SHARE = 0.9
TANGENT_JUMPS = 3  # jumps along the tangent before a local search falls back to bisection
BOUND_MARGIN_M = 1.0  # far beyond rounding: see `Path._descend` [m]
# From a foot at a vertex where the path turns back, the path is looked along while it stays
# this near the vertex: a recorder standing still logs a tangle of jitter there, which doubles
# back on itself by centimetres, and its vertex nearest the vehicle, a local minimum of the
# distance, trapped the progress (`Path._past_detour`) [m].
DETOUR_M = 0.5


class PathError(ConfigError):
    """A path could not be built from the given waypoints."""


class Projection(NamedTuple):
    """The closest point of a path to a query point (a named tuple: cheap to make per tick).

    Before the path's start or past its end, the closest point is that end (`s_m` stays in
    [0, length]); `lateral_m` is then the signed offset from the line through the end segment,
    so it varies smoothly as a point crosses that line, and `beyond_m` is how far the point
    lies along that line before the start (negative) or past the end (positive).
    """

    x_m: float
    y_m: float
    s_m: float  # arclength of the closest point, in [0, length] [m]
    segment: int  # index of the segment holding it
    distance_m: float  # unsigned distance from the query point [m]
    lateral_m: float  # signed cross-track offset of the query point, + left of the path [m]
    beyond_m: float = 0.0  # along the end segment's line: < 0 before the start, > 0 past the end


# `_NEW(Projection, fields)` makes a projection from its seven fields in order: in less than
# half the time of the named tuple's own constructor, which every tracker's search pays a tick.
_NEW = tuple.__new__


@dataclass(frozen=True, slots=True)
class CircleHit:
    """Where a circle around the vehicle leaves the path ahead."""

    x_m: float
    y_m: float
    s_m: float  # arclength of the intersection [m]
    segment: int


@dataclass(frozen=True, slots=True)
class PathArrays:
    """A path as read-only arrays, for an engine that runs its own queries on them (the
    compiled loop): the same numbers `Path`'s own queries read.

    `segments`: one row per segment, (ax, ay, ux, uy, length, s_start, heading): its start
    point [m], unit direction, length [m], start arclength [m] and direction [rad].
    `s_vertex_m`: the vertices' arclengths [m]. `vertices`: one row per vertex, (curvature
    [1/m], half-width of the heading's blending window [m], signed turn [rad]).
    """

    segments: np.ndarray
    s_vertex_m: np.ndarray
    vertices: np.ndarray


class Path:
    """Polyline through waypoints (N x 2, metres), with arclength s in [0, length_m].

    The direction of travel is declared, never read from the geometry: the path is driven
    forwards from its start and reverses at each of `cusps_m`, the arclengths of inner vertices
    where the vehicle stops and changes gear (none: forwards all the way, however sharp a
    corner). Raises `PathError` unless every coordinate is finite and within ±`MAX_EXTENT_M`,
    the total length is at most `MAX_EXTENT_M`, at least two distinct points remain after
    dropping repeated consecutive points, and each cusp lies on an inner vertex, in increasing
    order. Queries at a point raise `PoseError` for a NaN or infinite coordinate.
    """

    def __init__(self, waypoints_m: ArrayLike, cusps_m: Sequence[float] = ()) -> None:
        points, s_m = _resolved_arclengths(_validated_points(waypoints_m))
        if not s_m[-1] <= MAX_EXTENT_M:
            raise PathError(
                f"waypoints: the path is {s_m[-1]:.4g} m long; at most {MAX_EXTENT_M:.0e} m is "
                "allowed (float64 arclengths lose the precision tracking needs beyond it)"
            )
        self._build(points, s_m)
        # Inner vertices where the direction of travel reverses, in order.
        self.cusp_vertices: tuple[int, ...] = _cusp_vertices(s_m, cusps_m)

    def _build(self, points: np.ndarray, s_m: np.ndarray) -> None:
        deltas = np.diff(points, axis=0)
        seg_len = segment_lengths(points)
        self.points: np.ndarray = points
        self.points.setflags(write=False)
        self.s_m: np.ndarray = s_m
        self.s_m.setflags(write=False)
        self.length_m: float = float(self.s_m[-1])
        self.end_xy: tuple[float, float] = (float(points[-1, 0]), float(points[-1, 1]))
        self.num_segments: int = len(seg_len)
        # One tuple of Python floats per segment, (ax, ay, ux, uy, length, s_start): indexing a
        # list is far cheaper than a numpy array, and a segment's fields lie together in memory,
        # so a tick on a long path touches few cache lines.
        self._unit = deltas / seg_len[:, None]
        self._seg: list[tuple[float, float, float, float, float, float]] = list(
            map(tuple, np.column_stack([points[:-1], self._unit, seg_len, self.s_m[:-1]]).tolist())
        )
        self._s: list[float] = self.s_m.tolist()  # vertex arclengths, for binary search
        # The direction of each segment [rad].
        self.segment_heading_rad: tuple[float, ...] = tuple(
            np.arctan2(deltas[:, 1], deltas[:, 0]).tolist()
        )
        self._vertex_curvature: list[float] = _vertex_curvature(deltas, seg_len).tolist()
        self._vertex_blend: list[tuple[float, float]] = _vertex_blend(deltas, seg_len)
        self._range_table: np.ndarray | None = None  # `max_abs_curvature`'s, when first asked
        self._arrays: PathArrays | None = None  # `arrays`', when first asked

    def __len__(self) -> int:
        return len(self.points)

    @property
    def arrays(self) -> PathArrays:
        """The path as read-only arrays (`PathArrays`), built on the first call."""
        if self._arrays is None:
            segments = np.column_stack([np.array(self._seg), self.segment_heading_rad])
            vertices = np.column_stack(
                [np.array(self._vertex_curvature), np.array(self._vertex_blend)]
            )
            for array in (segments, vertices):
                array.setflags(write=False)
            self._arrays = PathArrays(segments, self.s_m, vertices)
        return self._arrays

    def curvature_range_maxima(self) -> np.ndarray:
        """`max_abs_curvature`'s table, read-only: row j, column i holds the largest |vertex
        curvature| [1/m] of vertices i .. i + 2^j - 1 (0 where the run passes the end)."""
        if self._range_table is None:
            self._range_table = range_maxima(np.abs(np.array(self._vertex_curvature)))
        return self._range_table

    def __repr__(self) -> str:
        return f"Path({len(self)} points, length {self.length_m:.3f} m)"

    # --- queries at an arclength -------------------------------------------------------------

    def segment_at(self, s_m: float, hint: int | None = None) -> int:
        """Index of the segment holding arclength `s_m` (clamped to the path).

        With a `hint` segment nearby, the index is first guessed from the hint's length (exact
        on evenly spaced points) and binary search is the fallback.
        """
        if s_m < self._s[1]:
            return 0
        if s_m >= self._s[-2]:
            return self.num_segments - 1
        if hint is not None:
            segments = self._seg
            _, _, _, _, length_m, start_m = segments[hint]
            guess = hint + math.floor((s_m - start_m) / length_m)
            if 0 <= guess < self.num_segments:  # the usual case, tested first on its own
                _, _, _, _, length_m, start_m = segments[guess]
                if start_m <= s_m < start_m + length_m:
                    return guess
            for j in (guess + 1, guess - 1):  # rounding may put it one segment off
                if 0 <= j < self.num_segments:
                    _, _, _, _, length_m, start_m = segments[j]
                    if start_m <= s_m < start_m + length_m:
                        return j
        return bisect_right(self._s, s_m) - 1

    def point_at(self, s_m: float, hint: int | None = None) -> tuple[float, float]:
        """Point at arclength `s_m`, clamped to the ends [m] (`hint`: see `segment_at`)."""
        if s_m <= 0.0:
            return self._seg[0][0], self._seg[0][1]
        if s_m >= self.length_m:
            return self.end_xy
        ax, ay, ux, uy, _, s0 = self._seg[self.segment_at(s_m, hint)]
        u = s_m - s0
        return ax + u * ux, ay + u * uy

    def heading_at(self, s_m: float, hint: int | None = None) -> float:
        """Tangent direction at arclength `s_m` [rad] (that of the segment holding it)."""
        return self.segment_heading_rad[self.segment_at(s_m, hint)]

    def blended_heading_at(self, s_m: float, hint: int | None = None) -> float:
        """Tangent direction at arclength `s_m`, continuous along the path [rad].

        A segment's own heading, except within a window around each inner vertex: there it
        turns linearly from one segment's heading to the next, over half the shorter adjacent
        segment on each side of the vertex. On evenly spaced points that is the heading
        interpolated between segment midpoints; a long straight next to short segments keeps
        its exact heading up to the window. Clamped to the end segments' headings.
        """
        if s_m <= 0.0 or s_m >= self.length_m:
            return self.segment_heading_rad[0 if s_m <= 0.0 else -1]
        i = self.segment_at(s_m, hint)
        length_m, s0_m = self._seg[i][4], self._seg[i][5]
        heading = self.segment_heading_rad[i]
        # Never negative: rounding may place s a hair outside the segment that holds it (a
        # zero-width window would then divide by zero).
        from_start_m, to_end_m = max(s_m - s0_m, 0.0), max(s0_m + length_m - s_m, 0.0)
        half_m, turn_rad = self._vertex_blend[i]  # the window around the segment's start
        if from_start_m < half_m:
            return wrap_angle(heading - 0.5 * turn_rad * (1.0 - from_start_m / half_m))
        half_m, turn_rad = self._vertex_blend[i + 1]  # around its end
        if to_end_m < half_m:
            return wrap_angle(heading + 0.5 * turn_rad * (1.0 - to_end_m / half_m))
        return heading

    def curvature_at(self, s_m: float, hint: int | None = None) -> float:
        """Signed curvature at arclength `s_m` [1/m], + turning left.

        Vertex curvature is the turning angle over the mean length of the two adjacent segments;
        between vertices it is interpolated linearly.
        """
        return self._curvature_on(self.segment_at(s_m, hint), s_m)

    def _curvature_on(self, i: int, s_m: float) -> float:
        """`curvature_at(s_m)` given i, the segment `segment_at(s_m)` finds [1/m]."""
        kappa = self._vertex_curvature
        if s_m <= 0.0 or s_m >= self.length_m:
            return kappa[0 if s_m <= 0.0 else -1]
        _, _, _, _, length_m, start_m = self._seg[i]
        w = (s_m - start_m) / length_m
        return (1.0 - w) * kappa[i] + w * kappa[i + 1]

    def max_abs_curvature(self, s_from_m: float, s_to_m: float, hint: int | None = None) -> float:
        """Largest |curvature| [1/m] from `s_from_m` to `s_to_m`, exactly (beyond an end, the
        end's).

        Curvature is linear between vertices, so its largest magnitude on the interval is at
        one of its ends (`curvature_at`) or at a vertex inside it. The vertices' largest is
        read from a table of range maxima, in two lookups however long the interval (a sparse
        table: row j holds the maximum of each run of 2^j vertices; built on the first call,
        log2(N) rows of N floats).
        """
        first = self.segment_at(s_from_m, hint)
        last = self.segment_at(s_to_m, first)
        largest = abs(self._curvature_on(first, s_from_m))
        at_end = abs(self._curvature_on(last, s_to_m))
        largest = at_end if at_end > largest else largest
        if first < last:  # vertices first + 1 .. last lie inside the interval
            table = self.curvature_range_maxima()
            level = (last - first).bit_length() - 1
            inside = max(table.item(level, first + 1), table.item(level, last + 1 - (1 << level)))
            largest = inside if inside > largest else largest
        return largest

    # --- projections ------------------------------------------------------------------------

    def project(self, x_m: float, y_m: float, prefer_first_within_m: float = 0.0) -> Projection:
        """Closest point over the whole path (vectorised; use to acquire the path).

        With `prefer_first_within_m` > 0, the branch earliest along the path whose distance is
        within that margin of the minimum wins (a path that starts where it ends or crosses
        itself is acquired at its start), refined to that branch's local minimum.
        """
        if not (math.isfinite(x_m) and math.isfinite(y_m)):
            require_finite("Path.project", x_m=x_m, y_m=y_m)
        pts = self.points
        ax, ay = pts[:-1, 0], pts[:-1, 1]
        ux, uy = self._unit[:, 0], self._unit[:, 1]
        along = np.clip((x_m - ax) * ux + (y_m - ay) * uy, 0.0, self.s_m[1:] - self.s_m[:-1])
        dist_sq = (x_m - (ax + along * ux)) ** 2 + (y_m - (ay + along * uy)) ** 2
        i = int(np.argmin(dist_sq))
        if prefer_first_within_m > 0.0:
            margin_sq = (math.sqrt(float(dist_sq[i])) + prefer_first_within_m) ** 2
            first = int(np.argmax(dist_sq <= margin_sq))
            if first < i:
                return self.project_near(x_m, y_m, first)
        return self._projection(i, float(along[i]), x_m, y_m)

    def project_near(
        self, x_m: float, y_m: float, segment_hint: int, window_m: float = math.inf
    ) -> Projection:
        """Closest point of the local branch around `segment_hint` (exact local minimum).

        Descends from the hint segment by galloping and bisection over segments, so it never
        jumps to another branch where the path passes near itself, and its cost grows with the
        logarithm of the number of segments moved, not with the path's size. The search stays
        within `window_m` of arclength around the hint.
        """
        if not (math.isfinite(x_m) and math.isfinite(y_m)):
            require_finite("Path.project_near", x_m=x_m, y_m=y_m)
        last_segment = self.num_segments - 1
        i = 0 if segment_hint < 0 else last_segment if segment_hint > last_segment else segment_hint
        ax, ay, ux, uy, length, s0 = self._seg[i]
        along = (x_m - ax) * ux + (y_m - ay) * uy
        if along > length:  # the window's last segment looked up only if needed (`_descend`)
            s_next, s_bound_m = s0 + along, s0 + length + window_m
            j = self.segment_at(s_next, i) if s_next <= s_bound_m - BOUND_MARGIN_M else i
            if j > i:  # `_descend`'s first jump, made here: a tick's step mostly ends on it
                ax, ay, ux, uy, length, _ = self._seg[j]
                along_j = (x_m - ax) * ux + (y_m - ay) * uy
                if 0.0 <= along_j <= length:
                    return self._nearest(j, along_j, x_m, y_m)
            hi_seg = -1 if window_m < math.inf else last_segment
            i, along = self._descend(i, along, i, hi_seg, x_m, y_m, s_bound_m)
        elif along < 0.0:
            lo_seg = -1 if window_m < math.inf else 0
            i, along = self._descend(i, along, lo_seg, i, x_m, y_m, s0 - window_m)
        return self._nearest(i, along, x_m, y_m)

    def circle_exit(
        self, cx_m: float, cy_m: float, radius_m: float, start: Projection
    ) -> CircleHit | None:
        """First intersection, going forward from the segment of `start`, of the path with the
        circle of `radius_m` around (cx, cy); on a segment cut twice, the point further along it.

        `start` is the projection of the circle's centre. Returns None when no segment ahead
        meets the circle.
        """
        r_sq = radius_m * radius_m
        if start.distance_m < radius_m:
            # The disk is convex and contains the start, so the path stays inside it until the
            # first vertex outside: the exit is on the segment ending there. Vertices closer in
            # arclength than radius - distance are inside by the triangle inequality.
            first_m = start.s_m + radius_m - start.distance_m
            first = max(self.segment_at(first_m, start.segment), start.segment)
            k = self._first_vertex_outside(cx_m, cy_m, r_sq, first + 1)
            return None if k is None else self._circle_hit(k - 1, cx_m, cy_m, r_sq)
        # The centre is off the path by more than the radius: any intersection lies within
        # radius + distance of arclength of the start; find the first segment that meets the
        # circle (its nearest point is inside, one end outside).
        last = self.segment_at(start.s_m + radius_m + start.distance_m, start.segment)
        i = self._first_segment_meeting(cx_m, cy_m, r_sq, start.segment, last)
        return None if i is None else self._circle_hit(i, cx_m, cy_m, r_sq)

    # --- derived paths ----------------------------------------------------------------------

    def sub_path(self, first_vertex: int, last_vertex: int) -> Path:
        """The polyline from vertex `first_vertex` to vertex `last_vertex` (inclusive).

        Its arclengths are this path's, measured from its first vertex: `s_m` is exactly
        `self.s_m[first:last + 1] - self.s_m[first]`, so its `length_m` agrees to the last ulp
        with differences of this path's arclengths.
        """
        if not 0 <= first_vertex < last_vertex < len(self):
            raise PathError(
                f"sub_path: vertices ({first_vertex}, {last_vertex}) are not two increasing "
                f"indices in [0, {len(self) - 1}]"
            )
        vertices = slice(first_vertex, last_vertex + 1)
        sub = object.__new__(Path)
        sub._build(self.points[vertices], self.s_m[vertices] - self.s_m[first_vertex])
        sub.cusp_vertices = tuple(
            k - first_vertex for k in self.cusp_vertices if first_vertex < k < last_vertex
        )
        return sub

    def resampled(self, num_points: int) -> Path:
        """The same polyline sampled at `num_points` points evenly spaced in arclength.

        Where two consecutive samples coincide, the path went away and came back between them
        (a there-and-back path sampled at 2 points, a closed loop at 2): the vertex between
        them farthest from them is kept too, so the result is always a valid path. Samples stay
        at least twice the distance apart at which consecutive points count as one (1e-12 m):
        a path shorter than that per requested point gets fewer points. The samples make a
        path driven forwards: declared cusps are not kept.
        """
        if num_points < 2:
            raise PathError(f"num_points: {num_points} is too few; a path needs at least 2")
        most = int(self.length_m / (2.0 * _DUPLICATE_TOLERANCE_M)) + 1
        stations = np.linspace(0.0, self.length_m, max(2, min(num_points, most)))
        samples = points_at(self.points, self.s_m, stations)
        steps = segment_lengths(samples)
        for k in np.flatnonzero(steps <= _DUPLICATE_TOLERANCE_M)[::-1].tolist():
            between = np.flatnonzero((self.s_m > stations[k]) & (self.s_m < stations[k + 1]))
            if between.size:
                away = np.hypot(*(self.points[between] - samples[k]).T)
                samples = np.insert(samples, k + 1, self.points[between[np.argmax(away)]], axis=0)
        return Path(samples)

    # --- internals --------------------------------------------------------------------------

    def _along(self, i: int, x_m: float, y_m: float) -> tuple[float, float]:
        """(signed distance along segment i of the query point's foot from its start, the
        segment's length) [m]."""
        ax, ay, ux, uy, length, _ = self._seg[i]
        return (x_m - ax) * ux + (y_m - ay) * uy, length

    def _descend(
        self,
        i: int,
        along_i: float,
        lo_seg: int,
        hi_seg: int,
        x_m: float,
        y_m: float,
        s_bound_m: float,
    ) -> tuple[int, float]:
        """From segment i, whose foot lies `along_i` off its ends, the local minimum on the side
        the foot points to, within segments lo_seg to hi_seg: up to `TANGENT_JUMPS` jumps, each
        to the segment where the foot on the current segment's line falls (on a smooth path the
        minimum or next to it however dense the points); then bisection of the bracket they
        found, or galloping from the last segment known to be on the near side.

        The far side's bound may be -1: `segment_at(s_bound_m, i)`, looked up once a jump lands
        within `BOUND_MARGIN_M` of `s_bound_m` or a gallop needs it. A jump further from it lands
        on its near side (two lookups' segments are in the order of their arclengths once these
        differ by more than rounding), where clamping to the bound changes nothing.
        """
        ahead = behind = -1  # the nearest segments known with the foot past the end / before
        j, along = i, along_i
        for _ in range(TANGENT_JUMPS):
            length, s0 = self._seg[j][4], self._seg[j][5]
            if along > length:  # the minimum lies after j
                if behind < 0 or j < behind:
                    ahead = max(ahead, j)
            elif along < 0.0:  # the minimum lies before j
                if j > ahead:
                    behind = j if behind < 0 else min(behind, j)
            else:
                return j, along
            s_next = s0 + along
            if hi_seg < 0 and s_next > s_bound_m - BOUND_MARGIN_M:
                hi_seg = self.segment_at(s_bound_m, i)
            if lo_seg < 0 and s_next < s_bound_m + BOUND_MARGIN_M:
                lo_seg = self.segment_at(s_bound_m, i)
            nxt = max(self.segment_at(s_next, j), lo_seg)
            nxt = nxt if hi_seg < 0 else min(nxt, hi_seg)
            if nxt == j:
                break
            j = nxt
            along = self._along(j, x_m, y_m)[0]
        if 0 <= ahead < behind:
            return self._bisect(ahead, behind, x_m, y_m)
        if along_i > 0.0:
            hi_seg = self.segment_at(s_bound_m, i) if hi_seg < 0 else hi_seg
            return self._gallop_forward(max(ahead, i), hi_seg, x_m, y_m)
        lo_seg = self.segment_at(s_bound_m, i) if lo_seg < 0 else lo_seg
        return self._gallop_backward(behind if behind >= 0 else i, lo_seg, x_m, y_m)

    def _gallop_forward(self, ahead: int, hi_seg: int, x_m: float, y_m: float) -> tuple[int, float]:
        """From a segment whose foot lies past its end, gallop ahead, then bisect."""
        step = 1
        while True:
            j = min(ahead + step, hi_seg)
            along, length = self._along(j, x_m, y_m)
            if j == ahead:  # window (or path) ends while the distance still shrinks
                return j, length
            if along <= length:
                return self._bisect(ahead, j, x_m, y_m)
            ahead, step = j, step * 2

    def _gallop_backward(
        self, behind: int, lo_seg: int, x_m: float, y_m: float
    ) -> tuple[int, float]:
        """From a segment whose foot lies before its start, gallop back, then bisect."""
        step = 1
        while True:
            j = max(behind - step, lo_seg)
            if j == behind:
                return j, 0.0
            if self._along(j, x_m, y_m)[0] >= 0.0:
                return self._bisect(j, behind, x_m, y_m)
            behind, step = j, step * 2

    def _bisect(self, lo: int, hi: int, x_m: float, y_m: float) -> tuple[int, float]:
        """The local minimum between segment lo, whose foot lies beyond its end or within it,
        and segment hi > lo, whose foot lies before its start or within it."""
        while hi - lo > 1:
            mid = (lo + hi) // 2
            along, length = self._along(mid, x_m, y_m)
            if along > length:
                lo = mid
            elif along < 0.0:
                hi = mid
            else:
                return mid, along
        along, length = self._along(lo, x_m, y_m)
        if along <= length:
            return lo, max(along, 0.0)
        along, length = self._along(hi, x_m, y_m)
        return hi, min(max(along, 0.0), length)

    def _nearest(self, i: int, along_m: float, x_m: float, y_m: float) -> Projection:
        """The projection from the foot `along_m` on segment i, moved to neighbouring segments
        while they are strictly closer (made here where neither is: most calls), and from a
        foot at a vertex on past a tangle where the path turns back (`_past_detour`).

        On the inner side of a bend the feet on two adjacent segments can both be interior: two
        local minima a vertex apart. Only a strictly closer neighbour wins, so ties keep the
        lower index as a whole-path search would.
        """
        segments, count = self._seg, self.num_segments
        ax, ay, ux, uy, _, s0 = segments[i]
        qx, qy = ax + along_m * ux, ay + along_m * uy
        dx, dy = x_m - qx, y_m - qy
        best, start = dx * dx + dy * dy, i
        while True:
            for step in (-1, 1):
                j = i + step
                while 0 <= j < count:
                    bx, by, vx, vy, length, _ = segments[j]
                    along_j = (x_m - bx) * vx + (y_m - by) * vy
                    along_j = 0.0 if along_j < 0.0 else length if length < along_j else along_j
                    ex, ey = x_m - (bx + along_j * vx), y_m - (by + along_j * vy)
                    dist_j = ex * ex + ey * ey
                    if dist_j >= best:
                        break
                    i, along_m, best = j, along_j, dist_j
                    j += step
            if 0.0 < along_m < segments[i][4]:  # inside the segment: no vertex to look past
                break
            past = self._past_detour(i, along_m, best, x_m, y_m)
            if past is None:
                break
            i, along_m, best = past
        if i != start or i == 0 or i == count - 1:
            return self._projection(i, along_m, x_m, y_m)
        distance = math.hypot(dx, dy)
        lateral = math.copysign(distance, ux * dy - uy * dx)
        return _NEW(Projection, (qx, qy, s0 + along_m, i, distance, lateral, 0.0))

    def _past_detour(
        self, i: int, along_m: float, best: float, x_m: float, y_m: float
    ) -> tuple[int, float, float] | None:
        """With the foot at a vertex (an end of segment i) where the path turns back by more
        than 90°, the first of the segments after it that start within `DETOUR_M` of it that is
        strictly closer: the vehicle has passed a tangle it cannot be on. None otherwise."""
        segments, count = self._seg, self.num_segments
        if along_m >= segments[i][4]:
            vertex = i + 1
        elif along_m <= 0.0 < i:
            vertex = i
        else:
            return None
        if vertex + 1 >= count:
            return None
        into, out = segments[vertex - 1], segments[vertex]
        if into[2] * out[2] + into[3] * out[3] >= 0.0:
            return None
        cx, cy = out[0], out[1]
        j = vertex + 1
        while j < count:
            bx, by, vx, vy, length, _ = segments[j]
            if (bx - cx) * (bx - cx) + (by - cy) * (by - cy) > DETOUR_M * DETOUR_M:
                return None
            along_j = (x_m - bx) * vx + (y_m - by) * vy
            along_j = 0.0 if along_j < 0.0 else length if length < along_j else along_j
            ex, ey = x_m - (bx + along_j * vx), y_m - (by + along_j * vy)
            dist_j = ex * ex + ey * ey
            if dist_j < best:
                return j, along_j, dist_j
            j += 1
        return None

    def _projection(self, i: int, along_m: float, x_m: float, y_m: float) -> Projection:
        ax, ay, ux, uy, length, s0 = self._seg[i]
        qx = ax + along_m * ux
        qy = ay + along_m * uy
        dx, dy = x_m - qx, y_m - qy
        distance = math.hypot(dx, dy)
        if i == 0 or i == self.num_segments - 1:
            # Before the start or past the end: measure against the end segment's line.
            t = (x_m - ax) * ux + (y_m - ay) * uy
            beyond = t if i == 0 and t < 0.0 else 0.0
            if i == self.num_segments - 1 and t > length:
                beyond = t - length
            if beyond != 0.0:
                lateral = ux * (y_m - ay) - uy * (x_m - ax)
                return _NEW(Projection, (qx, qy, s0 + along_m, i, distance, lateral, beyond))
        lateral = math.copysign(distance, ux * dy - uy * dx)
        return _NEW(Projection, (qx, qy, s0 + along_m, i, distance, lateral, 0.0))

    def _vertex(self, k: int) -> tuple[float, float]:
        """Vertex k as Python floats [m]."""
        return self.end_xy if k == self.num_segments else self._seg[k][:2]

    def _skip_from(self, k: int, gap_m: float) -> int:
        """The first vertex after k whose arclength is at least a `SKIP_SHARE` of `gap_m` past
        vertex k's (every point of the path before it lies within that arclength of vertex k,
        so its distance from a point differs from vertex k's by less than the gap).

        Guessed first from the spacing after vertex k (exact on evenly spaced vertices): a
        bisection over the rest of a long path costs a cache miss a step.
        """
        s = self._s
        target = s[k] + SKIP_SHARE * gap_m
        lo = k + 1
        if lo >= len(s) or s[lo] >= target:
            return lo
        guess = k + math.ceil((target - s[k]) / (s[lo] - s[k]))
        if lo < guess < len(s) and s[guess - 1] < target <= s[guess]:
            return guess
        return bisect_left(s, target, lo)

    def _first_vertex_outside(self, cx: float, cy: float, r_sq: float, k0: int) -> int | None:
        """Index of the first vertex at or after k0 with distance >= radius from (cx, cy).

        From a vertex inside, the path stays inside for the arclength by which the vertex is
        inside (triangle inequality): those vertices are skipped, not scanned, so the search
        takes a few steps however many vertices lie inside the circle.
        """
        radius_m = math.sqrt(r_sq)
        k = k0
        while k <= self.num_segments:
            x, y = self._vertex(k)
            dist_sq = (x - cx) * (x - cx) + (y - cy) * (y - cy)
            if dist_sq >= r_sq:
                return k
            k = self._skip_from(k, radius_m - math.sqrt(dist_sq))
        return None

    def _first_segment_meeting(
        self, cx: float, cy: float, r_sq: float, first: int, last: int
    ) -> int | None:
        """First segment in [first, last] that the circle crosses (its nearest point to the
        centre within the radius, one end at or beyond it), or None.

        Segments within the arclength by which a vertex is inside or outside the circle lie
        wholly inside or outside it, so they are skipped rather than tested.
        """
        radius_m = math.sqrt(r_sq)
        i = first
        while i <= last:
            ax, ay, ux, uy, _, s0 = self._seg[i]
            a_sq = (ax - cx) * (ax - cx) + (ay - cy) * (ay - cy)
            j = self._skip_from(i, abs(math.sqrt(a_sq) - radius_m)) - 1
            if j > i:
                i = j
                continue
            length = self._s[i + 1] - s0
            along = min(max((cx - ax) * ux + (cy - ay) * uy, 0.0), length)
            near_x, near_y = cx - ax - along * ux, cy - ay - along * uy
            bx, by = self._vertex(i + 1)
            far_sq = max(a_sq, (bx - cx) * (bx - cx) + (by - cy) * (by - cy))
            if near_x * near_x + near_y * near_y <= r_sq and far_sq >= r_sq:
                return i
            i += 1
        return None

    def _circle_hit(self, i: int, cx: float, cy: float, r_sq: float) -> CircleHit | None:
        """Intersection of segment i with the circle, the one further along the segment."""
        ax, ay, ux, uy, length, s0 = self._seg[i]
        fx, fy = ax - cx, ay - cy
        b = fx * ux + fy * uy
        disc = b * b - (fx * fx + fy * fy - r_sq)
        if disc < 0.0:
            return None
        root = math.sqrt(disc)
        for along in (-b + root, -b - root):
            if 0.0 <= along <= length:
                return CircleHit(ax + along * ux, ay + along * uy, s0 + along, i)
        return None


def _validated_points(waypoints_m: ArrayLike) -> np.ndarray:
    try:
        points = np.array(waypoints_m, dtype=float)
    except (TypeError, ValueError) as exc:
        raise PathError(f"waypoints: not a list of (x, y) numbers ({exc})") from None
    if points.ndim != 2 or points.shape[1] != 2:
        raise PathError(f"waypoints: expected shape (N, 2), got {points.shape}")
    bad = ~np.isfinite(points).all(axis=1)
    if bad.any():
        k = int(np.argmax(bad))
        raise PathError(
            f"waypoints[{k}]: {points[k].tolist()} is not finite; every coordinate must be a "
            "finite number"
        )
    far = (np.abs(points) > MAX_EXTENT_M).any(axis=1)
    if far.any():
        k = int(np.argmax(far))
        raise PathError(
            f"waypoints[{k}]: {points[k].tolist()} is out of range; every coordinate must be "
            f"within ±{MAX_EXTENT_M:.0e} m"
        )
    points = _without_repeats(points)
    if len(points) < 2:
        raise PathError(
            f"waypoints: {len(points)} distinct point(s); a path needs at least 2 distinct points"
        )
    return points


def _without_repeats(points: np.ndarray) -> np.ndarray:
    """The points without those within `_DUPLICATE_TOLERANCE_M` of the last point kept.

    Measured from the last point kept, not the previous one, so a run of tiny steps never
    leaves a segment shorter than the tolerance behind.
    """
    if (segment_lengths(points) > _DUPLICATE_TOLERANCE_M).all():
        return points  # the usual case, without a Python loop
    coords = points.tolist()
    keep = [0]
    last_x, last_y = coords[0]
    for k in range(1, len(coords)):
        x, y = coords[k]
        if math.hypot(x - last_x, y - last_y) > _DUPLICATE_TOLERANCE_M:
            keep.append(k)
            last_x, last_y = x, y
    return points[keep]


def _resolved_arclengths(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The points and their arclengths, strictly increasing.

    Far along a long path a step shorter than the arclength's float resolution there (6e-8 m
    at 4e8 m) adds nothing to it: such a point is one with the previous, as a repeat is. The
    first step is never dropped (it starts from 0), so two points always remain.
    """
    s_m = arclengths(points)
    steps = np.diff(s_m)
    while not (steps > 0.0).all():
        points = points[np.concatenate([[True], steps > 0.0])]
        s_m = arclengths(points)
        steps = np.diff(s_m)
    return points, s_m


def _cusp_vertices(s_m: np.ndarray, cusps_m: Sequence[float]) -> tuple[int, ...]:
    """The inner vertices at the arclengths `cusps_m` (each within 1e-9 of the length of one)."""
    tolerance_m = 1e-9 * max(1.0, float(s_m[-1]))
    vertices: list[int] = []
    for c in cusps_m:
        k = int(np.argmin(np.abs(s_m - c)))
        if not (abs(s_m[k] - c) <= tolerance_m and 0 < k < len(s_m) - 1):
            raise PathError(
                f"cusps_m: {c!r} is not the arclength of an inner waypoint; a cusp is a waypoint "
                f"strictly between the start and the end (0 and {s_m[-1]:.6g} m)"
            )
        if vertices and k <= vertices[-1]:
            raise PathError(f"cusps_m: {list(cusps_m)!r} must be increasing and distinct")
        vertices.append(k)
    return tuple(vertices)


def _inner_turns(deltas: np.ndarray) -> np.ndarray:
    """Signed turn of the heading at each inner vertex, in [-π, π) [rad]."""
    heading = np.arctan2(deltas[:, 1], deltas[:, 0])
    return (np.diff(heading) + math.pi) % (2.0 * math.pi) - math.pi


def _vertex_curvature(deltas: np.ndarray, seg_len: np.ndarray) -> np.ndarray:
    """Signed turning angle at each vertex over the mean adjacent segment length [1/m]."""
    inner = _inner_turns(deltas) / (0.5 * (seg_len[:-1] + seg_len[1:]))
    return np.concatenate(
        [[inner[0] if len(inner) else 0.0], inner, [inner[-1] if len(inner) else 0.0]]
    )


def range_maxima(values: np.ndarray) -> np.ndarray:
    """A sparse table of `values`' range maxima: row j, column i holds the largest of
    values[i : i + 2^j] (0 where the run passes the end). The largest of values[a .. b] is
    the larger of row j's columns a and b + 1 - 2^j, with 2^j the largest power of two that
    is at most b - a + 1."""
    count = len(values)
    rows = [np.asarray(values, dtype=float)]
    width = 1
    while 2 * width <= count:
        previous, row = rows[-1], np.zeros(count)
        np.maximum(
            previous[: count - 2 * width + 1],
            previous[width : count - width + 1],
            out=row[: count - 2 * width + 1],
        )
        rows.append(row)
        width *= 2
    table = np.vstack(rows)
    table.setflags(write=False)
    return table


def _vertex_blend(deltas: np.ndarray, seg_len: np.ndarray) -> list[tuple[float, float]]:
    """(Half-width of the heading's blending window [m], signed turn [rad]) at each vertex.

    At an inner vertex the window reaches half the shorter adjacent segment on each side, so
    neighbouring windows never overlap; the end vertices have none."""
    half = 0.5 * np.minimum(seg_len[:-1], seg_len[1:])
    inner = list(zip(half.tolist(), _inner_turns(deltas).tolist(), strict=True))
    return [(0.0, 0.0), *inner, (0.0, 0.0)]


class ProgressTracker:
    """Follows a vehicle's progress along a path from tick to tick.

    The first update (or one after `reset`) searches the whole path, preferring the earliest
    branch within `acquire_margin_m` of the nearest; later updates search locally around the
    previous progress, within `window_m` of arclength. A closed path (one ending within
    `acquire_margin_m` of its start) is a lap: a vehicle acquired near its end but behind the
    start line is taken to be starting the lap, not ending it.
    """

    def __init__(self, path: Path, window_m: float = 10.0, acquire_margin_m: float = 0.5) -> None:
        self.path = path
        self.window_m = window_m
        self.acquire_margin_m = acquire_margin_m
        self.last: Projection | None = None
        gap_m = math.dist(path.end_xy, path.point_at(0.0))
        self.closed = path.length_m > 2.0 * acquire_margin_m and gap_m <= acquire_margin_m

    def reset(self) -> None:
        """Forget the progress: the next update acquires the path again."""
        self.last = None

    def update(self, x_m: float, y_m: float) -> Projection:
        """Projection of (x, y) continuing from the previous one."""
        if self.last is None:
            self.last = self._acquire(x_m, y_m)
        else:
            self.last = self.path.project_near(x_m, y_m, self.last.segment, self.window_m)
        return self.last

    def _acquire(self, x_m: float, y_m: float) -> Projection:
        found = self.path.project(x_m, y_m, self.acquire_margin_m)
        if self.closed:
            start = self.path.project_near(x_m, y_m, 0, 0.0)  # on the first segment's line
            behind_m = -start.beyond_m
            if (
                behind_m > 0.0
                and self.path.length_m - found.s_m <= behind_m + self.acquire_margin_m
            ):
                return start
        return found
