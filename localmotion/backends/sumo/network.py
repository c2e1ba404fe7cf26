"""The ego's reference path from its route: lanes and the junction lanes between them.

Lane choice: a dynamic programme over the route's edges picks, for every edge, the lane the ego
enters on and the lane it leaves on, so that every junction is crossed on a real connection and
the number of lane changes is smallest (ties go to the rightmost lane). A lane change on an edge
becomes a smooth blend between the two lanes' centrelines over the middle of the edge.

Coordinates are SUMO's network coordinates (netconvert has already applied the net offset to
every shape), the same frame TraCI reports positions in, so no offset is added or removed here.

For an ego (`Turning`), the chained polyline's corners become arcs no tighter than the ego's
front bumper turns where the lanes leave room (`smoothing`): the line SUMO's reference point,
the front bumper, is to follow (`FrontLine`); the reference path is the rear axle's trace when
the front is pulled along it. A route with a turn tighter than `MIN_RADIUS_SHARE` of the rear
axle's radius even then is refused, naming its junction.

Where the path bends on a lane (a kink of its polyline), the ego is held to the speed at which
the bend's average lateral acceleration is `TURN_LATERAL_ACCEL_MPS2` (v = √(a·R), the rule
netconvert applies to a junction's turns, `--junctions.limit-turn-speed`, whose internal lanes
carry it already), from where the front enters the bend until the rear axle leaves it
(`CurveLimit`).
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import itertools
import math
import xml.sax
from bisect import bisect_right
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path as FilePath
from typing import Any, NamedTuple

import numpy as np

from localmotion.backends.sumo.errors import SumoInputError, import_sumo, some
from localmotion.backends.sumo.smoothing import (
    RADIUS_MARGIN,
    Smoothed,
    Trace,
    Turning,
    pulled_trace,
    smooth_corners,
)
from localmotion.geometry import Path
from localmotion.geometry.polyline import arclengths, cut_at, points_at
from localmotion.interfaces import SpeedLimit

MIN_POINT_SPACING_M = 0.1  # points closer than this where shapes join are dropped [m]
LANE_CHANGE_SAMPLE_M = 2.0  # spacing of the blended centreline of a lane change [m]
LANE_CHANGE_SPAN = (0.2, 0.8)  # fraction of the edge over which a lane change happens
VEHICLE_CLASS = "passenger"
# A turn still tighter than this share of the ego's radius with the path moved as far as its
# lanes allow is refused: the ego, turning on its own radius, would leave the lane there.
MIN_RADIUS_SHARE = 0.8
JUNCTION_NEAR_M = 10.0  # a refused turn this close to a junction's passage is named after it [m]
FRONT_WINDOW_M = 20.0  # the front's offset from its line is looked for this near it [m]
TURN_LATERAL_ACCEL_MPS2 = 5.5  # a bend is driven at v = √(a·R): netconvert's turn rule [m/s²]
BEND_WINDOW_M = 4.0  # a bend's radius is its turn averaged over this length, about a car's [m]
# A bend's change of curvature may ask this share of the ego's steering rate at its speed; the
# rest is the law's, to correct its errors. Without the bound, CommonRoad's BMW (0.4 rad/s)
# left Luxembourg's lanes on 3 of 4 routes with adaptive pure pursuit; with 0.75, on none, the
# routes taking 3-33 % longer (0.5: none, 11-69 % longer); docs/backends/sumo.md.
STEERING_RATE_SHARE = 0.75


@dataclass(frozen=True, slots=True)
class Crossing:
    """One junction passage of the route: its internal lanes and how the connection is ruled."""

    start_s_m: float  # arclength where the path enters the junction [m]
    wait_s_m: float  # where a car giving way waits: the entry, or an internal junction [m]
    end_s_m: float  # arclength where it leaves it [m]
    from_lane: str  # the lane the connection leaves
    to_lane: str  # the lane it leads to
    lanes: tuple[str, ...]  # the connection's internal (via) lanes, in driving order
    state: str  # the connection's link state in the network (SUMO's letter, e.g. 'M', 'm')
    tls_id: str  # the traffic light controlling it, '' if none
    tls_index: int  # the connection's index in that light's state string, -1 if none
    junction: str  # the junction's ID


@dataclass(frozen=True, eq=False)
class FrontLine:
    """The line the ego's front bumper (SUMO's reference point) is to follow: its lanes'
    rounded line, and where on it the front is at each place of the rear axle's path."""

    path: Path
    rear_s_m: np.ndarray  # places on the reference path, increasing [m]
    front_s_m: np.ndarray  # where on `path` the front is then [m]

    def offset_m(self, x_m: float, y_m: float, rear_s_m: float) -> float:
        """The front at (`x_m`, `y_m`), the rear axle at `rear_s_m` on the reference path:
        its offset from the line [m, + left]."""
        s_m = float(np.interp(rear_s_m, self.rear_s_m, self.front_s_m))
        return self.path.project_near(x_m, y_m, self.path.segment_at(s_m), FRONT_WINDOW_M).lateral_m


