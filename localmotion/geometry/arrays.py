"""The queries of `Path` on its array view (`Path.arrays`), as plain functions of arrays and
floats, for an engine that compiles them (the compiled loop, `localmotion.run.kernel`, jits
them with numba when it is imported; nothing here imports numba).

Each restates, operation for operation in the same order, the `Path` method it names, so a
compiled engine's answers are `Path`'s (`tests/run/test_kernel.py`). The arrays: `seg`, one
row per segment (ax, ay, ux, uy, length, s_start, heading: `PathArrays.segments`);
`s_vertex`, the vertex arclengths; `vertex`, one row per vertex (curvature, blending
half-window, turn; then, where asked for, the largest |curvature| of the run of 2^j vertices
from it in column 3 + j, as `Path.curvature_range_maxima`); `geo`, the path's end and its
progress tracker (`GEO`); a projection is a vector of `PROJECTION`'s fields.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from localmotion.geometry.path import BOUND_MARGIN_M, DETOUR_M, SKIP_SHARE, TANGENT_JUMPS
from localmotion.geometry.pose import arc_curvature

PROJECTION = ("x", "y", "s", "segment", "distance", "lateral", "beyond")
# The path's `geo` vector.
GEO = (
    "length",
    "end_x",
    "end_y",
    "end_cos",
    "end_sin",
    # the progress tracker on the path: a lap (1.0) or not, its search window and the margin
    # for the earliest branch when it acquires the path
    "closed",
    "window_m",
    "acquire_margin_m",
)
CLOSED, WINDOW, MARGIN = GEO.index("closed"), GEO.index("window_m"), GEO.index("acquire_margin_m")
END_COS, END_SIN = GEO.index("end_cos"), GEO.index("end_sin")
TWO_PI = 2.0 * math.pi
# What a compiler should inline into its callers: the small helpers, and what every tick runs
# once (a third less time a tick than as calls; the searches' rarer branches stay calls).
INLINE = frozenset(
    {
        "along_segment",
        "circle_exit",
        "circle_hit",
        "clamped_foot",
        "clip",
        "curvature_on",
        "hypot",
        "max_abs_curvature",
        "point_ahead",
        "polish",
        "project_near",
        "projection",
        "pursuit_curvature",
        "py_max",
        "py_min",
        "vertex_xy",
        "wrap",
    }
)


def hypot(dx: float, dy: float) -> float:
    """`math.hypot` within an ulp on a path's scale (libm's costs a tick 5 % more)."""
    return math.sqrt(dx * dx + dy * dy)


def wrap(angle: float) -> float:
    """`localmotion.geometry.wrap_angle`: (angle + π) % 2π − π as Python computes it.

    Within one turn either side of [0, 2π) the remainder is found without `fmod`, exactly as
    Python's float `%` finds it there: x − 2π is exact on [2π, 4π) (Sterbenz), and a negative
    remainder gets 2π added, rounded."""
    x = angle + math.pi
    if 0.0 <= x < TWO_PI:
        return x - math.pi
    if TWO_PI <= x < 2.0 * TWO_PI:
        return (x - TWO_PI) - math.pi
    if -TWO_PI < x < 0.0:
        return (x + TWO_PI) - math.pi
    return x % TWO_PI - math.pi


def segment_at(seg: np.ndarray, s_vertex: np.ndarray, s: float, hint: int) -> int:
    """`Path.segment_at` (hint < 0: none)."""
    n = seg.shape[0]
    if s < s_vertex[1]:
        return 0
    if s >= s_vertex[n - 1]:
        return n - 1
    if hint >= 0:
        guess = hint + math.floor((s - seg[hint, 5]) / seg[hint, 4])
        if 0 <= guess < n and seg[guess, 5] <= s < seg[guess, 5] + seg[guess, 4]:
            return guess
        for j in (guess + 1, guess - 1):
            if 0 <= j < n and seg[j, 5] <= s < seg[j, 5] + seg[j, 4]:
                return j
    return last_at_or_before(s_vertex, s)


def last_at_or_before(values: np.ndarray | Sequence[float], x: float) -> int:
    """The index of the last of the increasing `values` at or before `x`, -1 if none
    (`bisect_right(values, x) - 1`)."""
    low, high = 0, len(values)
    while low < high:
        middle = (low + high) // 2
        if x < values[middle]:
            high = middle
        else:
            low = middle + 1
    return low - 1


def along_segment(seg: np.ndarray, i: int, x: float, y: float) -> float:
    return (x - seg[i, 0]) * seg[i, 2] + (y - seg[i, 1]) * seg[i, 3]


def bisect(seg: np.ndarray, lo: int, hi: int, x: float, y: float) -> tuple[int, float]:
    """`Path._bisect`."""
    while hi - lo > 1:
        mid = (lo + hi) // 2
        along = along_segment(seg, mid, x, y)
        if along > seg[mid, 4]:
            lo = mid
        elif along < 0.0:
            hi = mid
        else:
            return mid, along
    along = along_segment(seg, lo, x, y)
    if along <= seg[lo, 4]:
        return lo, max(along, 0.0)
    along = along_segment(seg, hi, x, y)
    return hi, min(max(along, 0.0), seg[hi, 4])


def gallop(seg: np.ndarray, known: int, bound: int, x: float, y: float, forward: bool):
    """`Path._gallop_forward` / `_gallop_backward`."""
    step = 1
    while True:
        j = min(known + step, bound) if forward else max(known - step, bound)
        along = along_segment(seg, j, x, y)
        if j == known:
            return j, (seg[j, 4] if forward else 0.0)
        if forward and along <= seg[j, 4]:
            return bisect(seg, known, j, x, y)
        if not forward and along >= 0.0:
            return bisect(seg, j, known, x, y)
        known, step = j, step * 2


def descend(seg, s_vertex, i: int, along_i: float, lo: int, hi: int, x: float, y: float, s_bound):
    """`Path._descend`: jumps along the tangent, then bisection or galloping; the bound on
    the far side (`hi` going forward, `lo` going back) -1 until looked up, as there."""
    ahead = -1
    behind = -1
    j, along = i, along_i
    for _ in range(TANGENT_JUMPS):
        length, s0 = seg[j, 4], seg[j, 5]
        if along > length:
            if behind < 0 or j < behind:
                ahead = max(ahead, j)
        elif along < 0.0:
            if j > ahead:
                behind = j if behind < 0 else min(behind, j)
        else:
            return j, along
        s_next = s0 + along
        if hi < 0 and s_next > s_bound - BOUND_MARGIN_M:
            hi = segment_at(seg, s_vertex, s_bound, i)
        if lo < 0 and s_next < s_bound + BOUND_MARGIN_M:
            lo = segment_at(seg, s_vertex, s_bound, i)
        nxt = max(segment_at(seg, s_vertex, s_next, j), lo)
        nxt = nxt if hi < 0 else min(nxt, hi)
        if nxt == j:
            break
        j = nxt
        along = along_segment(seg, j, x, y)
    if 0 <= ahead < behind:
        return bisect(seg, ahead, behind, x, y)
    if along_i > 0.0:
        hi = segment_at(seg, s_vertex, s_bound, i) if hi < 0 else hi
        return gallop(seg, max(ahead, i), hi, x, y, True)
    lo = segment_at(seg, s_vertex, s_bound, i) if lo < 0 else lo
    return gallop(seg, behind if behind >= 0 else i, lo, x, y, False)


def polish(seg: np.ndarray, i: int, along: float, x: float, y: float) -> tuple[int, float]:
    """`Path._nearest`'s walk: neighbours while strictly closer, back then on; from a vertex,
    on past a tangle (`past_detour`)."""
    n = seg.shape[0]
    dx = x - (seg[i, 0] + along * seg[i, 2])
    dy = y - (seg[i, 1] + along * seg[i, 3])
    best = dx * dx + dy * dy
    while True:
        for step in (-1, 1):
            j = i + step
            while 0 <= j < n:
                a, dist = clamped_foot(seg, j, x, y)
                if dist >= best:
                    break
                i, along, best = j, a, dist
                j += step
        if 0.0 < along < seg[i, 4]:
            break
        j, a, dist = past_detour(seg, i, along, best, x, y)
        if j < 0:
            break
        i, along, best = j, a, dist
    return i, along


def clamped_foot(seg: np.ndarray, j: int, x: float, y: float) -> tuple[float, float]:
    """(foot on segment j, clamped to it; squared distance to it), as `Path._nearest` takes
    them."""
    length = seg[j, 4]
    a = along_segment(seg, j, x, y)
    a = 0.0 if a < 0.0 else length if length < a else a
    dx = x - (seg[j, 0] + a * seg[j, 2])
    dy = y - (seg[j, 1] + a * seg[j, 3])
    return a, dx * dx + dy * dy


def past_detour(seg, i: int, along: float, best: float, x: float, y: float):
    """`Path._past_detour`: (segment, foot, squared distance), segment -1 for none."""
    n = seg.shape[0]
    if along >= seg[i, 4]:
        vertex = i + 1
    elif along <= 0.0 < i:
        vertex = i
    else:
        return -1, 0.0, 0.0
    if vertex + 1 >= n:
        return -1, 0.0, 0.0
    if seg[vertex - 1, 2] * seg[vertex, 2] + seg[vertex - 1, 3] * seg[vertex, 3] >= 0.0:
        return -1, 0.0, 0.0
    cx, cy = seg[vertex, 0], seg[vertex, 1]
    j = vertex + 1
    while j < n:
        if (seg[j, 0] - cx) * (seg[j, 0] - cx) + (seg[j, 1] - cy) * (seg[j, 1] - cy) > (
            DETOUR_M * DETOUR_M
        ):
            return -1, 0.0, 0.0
        a, dist = clamped_foot(seg, j, x, y)
        if dist < best:
            return j, a, dist
        j += 1
    return -1, 0.0, 0.0


def project_near(seg, s_vertex, x: float, y: float, hint: int, window_m: float, out):
    """`Path.project_near` into `out` (the fields of `PROJECTION`)."""
    n = seg.shape[0]
    i = 0 if hint < 0 else n - 1 if hint > n - 1 else hint
    length, s0 = seg[i, 4], seg[i, 5]
    along = along_segment(seg, i, x, y)
    if along > length:  # the window's last segment looked up only if needed (`_descend`)
        hi = -1 if window_m < math.inf else n - 1
        i, along = descend(seg, s_vertex, i, along, i, hi, x, y, s0 + length + window_m)
    elif along < 0.0:
        lo = -1 if window_m < math.inf else 0
        i, along = descend(seg, s_vertex, i, along, lo, i, x, y, s0 - window_m)
    i, along = polish(seg, i, along, x, y)
    projection(seg, i, along, x, y, out)


def projection(seg, i: int, along: float, x: float, y: float, out) -> None:
    """`Path._projection` into `out`: the closest point, its arclength, the offsets."""
    n = seg.shape[0]
    ax, ay, ux, uy, length, s0 = seg[i, 0], seg[i, 1], seg[i, 2], seg[i, 3], seg[i, 4], seg[i, 5]
    qx, qy = ax + along * ux, ay + along * uy
    dx, dy = x - qx, y - qy
    distance = hypot(dx, dy)
    lateral = math.copysign(distance, ux * dy - uy * dx)
    beyond = 0.0
    if i == 0 or i == n - 1:
        t = (x - ax) * ux + (y - ay) * uy
        beyond = t if i == 0 and t < 0.0 else 0.0
        if i == n - 1 and t > length:
            beyond = t - length
        if beyond != 0.0:
            lateral = ux * (y - ay) - uy * (x - ax)
    out[0], out[1], out[2], out[3] = qx, qy, s0 + along, i
    out[4], out[5], out[6] = distance, lateral, beyond


def whole_path_dist_sq(seg, s_vertex, k: int, x: float, y: float) -> tuple[float, float]:
    """`Path.project`'s (squared distance, foot) on segment k."""
    along = min(max(along_segment(seg, k, x, y), 0.0), s_vertex[k + 1] - s_vertex[k])
    dx = x - (seg[k, 0] + along * seg[k, 2])
    dy = y - (seg[k, 1] + along * seg[k, 3])
    return dx * dx + dy * dy, along


