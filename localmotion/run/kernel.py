"""A compiled episode loop for the kinematic backend (numba): every built-in law,
`pure_pursuit`, `pure_pursuit_circle`, `adaptive_pure_pursuit`, `regulated_pure_pursuit` and
`stanley`.

`run_episode` restates, operation for operation in the same order, the scalar code one
kinematic episode of these controllers runs on a path without cusps: the progress search
(`Path.project_near` within the tracker's window: tangent jumps, galloping, bisection, polish),
`PathFollower.compute` with the law's `steer` and `regulate_speed` (the pursuit's lookahead
point or the circle's exit, the adaptive lookahead shortened by the curvature ahead, the
regulated speed and turn on the spot, Stanley's front-axle terms and damping), the
unicycle and bicycle models of `localmotion.control.vehicle`, `EpisodeEnd`'s rules and the
per-tick log of `run.episode`. It steps one episode to its end in compiled code and writes
its log into a buffer. The batched engine (`localmotion.run.batch`) uses it for every episode
whose batched law declares `compiled = True`; `tests/run/test_batch.py` holds its results to
the scalar loop's (every metric within 1e-9).

Arrays it reads: `seg`, one row per segment (ax, ay, ux, uy, length, s_start, heading);
`s_vertex`, the vertex arclengths; `vertex`, one row per vertex (curvature, blending
half-window, turn; for the adaptive law, then the largest |curvature| of the run of 2^j
vertices from it in column 3 + j, as `Path.max_abs_curvature`'s table); `params`, `start`
and `geo`, laid out by `PARAMS` + `LAW_PARAMS`, `START` and `GEO`.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from localmotion.control.pursuit import RECOVERY_MARGIN
from localmotion.geometry.path import BOUND_MARGIN_M, SKIP_SHARE, TANGENT_JUMPS
from localmotion.run.episode import CLOSING_MPS, STOPPED_MPS, EpisodeEnd
from localmotion.run.log import LOG_COLUMNS

# The episode's parameters, in the order of the `params` vector: the scenario's, the vehicle's,
# the follower's, the tracker's, then the law's (`LAW_PARAMS`, 0.0 where a law has none).
PARAMS = (
    "dt_s",
    "time_limit_s",
    "goal_tolerance_m",  # the scenario's (EpisodeEnd)
    "goal_pass",  # 1.0: goal.mode is pass
    "recovery_s",  # goal.recovery_s
    "stuck_after_s",
    "bicycle",  # 1.0 for the bicycle model, 0.0 for the unicycle
    "max_speed_mps",
    "max_reverse_speed_mps",
    "max_accel_mps2",
    "max_decel_mps2",
    "max_curvature_1pm",  # the vehicle config's
    "spec_curvature_1pm",  # the vehicle spec's (with the steering limit)
    "max_yaw_rate_radps",
    "wheelbase_m",
    "max_steer_rad",
    "max_steer_rate_radps",
    "target_speed_mps",
    "follower_tolerance_m",  # the controller's goal tolerance
    "stop_speed_mps",
    "goal_decel_mps2",  # min(the controller's, the vehicle's braking limit)
)
LAW_PARAMS = (
    "law",  # PURSUIT, ADAPTIVE, STANLEY, REGULATED or CIRCLE
    "lookahead_m",  # the pursuits' schedule
    "lookahead_gain_s",
    "max_lookahead_m",
    "curvature_gain_m",  # adaptive_pure_pursuit's k_κ
    "lookahead_floor_m",  # and its shortest lookahead
    "gain",  # stanley's k
    "softening_mps",
    "yaw_rate_gain_s",
    "steer_damping_s",
    "heading_filter_s",
    "at_front_axle",  # 1.0: the reference point is the front axle
    "law_wheelbase_m",  # the vehicle's, or the unicycle's virtual one
    "steer_limit_rad",  # min(max_steer_rad, atan(L·κ_max))
    # regulated_pure_pursuit's: 1.0 where it regulates on the curvature; its constraints
    "regulation",
    "min_radius_m",
    "min_regulated_speed_mps",
    "approach_distance_m",
    "min_approach_speed_mps",
    "regulated_accel_mps2",
    "regulated_decel_mps2",
    "curvature_lookahead_m",  # NaN: on the carrot's curvature
    "rotates",  # 1.0: it turns on the spot (a unicycle with rotate_to_heading)
    "rotate_min_angle_rad",
    "rotate_yaw_rate_radps",
    "rotate_speed_mps",
)
PURSUIT, ADAPTIVE, STANLEY, REGULATED, CIRCLE = 0.0, 1.0, 2.0, 3.0, 4.0
_P = {name: k for k, name in enumerate(PARAMS + LAW_PARAMS)}
_DT, _TIME_LIMIT, _END_TOL = _P["dt_s"], _P["time_limit_s"], _P["goal_tolerance_m"]
_GOAL_PASS, _RECOVERY, _STUCK_AFTER = _P["goal_pass"], _P["recovery_s"], _P["stuck_after_s"]
_PROGRESS_M = EpisodeEnd.PROGRESS_M
_BICYCLE = _P["bicycle"]
_MAX_SPEED, _MAX_REVERSE = _P["max_speed_mps"], _P["max_reverse_speed_mps"]
_MAX_ACCEL, _MAX_DECEL = _P["max_accel_mps2"], _P["max_decel_mps2"]
_MAX_KAPPA, _SPEC_KAPPA = _P["max_curvature_1pm"], _P["spec_curvature_1pm"]
_MAX_YAW_RATE, _WHEELBASE = _P["max_yaw_rate_radps"], _P["wheelbase_m"]
_MAX_STEER, _MAX_STEER_RATE = _P["max_steer_rad"], _P["max_steer_rate_radps"]
_TARGET_SPEED, _TOL = _P["target_speed_mps"], _P["follower_tolerance_m"]
_STOP_SPEED, _GOAL_DECEL = _P["stop_speed_mps"], _P["goal_decel_mps2"]
_LAW = _P["law"]
_LOOKAHEAD, _GAIN_S, _MAX_LOOKAHEAD = (
    _P["lookahead_m"],
    _P["lookahead_gain_s"],
    _P["max_lookahead_m"],
)
_KAPPA_GAIN, _FLOOR = _P["curvature_gain_m"], _P["lookahead_floor_m"]
_K, _SOFT, _YAW_GAIN = _P["gain"], _P["softening_mps"], _P["yaw_rate_gain_s"]
_STEER_TAU, _HEADING_TAU = _P["steer_damping_s"], _P["heading_filter_s"]
_AT_FRONT, _LAW_WHEELBASE, _STEER_LIMIT = (
    _P["at_front_axle"],
    _P["law_wheelbase_m"],
    _P["steer_limit_rad"],
)
_REGULATION, _MIN_RADIUS, _MIN_REGULATED = (
    _P["regulation"],
    _P["min_radius_m"],
    _P["min_regulated_speed_mps"],
)
_APPROACH, _MIN_APPROACH = _P["approach_distance_m"], _P["min_approach_speed_mps"]
_REG_ACCEL, _REG_DECEL = _P["regulated_accel_mps2"], _P["regulated_decel_mps2"]
_KAPPA_LOOKAHEAD, _ROTATES = _P["curvature_lookahead_m"], _P["rotates"]
_ROTATE_ANGLE, _ROTATE_YAW_RATE, _ROTATE_SPEED = (
    _P["rotate_min_angle_rad"],
    _P["rotate_yaw_rate_radps"],
    _P["rotate_speed_mps"],
)
START = ("x", "y", "yaw", "speed", "time", "steer", "yaw_rate")  # the state at t = 0
PROJECTION = ("x", "y", "s", "segment", "distance", "lateral", "beyond")
# The path's `geo` vector.
GEO = (
    "length",
    "end_x",
    "end_y",
    "end_heading",
    "end_curvature",
    "end_cos",
    "end_sin",
    # the progress tracker on the path: a lap (1.0) or not, its search window and the margin
    # for the earliest branch when it acquires the path
    "closed",
    "window_m",
    "acquire_margin_m",
)
_CLOSED, _WINDOW, _MARGIN = (
    GEO.index("closed"),
    GEO.index("window_m"),
    GEO.index("acquire_margin_m"),
)
LOGGED = LOG_COLUMNS.index("compute_us")  # log columns the loop writes: those before it
DROPPED = -2  # status: the command was not finite (the scalar loop raises)
FULL = -3  # status: the log buffer filled before the episode ended
_TWO_PI = 2.0 * math.pi
_LAST_TIME = 10  # in a controller's `memory`: its last tick's time
# Then the last tick's notes (`Diagnostics.extra`): whether the law steered (1.0; 0.0 when the
# follower drove back to the end point), and up to three of the law's values (`tick.NOTES`).
_NOTES = 11
_HELD = _NOTES + 4  # the pursuit's last curvature (`PursuitController.holds_steering`)
_RECOVERING = _HELD + 1  # 1.0 once the end line was reached outside the goal
_AWAY = _HELD + 2  # 1.0 while the recovery turns away (`recovery_curvature`)
MEMORY_SIZE = _HELD + 3
# `run_episode`'s scratch: the state, the progress, the last tick's pose, the memory.
_PROJ_AT = len(START)
_LAST_AT = _PROJ_AT + len(PROJECTION)
_MEMORY_AT = _LAST_AT + 4  # the last tick's x, y and its yaw's cosine and sine
_ANCHOR_AT = _MEMORY_AT + MEMORY_SIZE  # the stuck timer's progress and time
WORK_SIZE = _ANCHOR_AT + 2

# Without numba's reference counting (`_nrt=False`): the loop allocates nothing (its scratch
# arrays come from the caller), and every array an inlined helper took as an argument cost
# a tick an atomic increment and decrement, some twenty a tick.
_jit = numba.njit(cache=True, nogil=True, error_model="numpy", _nrt=False)
# Inlined into their callers in numba's own IR: the small helpers, and what every tick runs
# once, the adaptive lookahead's curvature samples and the circle's exit (a third less time a
# tick than as calls; the searches' rarer branches and Stanley's terms stay calls, which keeps
# the first compile near 20 s).
_inline = numba.njit(cache=True, nogil=True, error_model="numpy", _nrt=False, inline="always")


@_inline
def _hypot(dx: float, dy: float) -> float:
    """`math.hypot` within an ulp on a path's scale (libm's costs a tick 5 % more)."""
    return math.sqrt(dx * dx + dy * dy)


@_inline
def _wrap(angle: float) -> float:
    """`localmotion.geometry.wrap_angle`: (angle + π) % 2π − π as Python computes it.

    Within one turn either side of [0, 2π) the remainder is found without `fmod`, exactly as
    Python's float `%` finds it there: x − 2π is exact on [2π, 4π) (Sterbenz), and a negative
    remainder gets 2π added, rounded."""
    x = angle + math.pi
    if 0.0 <= x < _TWO_PI:
        return x - math.pi
    if _TWO_PI <= x < 2.0 * _TWO_PI:
        return (x - _TWO_PI) - math.pi
    if -_TWO_PI < x < 0.0:
        return (x + _TWO_PI) - math.pi
    return x % _TWO_PI - math.pi


@_jit
def _segment_at(seg: np.ndarray, s_vertex: np.ndarray, s: float, hint: int) -> int:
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
    lo, hi = 0, n + 1  # bisect_right(s_vertex, s) - 1
    while lo < hi:
        mid = (lo + hi) // 2
        if s < s_vertex[mid]:
            hi = mid
        else:
            lo = mid + 1
    return lo - 1


@_inline
def _along(seg: np.ndarray, i: int, x: float, y: float) -> float:
    return (x - seg[i, 0]) * seg[i, 2] + (y - seg[i, 1]) * seg[i, 3]


@_jit
def _bisect(seg: np.ndarray, lo: int, hi: int, x: float, y: float) -> tuple[int, float]:
    """`Path._bisect`."""
    while hi - lo > 1:
        mid = (lo + hi) // 2
        along = _along(seg, mid, x, y)
        if along > seg[mid, 4]:
            lo = mid
        elif along < 0.0:
            hi = mid
        else:
            return mid, along
    along = _along(seg, lo, x, y)
    if along <= seg[lo, 4]:
        return lo, max(along, 0.0)
    along = _along(seg, hi, x, y)
    return hi, min(max(along, 0.0), seg[hi, 4])


@_jit
def _gallop(seg: np.ndarray, known: int, bound: int, x: float, y: float, forward: bool):
    """`Path._gallop_forward` / `_gallop_backward`."""
    step = 1
    while True:
        j = min(known + step, bound) if forward else max(known - step, bound)
        along = _along(seg, j, x, y)
        if j == known:
            return j, (seg[j, 4] if forward else 0.0)
        if forward and along <= seg[j, 4]:
            return _bisect(seg, known, j, x, y)
        if not forward and along >= 0.0:
            return _bisect(seg, j, known, x, y)
        known, step = j, step * 2


@_jit
def _descend(seg, s_vertex, i: int, along_i: float, lo: int, hi: int, x: float, y: float, s_bound):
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
            hi = _segment_at(seg, s_vertex, s_bound, i)
        if lo < 0 and s_next < s_bound + BOUND_MARGIN_M:
            lo = _segment_at(seg, s_vertex, s_bound, i)
        nxt = max(_segment_at(seg, s_vertex, s_next, j), lo)
        nxt = nxt if hi < 0 else min(nxt, hi)
        if nxt == j:
            break
        j = nxt
        along = _along(seg, j, x, y)
    if 0 <= ahead < behind:
        return _bisect(seg, ahead, behind, x, y)
    if along_i > 0.0:
        hi = _segment_at(seg, s_vertex, s_bound, i) if hi < 0 else hi
        return _gallop(seg, max(ahead, i), hi, x, y, True)
    lo = _segment_at(seg, s_vertex, s_bound, i) if lo < 0 else lo
    return _gallop(seg, behind if behind >= 0 else i, lo, x, y, False)


@_inline
def _polish(seg: np.ndarray, i: int, along: float, x: float, y: float) -> tuple[int, float]:
    """`Path._polish`: neighbours while strictly closer, back then on."""
    n = seg.shape[0]
    dx = x - (seg[i, 0] + along * seg[i, 2])
    dy = y - (seg[i, 1] + along * seg[i, 3])
    best = dx * dx + dy * dy
    for step in (-1, 1):
        j = i + step
        while 0 <= j < n:
            length = seg[j, 4]
            a = _along(seg, j, x, y)
            a = 0.0 if a < 0.0 else length if length < a else a
            dx = x - (seg[j, 0] + a * seg[j, 2])
            dy = y - (seg[j, 1] + a * seg[j, 3])
            dist = dx * dx + dy * dy
            if dist >= best:
                break
            i, along, best = j, a, dist
            j += step
    return i, along


@_inline
def _project_near(seg, s_vertex, x: float, y: float, hint: int, window_m: float, out):
    """`Path.project_near` into `out` (the fields of `PROJECTION`)."""
    n = seg.shape[0]
    i = 0 if hint < 0 else n - 1 if hint > n - 1 else hint
    length, s0 = seg[i, 4], seg[i, 5]
    along = _along(seg, i, x, y)
    if along > length:  # the window's last segment looked up only if needed (`_descend`)
        hi = -1 if window_m < math.inf else n - 1
        i, along = _descend(seg, s_vertex, i, along, i, hi, x, y, s0 + length + window_m)
    elif along < 0.0:
        lo = -1 if window_m < math.inf else 0
        i, along = _descend(seg, s_vertex, i, along, lo, i, x, y, s0 - window_m)
    i, along = _polish(seg, i, along, x, y)
    _projection(seg, i, along, x, y, out)


@_inline
def _projection(seg, i: int, along: float, x: float, y: float, out) -> None:
    """`Path._projection` into `out`: the closest point, its arclength, the offsets."""
    n = seg.shape[0]
    ax, ay, ux, uy, length, s0 = seg[i, 0], seg[i, 1], seg[i, 2], seg[i, 3], seg[i, 4], seg[i, 5]
    qx, qy = ax + along * ux, ay + along * uy
    dx, dy = x - qx, y - qy
    distance = _hypot(dx, dy)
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


@_jit
def _whole_path_dist_sq(seg, s_vertex, k: int, x: float, y: float) -> tuple[float, float]:
    """`Path.project`'s (squared distance, foot) on segment k."""
    along = min(max(_along(seg, k, x, y), 0.0), s_vertex[k + 1] - s_vertex[k])
    dx = x - (seg[k, 0] + along * seg[k, 2])
    dy = y - (seg[k, 1] + along * seg[k, 3])
    return dx * dx + dy * dy, along


