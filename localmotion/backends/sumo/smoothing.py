"""Drivable reference paths: the corners of a lane polyline replaced by circular arcs.

SUMO's lane shapes are polylines: a curve is a chain of straight pieces meeting at kinks (the
bundled ring turns by 3° every 5.5 m), and a junction's internal lanes can turn by 90° or more
at one vertex. A tracking controller sees each kink as a step of curvature. Here every corner
becomes an arc tangent to the two pieces it joins (a fillet), so the heading is continuous and
the curvature piecewise constant:

- each corner gets the widest arc that uses at most half of either piece and moves the path at
  most `FREE_SHIFT_M` off the corner (on a chain drawn along a circle: that circle);
- a corner whose arc is then tighter than `RADIUS_MARGIN` × the ego's minimum radius gets one
  as wide as that, moving the path no farther from the lane's line than the lane leaves room
  for the ego ((lane width - ego width) / 2); where a corner's pieces are too short, it is
  joined with its neighbours into one arc, tangent to the piece before the first and the piece
  after the last;
- an arc tangent to both pieces lies all inside its corner, R (1 - cos(θ/2)) off the pieces at
  its middle for a turn θ, so a single vertex that is widened is swung out instead where that
  is at least as wide: three arcs of one radius R, turning away from the corner by α, round it
  by θ + 2α, and away again by α, with cos α = (3 + cos(θ/2)) / 4, so that the line passes as
  far outside the pieces (2R (1 - cos α)) as inside (R (2 cos α - 1 - cos(θ/2))): half the
  tangent arc's offset either side, the least a fillet of radius R can keep.

Corners left tighter than the ego turns are reported, for the caller to refuse.

SUMO places a car by its front bumper, `lead_m` ahead of the rear axle a controller tracks: a
rear axle on a lane's arc of radius R puts the front √(R² + lead²) − R outside it. So the
rounded line is the front's, and the rear axle's path is the trace the rear axle leaves when the
front is pulled along it (`pulled_trace`, a tractrix: on an arc of radius R the rear runs on
√(R² − lead²)), its turning no tighter than the ego's, so where the front's line bends tighter
than that the front swings out by no more than the ego must. Done once when the path is built,
so a tick costs nothing more.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from localmotion.geometry.polyline import arclengths
from localmotion.geometry.pose import wrap_angle

FREE_SHIFT_M = 0.05  # farthest any corner's arc moves the path off it [m]
RADIUS_MARGIN = 1.1  # a tight corner is widened to this multiple of the ego's radius [1]
MIN_TURN_RAD = 1e-6  # a vertex turning less than this is straight [rad]
MAX_ARC_TURN_RAD = math.radians(170.0)  # corners are joined into one arc up to this turn [rad]
MAX_ARC_SPAN = 40  # most vertices joined into one arc
JOIN_REACH = 3  # corners on either side a tight corner is tried joined with at once
SAGITTA_M = 0.002  # an arc is drawn with chords this close to it [m]
MAX_CHORD_M = 1.0  # and no longer than this [m]
SAME_POINT_M = 1e-6  # points closer than this are one [m]
RADIUS_STEPS = 48  # radii tried when a joined arc's widest fit is searched
ARC_CHECKS = 16  # points of a joined arc checked against the pieces it replaces
TRACE_STEP_M = 0.2  # the rear axle's step while its trace turns [m]
TRACE_STRAIGHT_STEP_M = 2.0  # and its longest, heading straight at a straight piece [m]
TRACE_STRAIGHT_RAD = 1e-5  # a step turning less than this heads straight [rad]
TRACE_TURN_RAD = math.radians(1.0)  # a trace point is kept once its heading turned this much


@dataclass(frozen=True, slots=True)
class Turning:
    """What the smoothing needs of the ego: how tight it turns, how wide it is and where the
    point SUMO places it by (its front bumper) lies."""

    min_radius_m: float  # the rear axle's tightest radius, wheelbase / tan(max steer) [m]
    width_m: float  # [m]
    lead_m: float = 0.0  # rear axle to the front bumper [m]
    wheelbase_m: float = 0.0  # [m]
    max_steer_rate_radps: float = math.inf  # how fast its wheels can turn [rad/s]

    @property
    def front_min_radius_m(self) -> float:
        """The front bumper's tightest radius, √(min_radius² + lead²) [m]."""
        return math.hypot(self.min_radius_m, self.lead_m)