def acquire(seg, s_vertex, geo, x: float, y: float, out) -> None:
    """`ProgressTracker`'s first update: `Path.project` preferring the earliest branch within
    the tracker's margin of the nearest; on a closed path, a start behind the start line is
    the lap's."""
    n, margin_m = seg.shape[0], geo[MARGIN]
    best, i, best_along = math.inf, 0, 0.0
    for k in range(n):
        dist_sq, along = whole_path_dist_sq(seg, s_vertex, k, x, y)
        if dist_sq < best:
            best, i, best_along = dist_sq, k, along
    margin_sq = (math.sqrt(best) + margin_m) ** 2
    first = 0
    while whole_path_dist_sq(seg, s_vertex, first, x, y)[0] > margin_sq:
        first += 1
    if first < i:
        project_near(seg, s_vertex, x, y, first, math.inf, out)
    else:
        projection(seg, i, best_along, x, y, out)
    if geo[CLOSED] > 0.0:  # the start line's projection replaces it if the start is behind
        nearest = (out[0], out[1], out[2], out[3], out[4], out[5], out[6])
        project_near(seg, s_vertex, x, y, 0, 0.0, out)
        behind_m = -out[6]
        if not (behind_m > 0.0 and geo[0] - nearest[2] <= behind_m + margin_m):
            for k in range(7):
                out[k] = nearest[k]