@_jit
def _acquire(seg, s_vertex, geo, x: float, y: float, out) -> None:
    """`ProgressTracker`'s first update: `Path.project` preferring the earliest branch within
    the tracker's margin of the nearest; on a closed path, a start behind the start line is
    the lap's."""
    n, margin_m = seg.shape[0], geo[_MARGIN]
    best, i, best_along = math.inf, 0, 0.0
    for k in range(n):
        dist_sq, along = _whole_path_dist_sq(seg, s_vertex, k, x, y)
        if dist_sq < best:
            best, i, best_along = dist_sq, k, along
    margin_sq = (math.sqrt(best) + margin_m) ** 2
    first = 0
    while _whole_path_dist_sq(seg, s_vertex, first, x, y)[0] > margin_sq:
        first += 1
    if first < i:
        _project_near(seg, s_vertex, x, y, first, math.inf, out)
    else:
        _projection(seg, i, best_along, x, y, out)
    if geo[_CLOSED] > 0.0:  # the start line's projection replaces it if the start is behind
        nearest = (out[0], out[1], out[2], out[3], out[4], out[5], out[6])
        _project_near(seg, s_vertex, x, y, 0, 0.0, out)
        behind_m = -out[6]
        if not (behind_m > 0.0 and geo[0] - nearest[2] <= behind_m + margin_m):
            for k in range(7):
                out[k] = nearest[k]