@dataclass(frozen=True, slots=True)
class Corner:
    """An arc replacing the vertices `first`..`last` of the polyline."""

    first: int
    last: int
    apex: tuple[float, float]  # where the pieces before and after meet [m]
    tangent_m: float  # apex to either end of the arc [m]
    radius_m: float  # [m]; inf for a straight vertex
    swing_rad: float = 0.0  # the outward turn at either end of a swung corner [rad]


@dataclass(frozen=True, slots=True)
class Smoothed:
    """A smoothed polyline, how arclengths on the original map onto it, and its tight arcs."""

    points: np.ndarray  # N x 2 [m]
    old_s_m: np.ndarray  # places on the original (the arcs' ends), increasing [m]
    new_s_m: np.ndarray  # the same places on the smoothed polyline [m]
    tight: tuple[tuple[float, float], ...]  # (arclength on the original [m], radius [m]) of
    # each arc tighter than the ego turns

    def s_on_smoothed(self, s_m: float) -> float:
        """Arclength on the smoothed polyline of the place at `s_m` on the original [m]."""
        return float(np.interp(s_m, self.old_s_m, self.new_s_m))


class _Fitter:
    """Fits the arcs of one polyline: its pieces, and how far each vertex may move."""

    def __init__(self, points: np.ndarray, shift_m: np.ndarray, goal_radius_m: float) -> None:
        d = np.diff(points, axis=0)
        length_m = np.hypot(d[:, 0], d[:, 1])
        self.array = points
        self.points: list[tuple[float, float]] = [tuple(p) for p in points.tolist()]
        self.length_m: list[float] = length_m.tolist()
        self.unit: list[tuple[float, float]] = [tuple(u) for u in (d / length_m[:, None]).tolist()]
        self.shift_m: list[float] = shift_m.tolist()
        self.goal_radius_m = goal_radius_m

    def fit(self, first: int, last: int, wider_than_m: float = 0.0) -> Corner | None:
        """The arc for vertices `first`..`last`, None if no arc replaces them (or none wider
        than `wider_than_m` would)."""
        d_in, d_out = self.unit[first - 1], self.unit[last]
        cross = d_in[0] * d_out[1] - d_in[1] * d_out[0]
        turn = math.atan2(cross, d_in[0] * d_out[0] + d_in[1] * d_out[1])
        p_in, p_out = self.points[first], self.points[last]
        if first == last:
            a_in = a_out = 0.0
        else:
            if abs(turn) > MAX_ARC_TURN_RAD or abs(cross) < 1e-9:
                return None
            gx, gy = p_out[0] - p_in[0], p_out[1] - p_in[1]  # apex = p_in + a_in d_in
            a_in = (gx * d_out[1] - gy * d_out[0]) / cross  # = p_out - a_out d_out
            a_out = (d_in[0] * gy - d_in[1] * gx) / cross
            if a_in < 0.0 or a_out < 0.0:
                return None
        apex = (p_in[0] + a_in * d_in[0], p_in[1] + a_in * d_in[1])
        if abs(turn) < MIN_TURN_RAD:
            return Corner(first, last, apex, 0.0, math.inf) if first == last else None
        half_tan = math.tan(0.5 * abs(turn))
        lo_m = max(a_in, a_out) / half_tan
        hi_m = min(a_in + 0.5 * self.length_m[first - 1], a_out + 0.5 * self.length_m[last])
        hi_m /= half_tan
        if lo_m > hi_m or hi_m <= wider_than_m:
            return None
        radius_m = self._radius_m(first, last, apex, turn, lo_m, hi_m)
        swung = self._swung(first, turn, radius_m) if first == last else None
        if swung is not None:
            return swung
        if radius_m is None:
            return None
        return Corner(first, last, apex, radius_m * half_tan, radius_m)

    def _swung(self, k: int, turn: float, plain_m: float | None) -> Corner | None:
        """Vertex `k` as a swung corner (the module's docstring) if its plain arc moves the
        path more than `FREE_SHIFT_M` and the swung one is at least as wide, else None."""
        if plain_m is not None and plain_m >= self.goal_radius_m:
            return None
        half = 0.5 * abs(turn)
        off_per_m = 0.5 * (1.0 - math.cos(half))  # either side's farthest offset / radius
        swing_rad = math.acos(0.25 * (3.0 + math.cos(half)))
        if abs(turn) + 2.0 * swing_rad > MAX_ARC_TURN_RAD:
            return None
        reach_per_m = 2.0 * math.sin(swing_rad) + math.sin(half) + off_per_m * math.tan(half)
        room_m = max(FREE_SHIFT_M, min(self.shift_m[k - 1 : k + 2]))
        half_piece_m = 0.5 * min(self.length_m[k - 1], self.length_m[k])
        radius_m = min(self.goal_radius_m, room_m / off_per_m, half_piece_m / reach_per_m)
        if plain_m is not None and radius_m < plain_m:
            return None
        return Corner(k, k, self.points[k], radius_m * reach_per_m, radius_m, swing_rad)

    def _radius_m(
        self, first: int, last: int, apex: tuple[float, float], turn: float, lo: float, hi: float
    ) -> float | None:
        """The widest radius in [lo, hi] off the vertices by at most FREE_SHIFT_M, if that is
        at least the goal; else the widest up to the goal within the lane's room [m]."""
        if hi >= self.goal_radius_m:
            free = self._widest_m(first, last, apex, turn, lo, hi, FREE_SHIFT_M)
            if free is not None and free >= self.goal_radius_m:
                return free
        room_m = max(FREE_SHIFT_M, min(self.shift_m[first - 1 : last + 2]))
        top_m = max(lo, min(hi, self.goal_radius_m))
        return self._widest_m(first, last, apex, turn, lo, top_m, room_m)

    def _widest_m(
        self,
        first: int,
        last: int,
        apex: tuple[float, float],
        turn: float,
        lo: float,
        hi: float,
        shift_m: float,
    ) -> float | None:
        """The widest radius in [lo, hi] whose arc stays within `shift_m` of the pieces it
        replaces and passes that close to their vertices, None if none does [m]."""
        if first == last:  # the arc's middle is the farthest from the vertex
            widest = shift_m / (1.0 / math.cos(0.5 * abs(turn)) - 1.0)
            return min(hi, widest)
        d_in = np.asarray(self.unit[first - 1])
        side = math.copysign(1.0, turn)
        normal = side * np.array([-d_in[1], d_in[0]])  # towards the turn
        # The arc's centre: apex - R tan(turn/2) d_in + R normal.
        w = normal - math.tan(0.5 * abs(turn)) * d_in
        log_lo, log_hi = math.log(max(lo, 1e-3)), math.log(max(hi, 1e-3))
        radii = np.exp(np.linspace(log_lo, log_hi, RADIUS_STEPS))
        centres = np.asarray(apex) + radii[:, None] * w  # R x 2
        rel = self.array[first : last + 1][None, :, :] - centres[:, None, :]
        to_circle = np.abs(np.hypot(rel[..., 0], rel[..., 1]) - radii[:, None]).max(axis=1)
        phase = math.atan2(-normal[1], -normal[0]) + side * np.linspace(0, abs(turn), ARC_CHECKS)
        ring = np.column_stack([np.cos(phase), np.sin(phase)])  # S x 2
        arc = centres[:, None, :] + radii[:, None, None] * ring[None, :, :]  # R x S x 2
        to_pieces = _distance_to_chain(arc, self.array[first - 1 : last + 2]).max(axis=1)
        fits = np.flatnonzero(np.maximum(to_circle, to_pieces) <= shift_m)
        return float(radii[fits[-1]]) if fits.size else None