class CurveLimit(NamedTuple):
    """A bend of the reference path and the speed it is driven at."""

    start_s_m: float  # where the front enters it [m]
    end_s_m: float  # where the front is when the rear axle leaves it [m]
    speed_mps: float  # √(TURN_LATERAL_ACCEL_MPS2 × its tightest radius) [m/s]


@dataclass(frozen=True)
class Reference:
    """The reference path and what the driver needs to know along it."""

    path: Path
    limit_s_m: tuple[float, ...]  # arclength where each speed-limit piece starts [m]
    limit_mps: tuple[float, ...]  # the lane speed limit of each piece [m/s]
    lanes: tuple[str, ...]  # lane IDs in driving order, junction lanes included; lane k
    #   starts at limit_s_m[k]
    first_lane_index: int  # lane index the ego departs on
    crossings: tuple[Crossing, ...] = ()  # the junctions along the route, in driving order
    front: FrontLine | None = None  # built for an ego: the line its front bumper follows
    lane_changes_m: tuple[tuple[float, float], ...] = ()  # (start, end) of each lane change [m]
    curves: tuple[CurveLimit, ...] = ()  # built for an ego: its bends' speeds, in driving order

    def changes_lanes_at(self, s_m: float) -> bool:
        """Whether the path is changing lanes at arclength `s_m`."""
        return any(start_m <= s_m <= end_m for start_m, end_m in self.lane_changes_m)

    def lane_at(self, s_m: float) -> str:
        """The lane (or internal lane) the path is on at arclength `s_m`; on an edge where
        the path changes lanes, the lane it changes to."""
        return self.lanes[max(0, bisect_right(self.limit_s_m, s_m) - 1)]

    def change_start_m(self, s_m: float) -> float:
        """Where a lane change on the edge holding `s_m` begins (`LANE_CHANGE_SPAN`) [m]."""
        k = max(0, bisect_right(self.limit_s_m, s_m) - 1)
        start_m = self.limit_s_m[k]
        end_m = self.limit_s_m[k + 1] if k + 1 < len(self.limit_s_m) else self.path.length_m
        return start_m + LANE_CHANGE_SPAN[0] * (end_m - start_m)

    def limits_ahead(
        self, s_m: float, horizon_m: float, factor: float = 1.0
    ) -> tuple[SpeedLimit, ...]:
        """The speed limits from the front at `s_m` to `horizon_m` ahead, the one in force first:
        the lanes' (× `factor`), then the bends' (`curves`)."""
        starts = self.limit_s_m
        k = max(0, bisect_right(starts, s_m) - 1)
        limits = [SpeedLimit(0.0, factor * self.limit_mps[k])]
        for j in range(k + 1, len(starts)):
            ahead_m = starts[j] - s_m
            if ahead_m > horizon_m:
                break
            limits.append(SpeedLimit(ahead_m, factor * self.limit_mps[j]))
        for curve in self.curves[bisect_right(self._curve_ends_m, s_m) :]:
            if curve.start_s_m - s_m > horizon_m:
                break
            limits.append(SpeedLimit(max(curve.start_s_m - s_m, 0.0), curve.speed_mps))
        return tuple(limits)

    @functools.cached_property
    def _curve_ends_m(self) -> tuple[float, ...]:
        return tuple(curve.end_s_m for curve in self.curves)