@_inline
def _min(a: float, b: float) -> float:
    """Python's `min(a, b)`."""
    return b if b < a else a


@_inline
def _max(a: float, b: float) -> float:
    """Python's `max(a, b)`."""
    return b if b > a else a


@_inline
def _clip(value: float, limit: float) -> float:
    return _max(-limit, _min(limit, value))


@_inline
def _towards(current: float, target: float, max_step: float) -> float:
    """`localmotion.control.vehicle._towards`."""
    if abs(target - current) <= max_step:
        return target
    value = current + math.copysign(max_step, target - current)
    while abs(value - current) > max_step:
        value = np.nextafter(value, current)
    return value


@_inline
def _pursuit_curvature(x, y, c, s, tx, ty, max_curvature):
    """`localmotion.control.pursuit_curvature` (c, s: the cosine and sine of the yaw)."""
    dx, dy = tx - x, ty - y
    x_r, y_r = c * dx + s * dy, -s * dx + c * dy
    dist_sq = x_r * x_r + y_r * y_r
    if dist_sq <= 1e-18:
        return 0.0
    if x_r > 0.0:
        return 2.0 * y_r / dist_sq
    distance = math.sqrt(dist_sq)
    turn = max_curvature if math.isfinite(max_curvature) else 2.0 / distance
    return -turn if y_r < -1e-9 * distance else turn