def _distance_to_chain(points: np.ndarray, chain: np.ndarray) -> np.ndarray:
    """Distance of each of `points` (... x 2) to the polyline `chain` (M x 2) [m]."""
    a, d = chain[:-1], np.diff(chain, axis=0)
    rel = points[..., None, :] - a  # ... x (M-1) x 2
    t = np.clip((rel * d).sum(-1) / np.maximum((d * d).sum(-1), 1e-12), 0.0, 1.0)
    gap = rel - t[..., None] * d
    return np.hypot(gap[..., 0], gap[..., 1]).min(axis=-1)


def smooth_corners(points: np.ndarray, shift_m: np.ndarray, min_radius_m: float) -> Smoothed:
    """`points` with every corner an arc (see the module's docstring); `shift_m`: how far the
    path may move off each vertex to widen a corner towards the ego's `min_radius_m` [m]."""
    goal_radius_m = RADIUS_MARGIN * min_radius_m
    fitter = _Fitter(points, shift_m, goal_radius_m)
    corners = [fitter.fit(k, k) for k in range(1, len(points) - 1)]
    runs = _joined(fitter, [c for c in corners if c is not None], goal_radius_m)
    return _drawn(points, fitter, runs, min_radius_m)


def _joined(fitter: _Fitter, runs: list[Corner], goal_radius_m: float) -> list[Corner]:
    """`runs` with each corner tighter than the goal joined with up to `JOIN_REACH` corners on
    either side while that widens it."""
    k = 0
    while k < len(runs):
        here = runs[k]
        if here.radius_m >= goal_radius_m:
            k += 1
            continue
        best: tuple[float, int, int, Corner] | None = None
        for a in range(max(0, k - JOIN_REACH), k + 1):
            for b in range(k, min(len(runs), k + JOIN_REACH + 1)):
                if a == b or runs[b].last - runs[a].first >= MAX_ARC_SPAN:
                    continue
                widest_m = max(here.radius_m, best[0] if best else 0.0)
                joined = fitter.fit(runs[a].first, runs[b].last, widest_m)
                if joined and joined.radius_m > widest_m:
                    best = (joined.radius_m, a, b, joined)
        if best is None:
            k += 1
            continue
        _, a, b, joined = best
        runs[a : b + 1] = [joined]
        k = a
    return runs