def load_net(net_file: FilePath, field: str = "net_file") -> Any:
    """Read a network with its internal lanes (sumolib), or raise a `SumoInputError`.

    The last networks read are kept (a city's takes seconds to read) while their file is
    unchanged; callers only read them.
    """
    allowed = "give a SUMO network (.net.xml) written by netconvert or netgenerate"
    if not net_file.is_file():
        raise missing_file(field, net_file, allowed)
    stat = net_file.stat()
    return _read_net(net_file.resolve(), stat.st_mtime_ns, stat.st_size, field)


def missing_file(field: str, path: FilePath, allowed: str) -> SumoInputError:
    """The error for an input file that does not exist; in a scenario folder next to a
    `build.py` (the bundled city's, built on the user's machine), how to build it."""
    build = path.parent.parent / "build.py"
    if build.is_file():
        with contextlib.suppress(ValueError):  # a path outside the working folder stays whole
            build = build.relative_to(FilePath.cwd())
        allowed = f"build the scenario first: python {build} {path.parent.name}"
    return SumoInputError(field, str(path), "does not exist", allowed)


@functools.lru_cache(maxsize=2)
def _read_net(net_file: FilePath, mtime_ns: int, size: int, field: str) -> Any:
    """The network in `net_file` as it was at (`mtime_ns`, `size`)."""
    allowed = "give a SUMO network (.net.xml) written by netconvert or netgenerate"
    sumolib = import_sumo("sumolib")
    try:
        net = sumolib.net.readNet(str(net_file), withInternal=True)
    except (xml.sax.SAXException, ValueError, KeyError, IndexError, AttributeError) as exc:
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise SumoInputError(
            field, str(net_file), f"is not a readable network ({reason})", allowed
        ) from None
    if not any(not e.isSpecial() for e in net.getEdges()):
        raise SumoInputError(field, str(net_file), "has no edges", allowed)
    return net


def check_route(net: Any, edges: Sequence[str], field: str = "route_edges") -> None:
    """Every edge exists, is drivable by a car, and leads to the next one."""
    for edge_id in edges:
        if not net.hasEdge(edge_id) or net.getEdge(edge_id).isSpecial():
            names = [e.getID() for e in net.getEdges() if not e.isSpecial()]
            raise SumoInputError(
                field,
                edge_id,
                "is not an edge of the network",
                f"edges there include: {some(names)}.",
                names,
            )
        if not net.getEdge(edge_id).allows(VEHICLE_CLASS):
            raise SumoInputError(
                field, edge_id, "does not allow cars", "choose edges that allow vClass 'passenger'"
            )
    for a, b in itertools.pairwise(edges):
        following = [e.getID() for e in net.getEdge(a).getOutgoing()]
        if b not in following:
            raise SumoInputError(
                field,
                f"{a} -> {b}",
                "is not connected (no lane of the first edge leads to the second)",
                f"from {a!r} one can drive onto: {some(following)}",
            )