@_inline
def _point_ahead(seg, s_vertex, geo, s: float, hint: int) -> tuple[float, float]:
    """`PursuitController.point_ahead` on a path without cusps."""
    if s <= 0.0:
        return seg[0, 0], seg[0, 1]
    if s >= geo[0]:
        return geo[1], geo[2]
    i = _segment_at(seg, s_vertex, s, hint)
    u = s - seg[i, 5]
    return seg[i, 0] + u * seg[i, 2], seg[i, 1] + u * seg[i, 3]


@_jit
def _skip_from(s_vertex: np.ndarray, k: int, gap_m: float) -> int:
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


@_inline
def _vertex_xy(seg: np.ndarray, geo: np.ndarray, k: int) -> tuple[float, float]:
    """`Path._vertex`: vertex k (the end point for k = the segments' count)."""
    if k == seg.shape[0]:
        return geo[1], geo[2]
    return seg[k, 0], seg[k, 1]


@_jit
def _first_vertex_outside(seg, s_vertex, geo, cx: float, cy: float, r_sq: float, k0: int):
    """`Path._first_vertex_outside` (-1: none)."""
    radius_m = math.sqrt(r_sq)
    k = k0
    while k <= seg.shape[0]:
        x, y = _vertex_xy(seg, geo, k)
        dist_sq = (x - cx) * (x - cx) + (y - cy) * (y - cy)
        if dist_sq >= r_sq:
            return k
        k = _skip_from(s_vertex, k, radius_m - math.sqrt(dist_sq))
    return -1


@_jit
def _first_segment_meeting(seg, s_vertex, geo, cx, cy, r_sq, first: int, last: int) -> int:
    """`Path._first_segment_meeting` (-1: none)."""
    radius_m = math.sqrt(r_sq)
    i = first
    while i <= last:
        ax, ay, ux, uy, s0 = seg[i, 0], seg[i, 1], seg[i, 2], seg[i, 3], seg[i, 5]
        a_sq = (ax - cx) * (ax - cx) + (ay - cy) * (ay - cy)
        j = _skip_from(s_vertex, i, abs(math.sqrt(a_sq) - radius_m)) - 1
        if j > i:
            i = j
            continue
        length = s_vertex[i + 1] - s0
        along = _min(_max((cx - ax) * ux + (cy - ay) * uy, 0.0), length)
        near_x, near_y = cx - ax - along * ux, cy - ay - along * uy
        bx, by = _vertex_xy(seg, geo, i + 1)
        far_sq = _max(a_sq, (bx - cx) * (bx - cx) + (by - cy) * (by - cy))
        if near_x * near_x + near_y * near_y <= r_sq and far_sq >= r_sq:
            return i
        i += 1
    return -1


@_inline
def _circle_hit(seg, i: int, cx: float, cy: float, r_sq: float) -> tuple[bool, float, float]:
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


@_inline
def _circle_exit(seg, s_vertex, geo, cx: float, cy: float, radius_m: float, proj):
    """`Path.circle_exit` from the projection `proj`: (found, x, y)."""
    r_sq = radius_m * radius_m
    s_c, segment, distance = proj[2], int(proj[3]), proj[4]
    if distance < radius_m:
        first = max(_segment_at(seg, s_vertex, s_c + radius_m - distance, segment), segment)
        k = _first_vertex_outside(seg, s_vertex, geo, cx, cy, r_sq, first + 1)
        return (False, math.nan, math.nan) if k < 0 else _circle_hit(seg, k - 1, cx, cy, r_sq)
    last = _segment_at(seg, s_vertex, s_c + radius_m + distance, segment)
    i = _first_segment_meeting(seg, s_vertex, geo, cx, cy, r_sq, segment, last)
    return (False, math.nan, math.nan) if i < 0 else _circle_hit(seg, i, cx, cy, r_sq)