def py_min(a: float, b: float) -> float:
    """Python's `min(a, b)`."""
    return b if b < a else a


def py_max(a: float, b: float) -> float:
    """Python's `max(a, b)`."""
    return b if b > a else a


def clip(value: float, limit: float) -> float:
    return py_max(-limit, py_min(limit, value))


def pursuit_curvature(x, y, c, s, tx, ty, max_curvature):
    """`localmotion.control.pursuit_curvature` (c, s: the cosine and sine of the yaw)."""
    dx, dy = tx - x, ty - y
    return arc_curvature(c * dx + s * dy, -s * dx + c * dy, max_curvature)


def point_ahead(seg, s_vertex, geo, s: float, hint: int) -> tuple[float, float]:
    """`PursuitController.point_ahead` on a path without cusps (`Path.point_at`): clamped to
    the start and to the final waypoint."""
    if s <= 0.0:
        return seg[0, 0], seg[0, 1]
    if s >= geo[0]:
        return geo[1], geo[2]
    i = segment_at(seg, s_vertex, s, hint)
    u = s - seg[i, 5]
    return seg[i, 0] + u * seg[i, 2], seg[i, 1] + u * seg[i, 3]


def skip_from(s_vertex: np.ndarray, k: int, gap_m: float) -> int:
    """`Path._skip_from`: the first vertex after k at least `SKIP_SHARE`·gap past vertex k
    (bisect_left(s_vertex, target, k + 1)), guessed first from the spacing after vertex k."""
    target = s_vertex[k] + SKIP_SHARE * gap_m
    lo, n = k + 1, s_vertex.size
    if lo >= n or s_vertex[lo] >= target:
        return lo
    guess = k + math.ceil((target - s_vertex[k]) / (s_vertex[lo] - s_vertex[k]))
    if lo < guess < n and s_vertex[guess - 1] < target <= s_vertex[guess]:
        return guess
    hi = n
    while lo < hi:
        mid = (lo + hi) // 2
        if s_vertex[mid] < target:
            lo = mid + 1
        else:
            hi = mid
    return lo