class _PathBuilder:
    """Chains lane shapes into one polyline, keeping where each lane and limit starts."""

    def __init__(self) -> None:
        self.points: list[tuple[float, float]] = []
        self.limit_s: list[float] = []
        self.limits: list[float] = []
        self.lanes: list[str] = []
        self.widths_m: list[float] = []  # the width of the lane each point lies on [m]
        self.crossings: list[Crossing] = []
        self.front: FrontLine | None = None
        self.lane_changes: list[tuple[float, float]] = []  # (start, end) [m]
        self.s_m = 0.0

    def extend(
        self,
        shape: Sequence[tuple[float, float]],
        speed_mps: float,
        lane_id: str,
        width_m: float,
    ) -> None:
        """Append a lane's shape, dropping points closer than MIN_POINT_SPACING_M."""
        points = self.points
        self.limit_s.append(self.s_m)
        self.limits.append(speed_mps)
        self.lanes.append(lane_id)
        for x, y in shape:
            if points:
                step = math.hypot(x - points[-1][0], y - points[-1][1])
                if step < MIN_POINT_SPACING_M:
                    continue
                self.s_m += step
            points.append((float(x), float(y)))
            self.widths_m.append(width_m)

    def change_lanes(self, start_m: float) -> None:
        """Mark the shape appended from `start_m` on as a lane change (`LANE_CHANGE_SPAN`)."""
        length_m = self.s_m - start_m
        first, last = LANE_CHANGE_SPAN
        self.lane_changes.append((start_m + first * length_m, start_m + last * length_m))

    def cross(self, conn: Any, vias: Sequence[Any]) -> None:
        """Append a junction passage through every internal lane of connection `conn`."""
        start_m = self.s_m
        wait_m = start_m
        for k, via in enumerate(vias):
            self.extend(via.getShape(), via.getSpeed(), via.getID(), via.getWidth())
            if k == 0 and len(vias) > 1:  # split at an internal junction: wait at its end
                wait_m = self.s_m
        tls_id = conn.getTLSID() or ""
        self.crossings.append(
            Crossing(
                start_m,
                wait_m,
                self.s_m,
                conn.getFromLane().getID(),
                conn.getToLane().getID(),
                tuple(via.getID() for via in vias),
                conn.getState() or "",
                tls_id,
                conn.getTLLinkIndex() if tls_id else -1,
                conn.getFrom().getToNode().getID(),
            )
        )

    def smooth(self, ego: Turning, edges: Sequence[str], field: str) -> None:
        """Round the path's corners for the `ego`'s front bumper and make the path its rear
        axle's trace behind it, moving what lies along it with it; a `SumoInputError` for a
        turn it cannot make."""
        room_m = np.maximum(0.5 * (np.asarray(self.widths_m) - ego.width_m), 0.0)
        done = smooth_corners(np.asarray(self.points), room_m, ego.front_min_radius_m)
        self._refuse_tight(done, ego, edges, field)
        trace = pulled_trace(done.points, ego.lead_m, RADIUS_MARGIN * ego.min_radius_m)

        def place(s_m: float) -> float:  # the rear axle at a place of the lanes' line
            return trace.rear_s(done.s_on_smoothed(s_m) + ego.lead_m)

        self.points = [tuple(p) for p in trace.points.tolist()]
        self.limit_s = [place(s) for s in self.limit_s]
        self.crossings = [
            dataclasses.replace(
                c,
                start_s_m=place(c.start_s_m),
                wait_s_m=place(c.wait_s_m),
                end_s_m=place(c.end_s_m),
            )
            for c in self.crossings
        ]
        self.lane_changes = [(place(a), place(b)) for a, b in self.lane_changes]
        self.front = _front_line(done, trace)

    def curves(self, ego: Turning) -> tuple[CurveLimit, ...]:
        """The bends of the path's lanes (`curve_limits`); a junction's turns keep the speed
        of its internal lanes, which netconvert has already limited by the same rule, but not
        the steering rate they ask for, which is the ego's own."""
        points = np.asarray(self.points)
        lane = np.searchsorted(self.limit_s, arclengths(points), side="right") - 1
        plain = ~np.char.startswith(np.asarray(self.lanes)[np.maximum(lane, 0)], ":")
        return curve_limits(points, ego.lead_m, max(self.limits), plain, steering=ego)

    def _refuse_tight(self, done: Smoothed, ego: Turning, edges: Sequence[str], field: str) -> None:
        """A `SumoInputError` if a corner of `done` is tighter than the share of the ego's radius
        a route may hold."""
        worst = min(done.tight, key=lambda t: t[1], default=None)
        if worst is not None and worst[1] < MIN_RADIUS_SHARE * ego.min_radius_m:
            raise SumoInputError(
                field,
                " ".join(edges) if len(edges) <= 4 else f"{edges[0]} ... {edges[-1]}",
                f"turns at {self._place(worst[0])} on a radius of {worst[1]:.2f} m at best "
                f"within its lanes, tighter than the ego can turn ({ego.min_radius_m:.2f} m)",
                "choose a route without that turn, or an ego with a larger ego.max_steer_rad "
                "or a shorter ego.wheelbase_m",
            )

    def _place(self, s_m: float) -> str:
        """The junction whose passage (or its approach or exit) holds `s_m`, else the lane."""
        near = [
            c
            for c in self.crossings
            if c.start_s_m - JUNCTION_NEAR_M <= s_m <= c.end_s_m + JUNCTION_NEAR_M
        ]
        if near:
            nearest = min(near, key=lambda c: max(c.start_s_m - s_m, s_m - c.end_s_m, 0.0))
            return f"junction '{nearest.junction}'"
        return f"lane '{self.lanes[max(0, bisect_right(self.limit_s, s_m) - 1)]}'"