@_inline
def _curvature_on(seg, s_vertex, vertex, i: int, s: float) -> float:
    """`Path._curvature_on`: `curvature_at`(s) given i, the segment holding s."""
    n = seg.shape[0]
    if s <= 0.0 or s >= s_vertex[n]:
        return vertex[0, 0] if s <= 0.0 else vertex[n, 0]
    w = (s - seg[i, 5]) / seg[i, 4]
    return (1.0 - w) * vertex[i, 0] + w * vertex[i + 1, 0]


@_jit
def _blended_heading_on(seg, s_vertex, vertex, i: int, s: float) -> float:
    """`Path.blended_heading_at`(s) given i, the segment holding s: the heading turned
    linearly across each vertex."""
    n = seg.shape[0]
    if s <= 0.0 or s >= s_vertex[n]:
        return seg[0, 6] if s <= 0.0 else seg[n - 1, 6]
    heading, s0 = seg[i, 6], seg[i, 5]
    from_start, to_end = _max(s - s0, 0.0), _max(s0 + seg[i, 4] - s, 0.0)
    if from_start < vertex[i, 1]:
        return _wrap(heading - 0.5 * vertex[i, 2] * (1.0 - from_start / vertex[i, 1]))
    if to_end < vertex[i + 1, 1]:
        return _wrap(heading + 0.5 * vertex[i + 1, 2] * (1.0 - to_end / vertex[i + 1, 1]))
    return heading


@_inline
def _max_abs_curvature(seg, s_vertex, vertex, s_from: float, s_to: float, hint: int) -> float:
    """`Path.max_abs_curvature`: the largest |κ| on [s_from, s_to], at an end or at a vertex
    inside (from the range maxima in `vertex`'s columns 3 on)."""
    first = _segment_at(seg, s_vertex, s_from, hint)
    last = _segment_at(seg, s_vertex, s_to, first)
    largest = abs(_curvature_on(seg, s_vertex, vertex, first, s_from))
    at_end = abs(_curvature_on(seg, s_vertex, vertex, last, s_to))
    if at_end > largest:
        largest = at_end
    count = last - first  # vertices first + 1 .. last lie inside
    if count > 0:
        level = 0
        while (2 << level) <= count:
            level += 1
        inside = _max(vertex[first + 1, 3 + level], vertex[last + 1 - (1 << level), 3 + level])
        if inside > largest:
            largest = inside
    return largest


@_inline
def _pursue(seg, s_vertex, vertex, geo, p, state, c, s, proj, memory):
    """`PursuitController.steer` (`AdaptivePurePursuit`'s lookahead for ADAPTIVE, the circle's
    exit for CIRCLE): (curvature, aim x, aim y, lookahead); the law's notes into `memory`'s."""
    lookahead = _min(p[_MAX_LOOKAHEAD], p[_LOOKAHEAD] + p[_GAIN_S] * abs(state[3]))
    if p[_LAW] == ADAPTIVE:
        hint = int(proj[3])
        ahead = _max_abs_curvature(seg, s_vertex, vertex, proj[2], proj[2] + lookahead, hint)
        factor = 1.0 + p[_KAPPA_GAIN] * ahead
        memory[_NOTES + 1], memory[_NOTES + 2], memory[_NOTES + 3] = lookahead, ahead, factor
        lookahead = _max(p[_FLOOR], lookahead / factor)
    found = False
    if p[_LAW] == CIRCLE:  # `PurePursuitCircle.lookahead_point`: the exit, else the point ahead
        found, tx, ty = _circle_exit(seg, s_vertex, geo, state[0], state[1], lookahead, proj)
        memory[_NOTES + 1] = 0.0 if found else 1.0
    if not found:
        tx, ty = _point_ahead(seg, s_vertex, geo, proj[2] + lookahead, int(proj[3]))
    if not _holds_steering(geo, p, state, tx, ty):
        memory[_HELD] = _pursuit_curvature(state[0], state[1], c, s, tx, ty, p[_SPEC_KAPPA])
    return memory[_HELD], tx, ty, lookahead


@_inline
def _holds_steering(geo, p, state, tx: float, ty: float) -> bool:
    """`PursuitController.holds_steering`: the aim is the end point, within the tolerance."""
    near = _hypot(tx - state[0], ty - state[1]) <= p[_TOL]
    return near and tx == geo[1] and ty == geo[2]


@_jit
def _follow(previous: float, target: float, time_constant_s: float, dt_s: float) -> float:
    """`localmotion_plugins.stanley.follow`: the first-order lag, angles wrapped."""
    if time_constant_s <= 0.0 or dt_s <= 0.0 or math.isnan(previous):
        return target
    return _wrap(previous + dt_s / (time_constant_s + dt_s) * _wrap(target - previous))