def vertex_xy(seg: np.ndarray, geo: np.ndarray, k: int) -> tuple[float, float]:
    """`Path._vertex`: vertex k (the end point for k = the segments' count)."""
    if k == seg.shape[0]:
        return geo[1], geo[2]
    return seg[k, 0], seg[k, 1]


def first_vertex_outside(seg, s_vertex, geo, cx: float, cy: float, r_sq: float, k0: int):
    """`Path._first_vertex_outside` (-1: none)."""
    radius_m = math.sqrt(r_sq)
    k = k0
    while k <= seg.shape[0]:
        x, y = vertex_xy(seg, geo, k)
        dist_sq = (x - cx) * (x - cx) + (y - cy) * (y - cy)
        if dist_sq >= r_sq:
            return k
        k = skip_from(s_vertex, k, radius_m - math.sqrt(dist_sq))
    return -1


def first_segment_meeting(seg, s_vertex, geo, cx, cy, r_sq, first: int, last: int) -> int:
    """`Path._first_segment_meeting` (-1: none)."""
    radius_m = math.sqrt(r_sq)
    i = first
    while i <= last:
        ax, ay, ux, uy, s0 = seg[i, 0], seg[i, 1], seg[i, 2], seg[i, 3], seg[i, 5]
        a_sq = (ax - cx) * (ax - cx) + (ay - cy) * (ay - cy)
        j = skip_from(s_vertex, i, abs(math.sqrt(a_sq) - radius_m)) - 1
        if j > i:
            i = j
            continue
        length = s_vertex[i + 1] - s0
        along = py_min(py_max((cx - ax) * ux + (cy - ay) * uy, 0.0), length)
        near_x, near_y = cx - ax - along * ux, cy - ay - along * uy
        bx, by = vertex_xy(seg, geo, i + 1)
        far_sq = py_max(a_sq, (bx - cx) * (bx - cx) + (by - cy) * (by - cy))
        if near_x * near_x + near_y * near_y <= r_sq and far_sq >= r_sq:
            return i
        i += 1
    return -1