def route_speed_limit_mps(net: Any, edges: Sequence[str], field: str = "route_edges") -> float:
    """The highest speed limit of the car lanes along `edges` [m/s]."""
    check_route(net, edges, field)
    return _top_speed_mps(net.getEdge(edge_id) for edge_id in edges)


def network_speed_limit_mps(net: Any) -> float:
    """The highest speed limit of the network's car lanes [m/s]."""
    return _top_speed_mps(e for e in net.getEdges() if not e.isSpecial())


def _top_speed_mps(edges: Iterable[Any]) -> float:
    return max(
        lane.getSpeed() for edge in edges for lane in edge.getLanes() if lane.allows(VEHICLE_CLASS)
    )


def build_reference(
    net: Any,
    edges: Sequence[str],
    depart_lane: int | str,
    trim_end_m: float,
    field: str = "route_edges",
    ego: Turning | None = None,
) -> Reference:
    """The lane-level reference path along `edges`, cut `trim_end_m` before the route's end;
    for an `ego`, its corners rounded (a `SumoInputError` for a turn it cannot make)."""
    check_route(net, edges, field)
    plan = _plan_lanes(net, edges, depart_lane, field)
    build = _PathBuilder()
    for k, edge_id in enumerate(edges):
        edge = net.getEdge(edge_id)
        enter, leave = plan[k]
        lane_in, lane_out = edge.getLane(enter), edge.getLane(leave)
        if enter == leave:
            shape = lane_in.getShape()
        else:
            shape = _blend(lane_in.getShape(), lane_out.getShape())
        speed_mps = min(lane_in.getSpeed(), lane_out.getSpeed())
        width_m = min(lane_in.getWidth(), lane_out.getWidth())
        start_m = build.s_m
        build.extend(shape, speed_mps, lane_out.getID(), width_m)
        if enter != leave:
            build.change_lanes(start_m)
        if k + 1 < len(edges):
            target = net.getEdge(edges[k + 1]).getLane(plan[k + 1][0])
            conn, vias = _connection(net, lane_out, target)
            if vias:
                build.cross(conn, vias)
    curves: tuple[CurveLimit, ...] = ()
    if ego is not None:
        build.smooth(ego, edges, field)
        curves = build.curves(ego)
    path = _trimmed(np.asarray(build.points), trim_end_m, edges, field)
    return Reference(
        path,
        tuple(build.limit_s),
        tuple(build.limits),
        tuple(build.lanes),
        plan[0][0],
        tuple(build.crossings),
        build.front,
        tuple(build.lane_changes),
        curves,
    )


def curve_limits(
    points: np.ndarray,
    lead_m: float,
    top_mps: float,
    counted: np.ndarray | None = None,
    steering: Turning | None = None,
) -> tuple[CurveLimit, ...]:
    """The bends of the rear axle's path `points` that allow less than `top_mps`, each a run
    of vertices at its slowest: at an average lateral acceleration of
    `TURN_LATERAL_ACCEL_MPS2` on a vertex's radius (`BEND_WINDOW_M` over the path's turn
    within that length centred on it, as netconvert averages a turn over its lane), counting
    the turns of the vertices `counted` (all if None); and, for a `steering` ego, where the
    curvature κ changes along the path faster than `STEERING_RATE_SHARE` of its steering rate
    follows at the speed, v = share·δ̇_max / (L·|dκ/ds|) (δ ≈ L·κ), at every vertex; `lead_m`
    the front's lead [m]."""
    chord, s_m = np.diff(points, axis=0), arclengths(points)
    heading = np.arctan2(chord[:, 1], chord[:, 0])
    turn = (np.diff(heading) + math.pi) % (2.0 * math.pi) - math.pi  # signed [rad]
    counts = np.ones_like(turn, dtype=bool) if counted is None else counted[1:-1]
    speed_mps = _turn_speeds(s_m, np.where(counts, np.abs(turn), 0.0))
    if steering is not None and steering.wheelbase_m > 0.0:
        kappa = _window_turns(s_m, turn) / BEND_WINDOW_M
        rate = STEERING_RATE_SHARE * steering.max_steer_rate_radps / steering.wheelbase_m
        changing = np.maximum(np.abs(np.gradient(kappa, s_m)), 1e-12)
        speed_mps = np.minimum(speed_mps, rate / changing)
    bent = np.flatnonzero(speed_mps < top_mps)
    runs = np.split(bent, np.flatnonzero(np.diff(bent) > 1) + 1) if bent.size else []
    return tuple(
        CurveLimit(float(s_m[run[0]]), float(s_m[run[-1]]) + lead_m, float(speed_mps[run].min()))
        for run in runs
    )