def _drawn(points: np.ndarray, fitter: _Fitter, runs: list[Corner], min_radius_m: float):
    """The polyline with `runs` drawn as arcs, and the arclength map between the two."""
    s = arclengths(points).tolist()
    out, old_s, new_s, tight = [tuple(points[0])], [0.0], [0.0], []
    for c in runs:
        if c.tangent_m == 0.0:
            out.append(c.apex)
            continue
        (ux, uy), (vx, vy) = fitter.unit[c.first - 1], fitter.unit[c.last]
        ax, ay = c.apex
        start = (ax - c.tangent_m * ux, ay - c.tangent_m * uy)
        end = (ax + c.tangent_m * vx, ay + c.tangent_m * vy)
        first, last = fitter.points[c.first], fitter.points[c.last]
        before = s[c.first] - math.hypot(first[0] - start[0], first[1] - start[1])
        after = s[c.last] + math.hypot(end[0] - last[0], end[1] - last[1])
        reached = new_s[-1] + before - old_s[-1]  # the straight between is kept
        turn = math.atan2(ux * vy - uy * vx, ux * vx + uy * vy)
        arcs, drawn_m = _drawn_arcs(start, math.atan2(uy, ux), turn, c)
        old_s += [before, after]
        new_s += [reached, reached + drawn_m]
        if math.dist(start, out[-1]) > SAME_POINT_M:  # the arc before may end where it starts
            out.append(start)
        out += [*arcs, end]
        if c.radius_m < min_radius_m:
            tight.append((0.5 * (before + after), c.radius_m))
    out.append(tuple(points[-1]))
    old_s.append(s[-1])
    new_s.append(new_s[-1] + s[-1] - old_s[-2])
    return Smoothed(np.asarray(out), np.asarray(old_s), np.asarray(new_s), tuple(tight))