def circle_hit(seg, i: int, cx: float, cy: float, r_sq: float) -> tuple[bool, float, float]:
    """`Path._circle_hit`: (found, x, y) of the crossing further along segment i."""
    ax, ay, ux, uy, length = seg[i, 0], seg[i, 1], seg[i, 2], seg[i, 3], seg[i, 4]
    fx, fy = ax - cx, ay - cy
    b = fx * ux + fy * uy
    disc = b * b - (fx * fx + fy * fy - r_sq)
    if disc >= 0.0:
        root = math.sqrt(disc)
        for along in (-b + root, -b - root):
            if 0.0 <= along <= length:
                return True, ax + along * ux, ay + along * uy
    return False, math.nan, math.nan


def circle_exit(seg, s_vertex, geo, cx: float, cy: float, radius_m: float, proj):
    """`Path.circle_exit` from the projection `proj`: (found, x, y)."""
    r_sq = radius_m * radius_m
    s_c, segment, distance = proj[2], int(proj[3]), proj[4]
    if distance < radius_m:
        first = max(segment_at(seg, s_vertex, s_c + radius_m - distance, segment), segment)
        k = first_vertex_outside(seg, s_vertex, geo, cx, cy, r_sq, first + 1)
        return (False, math.nan, math.nan) if k < 0 else circle_hit(seg, k - 1, cx, cy, r_sq)
    last = segment_at(seg, s_vertex, s_c + radius_m + distance, segment)
    i = first_segment_meeting(seg, s_vertex, geo, cx, cy, r_sq, segment, last)
    return (False, math.nan, math.nan) if i < 0 else circle_hit(seg, i, cx, cy, r_sq)


def curvature_on(seg, s_vertex, vertex, i: int, s: float) -> float:
    """`Path._curvature_on`: `curvature_at`(s) given i, the segment holding s."""
    n = seg.shape[0]
    if s <= 0.0 or s >= s_vertex[n]:
        return vertex[0, 0] if s <= 0.0 else vertex[n, 0]
    w = (s - seg[i, 5]) / seg[i, 4]
    return (1.0 - w) * vertex[i, 0] + w * vertex[i + 1, 0]


def blended_heading_on(seg, s_vertex, vertex, i: int, s: float) -> float:
    """`Path.blended_heading_at`(s) given i, the segment holding s: the heading turned
    linearly across each vertex."""
    n = seg.shape[0]
    if s <= 0.0 or s >= s_vertex[n]:
        return seg[0, 6] if s <= 0.0 else seg[n - 1, 6]
    heading, s0 = seg[i, 6], seg[i, 5]
    from_start, to_end = py_max(s - s0, 0.0), py_max(s0 + seg[i, 4] - s, 0.0)
    if from_start < vertex[i, 1]:
        return wrap(heading - 0.5 * vertex[i, 2] * (1.0 - from_start / vertex[i, 1]))
    if to_end < vertex[i + 1, 1]:
        return wrap(heading + 0.5 * vertex[i + 1, 2] * (1.0 - to_end / vertex[i + 1, 1]))
    return heading


def max_abs_curvature(seg, s_vertex, vertex, s_from: float, s_to: float, hint: int) -> float:
    """`Path.max_abs_curvature`: the largest |κ| on [s_from, s_to], at an end or at a vertex
    inside (from the range maxima in `vertex`'s columns 3 on)."""
    first = segment_at(seg, s_vertex, s_from, hint)
    last = segment_at(seg, s_vertex, s_to, first)
    largest = abs(curvature_on(seg, s_vertex, vertex, first, s_from))
    at_end = abs(curvature_on(seg, s_vertex, vertex, last, s_to))
    if at_end > largest:
        largest = at_end
    count = last - first  # vertices first + 1 .. last lie inside
    if count > 0:
        level = 0
        while (2 << level) <= count:
            level += 1
        inside = py_max(vertex[first + 1, 3 + level], vertex[last + 1 - (1 << level), 3 + level])
        if inside > largest:
            largest = inside
    return largest