def _window_turns(s_m: np.ndarray, turn: np.ndarray) -> np.ndarray:
    """The path's turn [rad] within `BEND_WINDOW_M` centred on each point, from the turns at
    its inner vertices."""
    turned = np.concatenate([[0.0], np.cumsum(turn), [turn.sum()]])  # by each point [rad]
    half_m = 0.5 * BEND_WINDOW_M
    return np.interp(s_m + half_m, s_m, turned) - np.interp(s_m - half_m, s_m, turned)


def _turn_speeds(s_m: np.ndarray, turn: np.ndarray) -> np.ndarray:
    """Each point's speed [m/s] at `TURN_LATERAL_ACCEL_MPS2` on its window's radius, from the
    (unsigned) turns at the inner vertices."""
    window = _window_turns(s_m, turn)
    return np.sqrt(TURN_LATERAL_ACCEL_MPS2 * BEND_WINDOW_M / np.maximum(window, 1e-12))


def _front_line(done: Smoothed, trace: Trace) -> FrontLine:
    """The front's line `done` with where the front is on it along the rear axle's `trace`."""
    return FrontLine(Path(done.points), trace.rear_s_m, trace.front_s_m)


def _trimmed(full: np.ndarray, trim_end_m: float, edges: Sequence[str], field: str) -> Path:
    """The polyline `full` cut `trim_end_m` before its end."""
    s = arclengths(full)
    end_m = s[-1] - trim_end_m
    if end_m <= 1.0:
        raise SumoInputError(
            field,
            " ".join(edges),
            f"is only {s[-1]:.1f} m long",
            f"a route must be longer than {trim_end_m + 1.0:.1f} m",
        )
    return Path(cut_at(full, end_m, s))


def _usable(edge: Any) -> list[int]:
    return [i for i, lane in enumerate(edge.getLanes()) if lane.allows(VEHICLE_CLASS)]


def _connected_lanes(
    net: Any, edge: Any, lanes: Sequence[int], next_edge: Any
) -> dict[int, list[int]]:
    """Per lane index of `edge` in `lanes`: the lane indices of `next_edge` it connects to
    through the junction lanes SUMO places the ego on (`_mapped_junction_edge`)."""
    mapped = _mapped_junction_edge(net, edge, next_edge)
    return {
        d: sorted(
            c.getToLane().getIndex()
            for c in edge.getLane(d).getOutgoing()
            if c.getTo() == next_edge and (mapped is None or _via_edge_id(net, c) == mapped)
        )
        for d in lanes
    }


def _mapped_junction_edge(net: Any, edge: Any, next_edge: Any) -> str | None:
    """The one internal edge between `edge` and `next_edge` on which `moveToXY(keepRoute=3)`
    finds the ego (SUMO's `MSEdge::getInternalFollowingEdge`: the via of the first lane, in
    index order, whose link to `next_edge` a car may use); None without internal lanes. Where
    netconvert gives the lanes' connections separate internal edges (it did on a network
    re-imported with `--lefthand`), SUMO maps an ego crossing on another one onto none: it is off
    every lane, and unseen by the traffic, until the next edge."""
    for lane in edge.getLanes():
        for conn in lane.getOutgoing():
            if conn.getTo() != next_edge:
                continue
            if not conn.getViaLaneID():
                return None
            if net.getLane(conn.getViaLaneID()).allows(VEHICLE_CLASS):
                return _via_edge_id(net, conn)
    return None


def _via_edge_id(net: Any, conn: Any) -> str:
    return str(net.getLane(conn.getViaLaneID()).getEdge().getID())


_Choices = list[dict[int, tuple[int, int | None]]]  # per edge: entry lane -> (exit, next entry)