@_jit
def _stanley(seg, s_vertex, vertex, geo, p, state, c, s, proj, dt_s, memory):
    """`Stanley.steer`: (curvature, reference point x, y, NaN). `memory` (`fresh_memory`): the
    heading error and steering carried over, whether the front axle's tracker has acquired,
    its projection; the law's notes."""
    wheelbase, at_front = p[_LAW_WHEELBASE], p[_AT_FRONT] > 0.0
    front = memory[3:10]
    if at_front:
        fx, fy = state[0] + c * wheelbase - s * 0.0, state[1] + s * wheelbase + c * 0.0
        if memory[2] == 0.0:
            _acquire(seg, s_vertex, geo, fx, fy, front)
            memory[2] = 1.0
        else:
            _project_near(seg, s_vertex, fx, fy, int(front[3]), geo[_WINDOW], front)
    else:
        front = proj
    speed = abs(state[3])
    i = _segment_at(seg, s_vertex, front[2], int(front[3]))  # one lookup for both
    kappa_path = _curvature_on(seg, s_vertex, vertex, i, front[2])
    heading = _blended_heading_on(seg, s_vertex, vertex, i, front[2])
    heading_error = _follow(memory[0], _wrap(heading - state[2]), p[_HEADING_TAU], dt_s)
    steer = heading_error - math.atan2(p[_K] * front[5], p[_SOFT] + speed)
    if not at_front:
        steer += math.atan(wheelbase * kappa_path)
    if p[_YAW_GAIN] > 0.0:
        steer += p[_YAW_GAIN] * (speed * kappa_path - state[6])
    previous = state[5] if p[_BICYCLE] > 0.0 else memory[1]
    steer = _clip(_follow(previous, steer, p[_STEER_TAU], dt_s), p[_STEER_LIMIT])
    memory[0], memory[1] = heading_error, steer
    memory[_NOTES + 1], memory[_NOTES + 2], memory[_NOTES + 3] = heading_error, front[5], steer
    return math.tan(steer) / wheelbase, front[0], front[1], math.nan


@_inline
def _recovery(x, y, c, s, tx: float, ty: float, max_curvature, away: bool) -> tuple[float, bool]:
    """`localmotion.control.pursuit.recovery_curvature`: (curvature, turning away)."""
    dx, dy = tx - x, ty - y
    x_r, y_r = c * dx + s * dy, -s * dx + c * dy
    needed = 2.0 * abs(y_r) / _max(x_r * x_r + y_r * y_r, 1e-18)
    share = RECOVERY_MARGIN if away else 1.0 / RECOVERY_MARGIN
    if needed > share * max_curvature:
        return (-max_curvature if y_r > 0.0 else max_curvature), True
    return _pursuit_curvature(x, y, c, s, tx, ty, max_curvature), False


@_inline
def _rotate(geo, p, state, c, s, tx: float, ty: float, kappa: float) -> tuple[float, bool]:
    """`RegulatedPurePursuit.steer`'s turn on the spot: (curvature, rotating)."""
    dx, dy = tx - state[0], ty - state[1]
    bearing = math.atan2(-s * dx + c * dy, c * dx + s * dy)
    if abs(bearing) <= p[_ROTATE_ANGLE] or _holds_steering(geo, p, state, tx, ty):
        return kappa, False
    crawl = _min(p[_ROTATE_YAW_RATE] / _max(abs(state[3]), p[_ROTATE_SPEED]), p[_SPEC_KAPPA])
    return math.copysign(crawl, bearing), True


@_inline
def _scaled(speed: float, factor: float, min_speed: float) -> float:
    """`localmotion.control.regulation._scaled`."""
    return _min(speed, _max(speed * factor, min_speed))


@_jit
def _regulate(seg, s_vertex, geo, p, state, c, s, proj, kappa, rotating, speed, dt_s, memory):
    """`RegulatedPurePursuit.regulate_speed`: the curvature and approach constraints, the
    crawl while rotating, the rate limits (`kappa`: the law's curvature); its notes."""
    curvature_speed = p[_TARGET_SPEED]
    if p[_REGULATION] > 0.0:
        if not (math.isnan(p[_KAPPA_LOOKAHEAD]) or rotating):
            tx, ty = _point_ahead(seg, s_vertex, geo, proj[2] + p[_KAPPA_LOOKAHEAD], int(proj[3]))
            kappa = _pursuit_curvature(state[0], state[1], c, s, tx, ty, p[_SPEC_KAPPA])
        radius = 1.0 / _max(abs(kappa), 1e-9)
        factor = _min(radius / p[_MIN_RADIUS], 1.0)
        curvature_speed = _scaled(curvature_speed, factor, p[_MIN_REGULATED])
    approach_speed = curvature_speed
    if geo[0] - proj[2] < p[_APPROACH] and p[_APPROACH] > 0.0:
        goal_m = _hypot(geo[1] - state[0], geo[2] - state[1])
        approach_speed = _scaled(curvature_speed, goal_m / p[_APPROACH], p[_MIN_APPROACH])
    memory[_NOTES + 2], memory[_NOTES + 3] = curvature_speed, approach_speed
    limited = _min(speed, p[_ROTATE_SPEED]) if rotating else _min(speed, approach_speed)
    current = abs(state[3])
    limited = _max(limited, current - p[_REG_DECEL] * dt_s)
    return _max(_min(limited, current + p[_REG_ACCEL] * dt_s), 0.0)