def _drawn_arcs(
    start: tuple[float, float], heading_rad: float, turn: float, corner: Corner
) -> tuple[list[tuple[float, float]], float]:
    """The inner points of `corner`'s arcs from `start`, heading `heading_rad` and turning by
    `turn` in all (a swung corner: out, round, out), and their drawn length [m]."""
    swing = -math.copysign(corner.swing_rad, turn)
    turns = [swing, turn - 2.0 * swing, swing] if corner.swing_rad else [turn]
    points: list[tuple[float, float]] = []
    drawn_m, at = 0.0, start
    for piece in turns:
        heading = (math.cos(heading_rad), math.sin(heading_rad))
        arc = [*_arc(at, heading, piece, corner.radius_m), _arc_end(at, heading, piece, corner)]
        drawn_m += len(arc) * 2.0 * corner.radius_m * math.sin(0.5 * abs(piece) / len(arc))
        points += arc
        at, heading_rad = arc[-1], heading_rad + piece
    return points[:-1], drawn_m


def _arc_end(
    start: tuple[float, float], heading: tuple[float, float], turn: float, corner: Corner
) -> tuple[float, float]:
    """Where the arc of `corner`'s radius leaving `start` along `heading` ends after `turn`."""
    chord_m = 2.0 * corner.radius_m * math.sin(0.5 * abs(turn))
    angle = math.atan2(heading[1], heading[0]) + 0.5 * turn
    return (start[0] + chord_m * math.cos(angle), start[1] + chord_m * math.sin(angle))


def _arc(
    start: tuple[float, float], heading: tuple[float, float], turn: float, radius_m: float
) -> list[tuple[float, float]]:
    """The inner points of the arc of `radius_m` leaving `start` along the unit vector
    `heading` and turning by `turn` (+ left), with chords of at most MAX_CHORD_M within
    SAGITTA_M of it."""
    chord_m = min(MAX_CHORD_M, math.sqrt(8.0 * radius_m * SAGITTA_M))
    count = max(1, math.ceil(abs(turn) * radius_m / chord_m))
    side = math.copysign(1.0, turn)
    nx, ny = -side * heading[1], side * heading[0]  # towards the centre
    cx, cy = start[0] + radius_m * nx, start[1] + radius_m * ny
    base = math.atan2(-ny, -nx)
    return [
        (
            cx + radius_m * math.cos(base + turn * k / count),
            cy + radius_m * math.sin(base + turn * k / count),
        )
        for k in range(1, count)
    ]


@dataclass(frozen=True, slots=True)
class Trace:
    """The rear axle's path while the front is pulled along a line, and which point of the
    line the front was pulled to at each of its points."""

    points: np.ndarray  # N x 2 [m]
    rear_s_m: np.ndarray  # arclength of each point on the trace, increasing [m]
    front_s_m: np.ndarray  # arclength on the line the front was pulled to there [m]

    def rear_s(self, front_s_m: float) -> float:
        """Where the rear axle is on the trace when the front is pulled to `front_s_m` [m]."""
        return float(np.interp(front_s_m, self.front_s_m, self.rear_s_m))