def _plan_lanes(
    net: Any, edges: Sequence[str], depart_lane: int | str, field: str
) -> list[tuple[int, int]]:
    """(entry lane, exit lane) per edge with the fewest lane changes."""
    cost, choice = _lane_change_costs(net, [net.getEdge(e) for e in edges])
    lane = _start_lane(cost[0], edges, depart_lane, field)
    plan = []
    for options in choice:
        leave, nxt = options[lane]
        plan.append((lane, leave))
        lane = nxt if nxt is not None else leave
    return plan


def _lane_change_costs(net: Any, objs: Sequence[Any]) -> tuple[list[dict[int, float]], _Choices]:
    """cost[k][a]: fewest lane changes from entering edge k on lane a to the route's end, and
    the choice that achieves it, by dynamic programming from the last edge back."""
    n = len(objs)
    cost: list[dict[int, float]] = [{} for _ in range(n)]
    choice: _Choices = [{} for _ in range(n)]
    for k in range(n - 1, -1, -1):
        lanes = _usable(objs[k])
        onward = _connected_lanes(net, objs[k], lanes, objs[k + 1]) if k + 1 < n else {}
        for a in lanes:
            # (changes to the end, changes here, exit lane, next entry lane): fewest changes,
            # then staying in lane, then the rightmost lanes.
            candidates: list[tuple[float, int, int, int]] = []
            for d in lanes:
                if k == n - 1:
                    candidates.append((abs(a - d), abs(a - d), d, -1))
                    continue
                for b in onward[d]:
                    if b in cost[k + 1]:
                        candidates.append((abs(a - d) + cost[k + 1][b], abs(a - d), d, b))
            if candidates:
                total, _, d, b = min(candidates)
                cost[k][a] = total
                choice[k][a] = (d, None if b < 0 else b)
    return cost, choice


def _start_lane(
    first_cost: dict[int, float], edges: Sequence[str], depart_lane: int | str, field: str
) -> int:
    """The lane to enter the first edge on: the cheapest for "best", else the one asked for
    (a `SumoInputError` if the route cannot be driven from it)."""
    starts = sorted(first_cost, key=lambda a: (first_cost[a], a))
    if not starts:
        raise SumoInputError(
            field,
            " ".join(edges),
            "cannot be driven lane by lane",
            "give a route whose junctions connect the lanes of its edges",
        )
    if depart_lane == "best":
        return starts[0]
    lane = int(depart_lane)
    if lane not in first_cost:
        raise SumoInputError(
            "depart_lane",
            lane,
            f"cannot reach the end of the route on edge {edges[0]!r}",
            f"choose one of: 'best', {', '.join(str(a) for a in sorted(first_cost))}",
        )
    return lane


def _connection(net: Any, lane_from: Any, lane_to: Any) -> tuple[Any, list[Any]]:
    """The connection from the end of `lane_from` to `lane_to` and its internal lanes, all of
    them: netconvert splits a connection at an internal junction (a left turn across oncoming
    traffic) into several, each internal lane leading to the next through its own via."""
    for conn in lane_from.getOutgoing():
        if conn.getToLane() is not lane_to:
            continue
        chain = []
        via_id = conn.getViaLaneID()
        while via_id:
            via = net.getLane(via_id)
            chain.append(via)
            via_id = next(
                (c.getViaLaneID() for c in via.getOutgoing() if c.getToLane() is lane_to), ""
            )
        return conn, chain
    return None, []


def _blend(
    shape_a: Sequence[tuple[float, float]], shape_b: Sequence[tuple[float, float]]
) -> list[tuple[float, float]]:
    """Centreline changing smoothly from lane a to lane b over the middle of the edge."""
    a, b = np.asarray(shape_a, dtype=float), np.asarray(shape_b, dtype=float)
    sa, sb = arclengths(a), arclengths(b)
    num = max(3, math.ceil(max(sa[-1], sb[-1]) / LANE_CHANGE_SAMPLE_M) + 1)
    f = np.linspace(0.0, 1.0, num)
    pa, pb = points_at(a, sa, f * sa[-1]), points_at(b, sb, f * sb[-1])
    lo, hi = LANE_CHANGE_SPAN
    u = np.clip((f - lo) / (hi - lo), 0.0, 1.0)
    w = (u * u * (3.0 - 2.0 * u))[:, None]  # smoothstep
    return [tuple(p) for p in ((1.0 - w) * pa + w * pb)]