@_inline
def _command(seg, s_vertex, vertex, geo, p, state, c, s, proj, dt_s, memory, log, tick):
    """`PathFollower.compute` for one tick with the law's `steer`: the command and the aim
    into the log's column `tick` (rows 7, 8, 14–16), the notes into `memory`'s; whether the
    vehicle arrived."""
    x, y, v = state[0], state[1], state[3]
    length, end_x, end_y = geo[0], geo[1], geo[2]
    tol = p[_TOL]
    dx, dy = end_x - x, end_y - y
    at_end = _hypot(dx, dy) <= tol and length - proj[2] <= tol
    stop_m = length - proj[2] - proj[6]
    if memory[_RECOVERING] == 0.0 and not at_end and (proj[6] > 0.0 or stop_m <= 0.0):
        memory[_RECOVERING] = 1.0
    from_beyond = memory[_RECOVERING] > 0.0 and not at_end
    if from_beyond:
        stop_m = _hypot(dx, dy)
    elif proj[6] > 0.0:
        stop_m = 0.0
    if from_beyond:  # the recovery to the end point; the law is not asked
        turn, away = _recovery(x, y, c, s, end_x, end_y, p[_SPEC_KAPPA], memory[_AWAY] > 0.0)
        memory[_AWAY] = 1.0 if away else 0.0
        tx, ty, lookahead = end_x, end_y, math.nan
    elif p[_LAW] == STANLEY:
        turn, tx, ty, lookahead = _stanley(
            seg, s_vertex, vertex, geo, p, state, c, s, proj, dt_s, memory
        )
    else:
        turn, tx, ty, lookahead = _pursue(seg, s_vertex, vertex, geo, p, state, c, s, proj, memory)
    memory[_NOTES] = 0.0 if from_beyond else 1.0
    rotating = False
    if p[_LAW] == REGULATED and not from_beyond:
        if p[_ROTATES] > 0.0:
            turn, rotating = _rotate(geo, p, state, c, s, tx, ty, turn)
        memory[_NOTES + 1] = 1.0 if rotating else 0.0
    speed = _min(p[_TARGET_SPEED], math.sqrt(2.0 * p[_GOAL_DECEL] * _max(stop_m, 0.0)))
    if p[_LAW] == REGULATED:
        speed = _regulate(
            seg, s_vertex, geo, p, state, c, s, proj, turn, rotating, speed, dt_s, memory
        )
    if dt_s > 0.0 and v > 0.0:
        speed = _max(speed, abs(v) - p[_MAX_DECEL] * dt_s)
    arrived = at_end and abs(v) <= _min(p[_STOP_SPEED], p[_MAX_DECEL] * dt_s)
    if arrived:  # arrival is a standstill
        speed = 0.0
    log[7, tick], log[8, tick] = speed, _clip(turn, p[_SPEC_KAPPA])
    log[14, tick], log[15, tick], log[16, tick] = tx, ty, lookahead
    return arrived


@_jit
def reset_memory(memory: np.ndarray) -> None:
    """Set `memory` to what a controller carries from tick to tick, as after `reset`: Stanley's
    terms (items 0-9, see `_stanley`), the time of its last tick (10; NaN: none yet, the next
    tick acquires the path), the last tick's notes (11-14), the pursuit's held curvature (15),
    the follower's recovery (16, 17)."""
    for k in range(MEMORY_SIZE):
        memory[k] = math.nan
    memory[2] = memory[_HELD] = memory[_RECOVERING] = memory[_AWAY] = 0.0


def fresh_memory() -> np.ndarray:
    """A controller's memory as after `reset` (`reset_memory`)."""
    memory = np.empty(MEMORY_SIZE)
    reset_memory(memory)
    return memory


@_inline
def _control(seg, s_vertex, vertex, geo, p, state, proj, memory, log, tick):
    """`PathFollower.compute` at `state`: the progress into `proj` (the path acquired on the
    first tick after a reset, else searched near the last), the command and the aim into the
    log's column `tick`; (arrived, cos yaw, sin yaw)."""
    last_time = memory[_LAST_TIME]
    if math.isnan(last_time):
        _acquire(seg, s_vertex, geo, state[0], state[1], proj)
    else:
        _project_near(seg, s_vertex, state[0], state[1], int(proj[3]), geo[_WINDOW], proj)
    dt_s = 0.0 if math.isnan(last_time) else _max(state[4] - last_time, 0.0)
    memory[_LAST_TIME] = state[4]
    c, s = math.cos(state[2]), math.sin(state[2])
    arrived = _command(seg, s_vertex, vertex, geo, p, state, c, s, proj, dt_s, memory, log, tick)
    return arrived, c, s


@_jit
def tick(seg, s_vertex, vertex, geo, p, proj, memory, state, out, x, y, yaw, v, t, steer, w):
    """One controller tick at the state (x, y, yaw, v, t, steer, w), for
    `localmotion.run.tick`: (arrived, speed, curvature, aim x, aim y, lookahead, then the
    progress's x, y, s and lateral offset, then whether the law steered and its three notes).
    `proj` and `memory` carry over between ticks (`fresh_memory` after a reset); `state` (as
    `START`) and `out` (a column of at least 17 rows) are scratch."""
    state[0], state[1], state[2], state[3], state[4] = x, y, yaw, v, t
    state[5], state[6] = steer, w
    arrived, _, _ = _control(seg, s_vertex, vertex, geo, p, state, proj, memory, out, 0)
    return (
        arrived,
        out[7, 0],
        out[8, 0],
        out[14, 0],
        out[15, 0],
        out[16, 0],
        proj[0],
        proj[1],
        proj[2],
        proj[5],
        memory[_NOTES] > 0.0,
        memory[_NOTES + 1],
        memory[_NOTES + 2],
        memory[_NOTES + 3],
    )


@_inline
def _step(p, state, c, s, speed_cmd: float, kappa_cmd: float) -> None:
    """The unicycle or bicycle model's `step`, in place (c, s: of the yaw)."""
    dt, v = p[_DT], state[3]
    target = _max(-p[_MAX_REVERSE], _min(p[_MAX_SPEED], speed_cmd))
    delta = target - v
    limit = (p[_MAX_ACCEL] if delta * (v if v != 0.0 else delta) > 0 else p[_MAX_DECEL]) * dt
    speed = _towards(v, target, limit)
    if speed * v < 0.0:
        speed = 0.0
    kappa = _clip(kappa_cmd, p[_MAX_KAPPA])
    if p[_BICYCLE] > 0.0:
        steer = _clip(math.atan(p[_WHEELBASE] * kappa), p[_MAX_STEER])
        steer = _towards(state[5], steer, p[_MAX_STEER_RATE] * dt)
        yaw_rate = speed * _clip(math.tan(steer) / p[_WHEELBASE], p[_SPEC_KAPPA])
    else:
        steer = 0.0
        yaw_rate = _clip(speed * kappa, p[_MAX_YAW_RATE])
    yaw = state[2]
    state[0] = state[0] + speed * c * dt
    state[1] = state[1] + speed * s * dt
    state[2] = _wrap(yaw + yaw_rate * dt)
    state[3] = speed
    state[4] = state[4] + dt
    state[5] = steer
    state[6] = yaw_rate