def pulled_trace(line: np.ndarray, lead_m: float, min_radius_m: float) -> Trace:
    """The rear axle's trace (from `line`'s first point) when a point `lead_m` ahead of it on
    its axis is pulled along `line`, extended straight by `lead_m` so the rear reaches the
    line's end: each `TRACE_STEP_M` the rear axle heads at the line's point `lead_m` away,
    turning by at most step / `min_radius_m`. Without a lead, the line itself."""
    if lead_m <= 0.0:
        s_m = arclengths(line)
        return Trace(line, s_m, s_m)
    end = line[-1] + lead_m * _unit(line[-1] - line[-2])
    chain_array = np.vstack([line, end])
    s_line: list[float] = arclengths(chain_array).tolist()
    chain: list[list[float]] = chain_array.tolist()
    d: list[list[float]] = np.diff(chain_array, axis=0).tolist()
    x, y = chain[0]
    yaw = math.atan2(d[0][1], d[0][0])
    max_turn = TRACE_STEP_M / min_radius_m
    seg, t, turn = 0, 0.0, 1.0
    kept, rear, front = [(x, y)], [0.0], [0.0]
    walked_m, turned = 0.0, 0.0
    while True:
        seg, t = _pulled_to(chain, d, seg, t, x, y, lead_m)
        if seg < 0:
            break
        fx, fy = chain[seg][0] + t * d[seg][0], chain[seg][1] + t * d[seg][1]
        straight = abs(turn) < TRACE_STRAIGHT_RAD  # the front's piece is then straight ahead
        turn = min(max_turn, max(-max_turn, wrap_angle(math.atan2(fy - y, fx - x) - yaw)))
        yaw += turn
        turned += abs(turn)
        step_m = TRACE_STEP_M
        if straight and abs(turn) < TRACE_STRAIGHT_RAD:  # on to the piece's end at most
            piece_left_m = (1.0 - t) * (s_line[seg + 1] - s_line[seg])
            step_m = min(TRACE_STRAIGHT_STEP_M, max(TRACE_STEP_M, piece_left_m))
        x, y = x + step_m * math.cos(yaw), y + step_m * math.sin(yaw)
        walked_m += step_m
        if turned >= TRACE_TURN_RAD or walked_m >= MAX_CHORD_M:
            kept.append((x, y))
            rear.append(rear[-1] + math.dist(kept[-2], kept[-1]))
            front.append(s_line[seg] + t * (s_line[seg + 1] - s_line[seg]))
            walked_m, turned = 0.0, 0.0
    if walked_m > 0.0:
        kept.append((x, y))
        rear.append(rear[-1] + math.dist(kept[-2], kept[-1]))
        front.append(s_line[-1])
    return Trace(np.asarray(kept), np.asarray(rear), np.maximum.accumulate(front))


def _pulled_to(
    chain: list[list[float]],
    d: list[list[float]],
    seg: int,
    t: float,
    x: float,
    y: float,
    lead_m: float,
) -> tuple[int, float]:
    """The first point of `chain` from (`seg`, `t`) on at `lead_m` from (x, y), as (segment,
    fraction along it); (-1, 0) past the chain's end."""
    for k in range(seg, len(d)):
        bx, by = chain[k + 1][0] - x, chain[k + 1][1] - y
        if bx * bx + by * by < lead_m * lead_m:
            continue
        ax, ay = chain[k][0] - x, chain[k][1] - y  # |a + t d| = lead: the root leaving it
        dx, dy = d[k]
        qa, qb = dx * dx + dy * dy, ax * dx + ay * dy
        qc = ax * ax + ay * ay - lead_m * lead_m
        root = (-qb + math.sqrt(max(qb * qb - qa * qc, 0.0))) / qa
        return k, max(root, t if k == seg else 0.0)
    return -1, 0.0


def _unit(v: np.ndarray) -> np.ndarray:
    return v / max(float(np.hypot(v[0], v[1])), SAME_POINT_M)