@_inline
def _end_offset(geo, x: float, y: float, c: float, s: float) -> tuple[float, float, float]:
    """`run.episode._end_offset`: (along, across, closing); c, s of the yaw."""
    dx, dy = x - geo[1], y - geo[2]
    ux, uy = geo[5], geo[6]
    distance = _hypot(dx, dy)
    closing = 0.0 if distance == 0.0 else -(c * dx + s * dy) / distance
    return dx * ux + dy * uy, dy * ux - dx * uy, closing


@_inline
def _ending(geo, p, state, c, s, last, speed_cmd, arrived, near, receding, beyond_s, codes):
    """`EpisodeEnd.status` on a path without cusps and without traffic, before its timers:
    (status code, -1 going on; receding or idle beyond the end; when the end line was reached).

    `last` is the previous tick's (x, y, cos yaw, sin yaw), NaN on the first tick; `codes`
    the codes of goal and missed goal."""
    goal, missed, tol = codes[0], codes[1], p[_END_TOL]
    if not near:
        return (missed if arrived else -1), receding, beyond_s
    along, across, closing = _end_offset(geo, state[0], state[1], c, s)
    inside = abs(along) <= tol and abs(across) <= tol
    stopped = abs(state[3]) <= STOPPED_MPS
    if inside and stopped:
        return goal, receding, beyond_s
    if arrived and not inside:
        return missed, receding, beyond_s
    if p[_GOAL_PASS] > 0.0:  # `EpisodeEnd._passed`
        if not math.isnan(last[0]):
            last_along, last_across, _ = _end_offset(geo, last[0], last[1], last[2], last[3])
            if (last_along < 0.0) != (along < 0.0):
                w = -last_along / (along - last_along)
                if abs(last_across + w * (across - last_across)) <= tol:
                    return goal, receding, beyond_s
        closing = _max(closing * state[3], closing * speed_cmd)
        now = along >= 0.0 and not inside and closing <= CLOSING_MPS
        return (missed if now and receding else -1), now, beyond_s
    if along >= 0.0 and math.isnan(beyond_s):
        beyond_s = state[4]
    now = along >= 0.0 and not inside and stopped and abs(speed_cmd) <= CLOSING_MPS
    return (missed if now and receding else -1), now, beyond_s


@_inline
def _timed_out(p, time_s: float, progress: float, beyond_s: float, anchor, codes) -> int:
    """`EpisodeEnd._timed_out` without traffic: missed goal once the recovery time is over,
    stuck once `stuck_after_s` pass without progress (`anchor`: progress, time); else -1."""
    if not math.isnan(beyond_s) and time_s - beyond_s >= p[_RECOVERY]:
        return codes[1]
    if not progress < anchor[0] + _PROGRESS_M:
        anchor[0], anchor[1] = progress, time_s
    elif time_s - anchor[1] >= p[_STUCK_AFTER]:
        return codes[3]
    return -1


@_jit
def run_episode(seg, s_vertex, vertex, geo, p, start, codes, log, work) -> tuple[int, int]:
    """Step one episode to its end: (ticks logged into `log`, status code).

    The arrays are those of the module's docstring; `codes`: the status codes of goal,
    missed goal, time limit and stuck; `log`: the log's columns × capacity, a column per tick (its
    first LOGGED rows written); `work`: WORK_SIZE items of scratch. The status is DROPPED or
    FULL when the scalar loop must run the episode."""
    state, proj = work[:_PROJ_AT], work[_PROJ_AT:_LAST_AT]
    last, memory = work[_LAST_AT:_MEMORY_AT], work[_MEMORY_AT:_ANCHOR_AT]
    anchor = work[_ANCHOR_AT:]
    for k in range(_PROJ_AT):
        state[k] = start[k]
    for k in range(_MEMORY_AT - _LAST_AT):
        last[k] = math.nan
    reset_memory(memory)
    receding, beyond_s = False, math.nan
    anchor[0], anchor[1] = -math.inf, 0.0
    length, tol = geo[0], p[_END_TOL]
    for tick in range(log.shape[1]):
        arrived, c, s = _control(seg, s_vertex, vertex, geo, p, state, proj, memory, log, tick)
        log[0, tick], log[1, tick], log[2, tick] = state[4], state[0], state[1]
        log[3, tick], log[4, tick], log[5, tick] = state[2], state[3], state[5]
        log[6, tick], log[9, tick] = state[6], proj[2]
        log[10, tick] = math.copysign(proj[4], proj[5])
        heading = seg[int(proj[3]), 6]  # the direction of the closest point's segment
        log[11, tick] = _wrap(state[2] - heading)
        log[12, tick], log[13, tick] = proj[0], proj[1]
        near = proj[2] >= length - tol
        code, receding, beyond_s = _ending(
            geo, p, state, c, s, last, log[7, tick], arrived, near, receding, beyond_s, codes
        )
        if code < 0:
            code = _timed_out(p, state[4], proj[2], beyond_s, anchor, codes)
        if code >= 0:
            return tick + 1, code
        if not (math.isfinite(log[7, tick]) and math.isfinite(log[8, tick])):
            return tick + 1, DROPPED
        if state[4] >= p[_TIME_LIMIT] - 1e-9:
            return tick + 1, codes[2]
        last[0], last[1], last[2], last[3] = state[0], state[1], c, s
        _step(p, state, c, s, log[7, tick], log[8, tick])
    return log.shape[1], FULL
