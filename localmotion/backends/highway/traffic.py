"""What the highway backend reports of the ego's surroundings: the road's vehicles, each seen
along the ego's reference path and predicted along its own lanes.

Every other vehicle is predicted at its present speed along the lanes it will drive (its
target lane, then its route; `lane_chain`) for `prediction_horizon_s`. Where that predicted
path comes within `corridor_half_width_m` of the ego's reference path, the two share a
stretch of road:

- a vehicle **in** the corridor now, heading along the path, is in the ego's queue: the
  nearest one ahead is the `Leader`, the nearest one behind (within `follower_horizon_m`) the
  `Follower` the ego minds when it backs up, gaps measured bumper to bumper along the path;
- one whose front is in the corridor now, across the path, or whose body's corner comes within
  reach of the path (`body_conflict`: a vehicle at an angle, or turning past, reaches into the
  ego's way before its centre line does) stands in the ego's way: a `CROSSING` stop before it;
- one whose predicted path enters the corridor ahead is a `Conflict`: the ego gives way (a
  `YIELD` stop before the stretch) unless one of the two clears it `yield_gap_s` before the
  other arrives (`must_give_way`). So the same law (IDM+) brakes, follows and yields at the
  intersection, the roundabout's entry and a lane change into the ego's lane.

The ego clears the stretches its front is in. Those ahead with too little road between them
for the ego to stand there (its length and the stop-line margin) form one **zone**
(`conflict_zones`): a junction the ego turns through is crossed by several lanes in a row. The
ego waits for any of a zone's foes before the zone's first stretch, so it never stops in one
lane's way while giving way to the next (once past a stretch, it waits before the next one:
backing out is no option). A zone that begins within `JUNCTION_REACH_M` after a junction's
entry — a node where the ego's road branches into several (`junction_entries_m`) — is waited
for at that entry instead: inside the junction, vehicles turning past sweep wider than their
lanes' centre lines. The ego also keeps the junction clear: it waits at the entry while the
leader, driven on at its present speed, would not have left it room beyond the junction's
exit (`junction_exits_m`: its length and s0) by the time it got there, so it never stands
inside the junction behind a queue, in crossing traffic's way.

Distances are from the ego's front, which is half a vehicle length ahead of highway-env's
position (the centre). The lanes' speed limits along the path are reported too.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from pydantic import Field

from localmotion.backends.highway.lanes import LaneIndex, LaneSpan, RoadNetwork, lane_chain
from localmotion.control.traffic import DriverConfig, time_to_cover
from localmotion.geometry import Path, ProgressTracker
from localmotion.geometry.polyline import arclengths, points_at
from localmotion.interfaces import (
    Follower,
    Leader,
    SpeedLimit,
    StopPoint,
    StopReason,
    Surroundings,
)

SAMPLE_M = 1.0  # spacing of the predicted paths and of the ego's path as compared [m]
ALIGNED_COS = math.cos(math.radians(45.0))  # heading within 45° of the path: going along it
MOVING_MPS = 0.5  # a vehicle slower than this is waiting: it reaches nothing [m/s]
MIN_PREDICTION_M = 10.0  # a vehicle's predicted path is at least this long [m]
CONFLICT_LOOKAHEAD_M = 60.0  # crossing traffic is looked for this far ahead, at least [m]
STRETCH_CAP_M = 12.0  # a shared stretch counts this far at most (a merge shares the rest) [m]
# A body's corner within (corridor less its half width) of the path's centre line would come
# within the corridor's margin of the ego's side on a straight path; where the two cross, the
# ego's own corners sweep outside its centre's path in bends (0.2 m for a 5 m body on a 13 m
# arc) and it tracks the line within a few tenths, so the corners of a body across the path
# are kept this much farther off in addition [m].
SWEEP_MARGIN_M = 0.5
JUNCTION_REACH_M = 12.0  # a zone starting this soon after a junction's entry is the junction's [m]
ON_PATH_M = 0.5  # a lane starting this close to the reference path starts on it [m]


class HighwayDriverConfig(DriverConfig):
    """The longitudinal law (IDM+) and what the highway backend reports to it."""

    report_surroundings: bool = Field(
        True,
        description="Read the road's vehicles each step (off: the ego sees nothing, the "
        "behaviour before the traffic layer, which drives into the car ahead).",
    )
    leader_horizon_m: float = Field(
        150.0, gt=0, description="How far ahead along the path vehicles are looked for [m]."
    )
    follower_horizon_m: float = Field(
        30.0,
        gt=0,
        description="How far behind the ego along the path a vehicle behind is looked for [m].",
    )
    speed_limit_factor: float = Field(
        1.0, gt=0, description="Multiplier on the lanes' speed limits (1 obeys them exactly)."
    )
    give_way: bool = Field(
        True,
        description="Give way to vehicles whose predicted path crosses or joins the ego's "
        "(off: only the leader is seen, and the ego drives into crossing traffic).",
    )
    yield_gap_s: float = Field(
        1.5,
        ge=0,
        description="Time by which the ego, or the other vehicle, must have cleared a shared "
        "stretch of road before the other arrives, for the ego not to give way [s].",
    )
    prediction_horizon_s: float = Field(
        8.0, gt=0, description="How far ahead other vehicles are predicted [s]."
    )
    corridor_half_width_m: float = Field(
        2.5,
        gt=0,
        description="Centre lines closer than this share the road (vehicles are 2 m wide, "
        "lanes 4 m) [m].",
    )


@dataclass(frozen=True, slots=True)
class Foe:
    """Another vehicle and where it will drive."""

    points_m: np.ndarray  # its predicted path from its centre (N x 2) [m]
    s_m: np.ndarray  # distance along that path (N) [m]
    heading_rad: float
    speed_mps: float
    length_m: float


@dataclass(frozen=True, slots=True)
class Conflict:
    """A stretch of the ego's path that a foe's predicted path shares."""

    from_m: float  # ego path arclength where the stretch begins [m]
    to_m: float  # … and ends [m]
    foe_in_s: float  # until the foe's front reaches it (inf while it waits) [s]
    foe_out_s: float  # until its back has left it [s]
    now: bool  # the foe's front is in the ego's corridor now


def shared_run(distances_m: np.ndarray, half_width_m: float) -> tuple[int, int] | None:
    """First run [i, j] of consecutive points closer than `half_width_m`, or None."""
    inside = distances_m < half_width_m
    if not inside.any():
        return None
    first = int(np.argmax(inside))
    after = np.flatnonzero(~inside[first:])
    last = first + (int(after[0]) - 1 if after.size else inside.size - first - 1)
    return first, last


def nearest_points(points_m: np.ndarray, ego_points_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For each of `points_m` (N x 2), the index of the nearest of `ego_points_m` and the
    distance to it [m]."""
    gaps = points_m[:, None, :] - ego_points_m[None, :, :]
    squared = np.einsum("ijk,ijk->ij", gaps, gaps)
    nearest = np.argmin(squared, axis=1)
    return nearest, np.sqrt(squared[np.arange(len(nearest)), nearest])


def body_corners(
    centre_m: np.ndarray, heading_rad: float, length_m: float, width_m: float
) -> np.ndarray:
    """The four corners (4 x 2) of a vehicle's body around its centre [m]."""
    along = 0.5 * length_m * np.array([math.cos(heading_rad), math.sin(heading_rad)])
    across = 0.5 * width_m * np.array([-math.sin(heading_rad), math.cos(heading_rad)])
    return centre_m + np.array([along + across, along - across, -along - across, -along + across])


def body_conflict(
    corners_m: np.ndarray, ego_points_m: np.ndarray, ego_s_m: np.ndarray, reach_m: float
) -> Conflict | None:
    """The stretch of the ego's path that a body's corners come within `reach_m` of now: the
    body stands in the way (a vehicle at an angle, or turning past, reaches into the ego's
    path with a corner while its centre line stays clear of the corridor)."""
    nearest, distances_m = nearest_points(corners_m, ego_points_m)
    touching = distances_m < reach_m
    if not touching.any():
        return None
    on_ego = ego_s_m[nearest[touching]]
    return Conflict(float(on_ego.min()), float(on_ego.max()), 0.0, math.inf, True)


def conflict_of(
    foe: Foe, ego_points_m: np.ndarray, ego_s_m: np.ndarray, half_width_m: float
) -> Conflict | None:
    """Where `foe`'s predicted path shares the ego's path (sampled as points with arclengths)."""
    nearest, distances_m = nearest_points(foe.points_m, ego_points_m)
    run = shared_run(distances_m, half_width_m)
    if run is None:
        return None
    first, last = run
    if foe.s_m[last] - foe.s_m[first] > STRETCH_CAP_M:  # a merge: the start of it is shared
        last = int(np.searchsorted(foe.s_m, foe.s_m[first] + STRETCH_CAP_M))
    on_ego = ego_s_m[nearest[first : last + 1]]
    half_body_m = 0.5 * foe.length_m
    occupied = bool(foe.s_m[first] <= half_body_m)  # its front is in the corridor already
    if foe.speed_mps < MOVING_MPS:
        foe_in, foe_out = (0.0, math.inf) if occupied else (math.inf, math.inf)
    else:
        foe_in = max(foe.s_m[first] - half_body_m, 0.0) / foe.speed_mps
        foe_out = (foe.s_m[last] + half_body_m) / foe.speed_mps
    return Conflict(
        float(on_ego.min()) - half_width_m,
        float(on_ego.max()) + half_width_m,
        foe_in,
        foe_out,
        occupied,
    )


def conflict_zones(conflicts: list[Conflict], room_m: float) -> list[list[Conflict]]:
    """`conflicts` in groups along the ego's path: each stretch joins the group before it when
    less than `room_m` of road separates the two (the ego cannot wait between them)."""
    zones: list[list[Conflict]] = []
    end_m = -math.inf
    for conflict in sorted(conflicts, key=lambda c: c.from_m):
        if zones and conflict.from_m - end_m < room_m:
            zones[-1].append(conflict)
            end_m = max(end_m, conflict.to_m)
        else:
            zones.append([conflict])
            end_m = conflict.to_m
    return zones


def _nodes_on_path_m(network: Any, path: Path, min_roads: int) -> np.ndarray:
    """Arclengths (sorted) along `path` of the nodes of highway-env's road `network` from which
    at least `min_roads` roads leave, where the path passes them [m]."""
    found = []
    for roads in network.graph.values():
        if len(roads) < min_roads:
            continue
        for lanes in roads.values():
            x_m, y_m = (float(v) for v in lanes[0].position(0.0, 0.0))
            seen = path.project(x_m, y_m)
            if seen.distance_m < ON_PATH_M:
                found.append(seen.s_m)
    return np.unique(np.array(found, dtype=float))


def junction_entries_m(network: Any, path: Path) -> np.ndarray:
    """Arclengths (sorted) along `path` of the nodes from which more than one road leaves (a
    junction's entry), where the path passes them [m]."""
    return _nodes_on_path_m(network, path, min_roads=2)


def junction_exits_m(network: Any, path: Path, entries_m: np.ndarray) -> np.ndarray:
    """For each junction entry at `entries_m` along `path`, where the path leaves that
    junction: the next node it passes [m] (inf where none follows)."""
    nodes = _nodes_on_path_m(network, path, min_roads=1)
    following = np.searchsorted(nodes, entries_m, side="right")
    return np.array([nodes[k] if k < nodes.size else math.inf for k in following], dtype=float)


def must_give_way(ego_in_s: float, ego_out_s: float, conflict: Conflict, gap_s: float) -> bool:
    """Whether the ego (reaching the stretch in `ego_in_s`, clear of it in `ego_out_s`) and the
    foe would be on it within `gap_s` of each other."""
    return conflict.foe_in_s < ego_out_s + gap_s and ego_in_s < conflict.foe_out_s + gap_s


class LaneSamples:
    """Lane centres of a road network sampled every `SAMPLE_M`, computed once per stretch of
    `CHUNK_M` (highway-env's highway lanes are 10 km long; a vehicle needs a few dozen m)."""

    CHUNK_M = 64.0

    def __init__(self, network: RoadNetwork) -> None:
        self._network = network
        self._chunks: dict[tuple[LaneIndex, int], np.ndarray] = {}

    def along(self, span: LaneSpan) -> np.ndarray:
        """The samples (N x 2) of the lane within the span, from its first whole metre."""
        first = math.ceil(span.s_from_m / SAMPLE_M)
        last = math.floor(span.s_to_m / SAMPLE_M)
        per_chunk = int(self.CHUNK_M / SAMPLE_M)
        parts = [
            self._chunk(span.index, k) for k in range(first // per_chunk, last // per_chunk + 1)
        ]
        if not parts:
            return np.empty((0, 2))
        start = first - (first // per_chunk) * per_chunk
        return np.vstack(parts)[start : start + max(last - first + 1, 0)]

    def _chunk(self, index: LaneIndex, k: int) -> np.ndarray:
        key = (index, k)
        if key not in self._chunks:
            lane = self._network.get_lane(index)
            per_chunk = int(self.CHUNK_M / SAMPLE_M)
            s = SAMPLE_M * np.arange(k * per_chunk, (k + 1) * per_chunk)
            self._chunks[key] = np.array([lane.position(float(v), 0.0) for v in s], dtype=float)
        return self._chunks[key]


def predicted_foe(vehicle: Any, network: RoadNetwork, lanes: LaneSamples, horizon_s: float) -> Foe:
    """`vehicle` (highway-env's) at its present speed along its target lane and route."""
    speed = max(float(vehicle.speed), 0.0)
    index = tuple(getattr(vehicle, "target_lane_index", None) or vehicle.lane_index)
    position = np.asarray(vehicle.position, dtype=float)
    s_now = float(network.get_lane(index).local_coordinates(position)[0])
    route = getattr(vehicle, "route", None)
    spans = lane_chain(
        network,
        index,
        max(s_now, 0.0),
        route=list(route) if route else None,
        max_length_m=max(speed * horizon_s, MIN_PREDICTION_M),
    )
    points = np.vstack([position[None, :], *(lanes.along(span) for span in spans)])
    return Foe(points, arclengths(points), float(vehicle.heading), speed, float(vehicle.LENGTH))


@dataclass(frozen=True, slots=True)
class Window:
    """A stretch of the ego's path sampled every `SAMPLE_M`, with its bounding box."""

    points_m: np.ndarray  # (N x 2) [m]
    s_m: np.ndarray  # their arclengths (N) [m]
    low_m: np.ndarray  # lower corner of the box around the points (2) [m]
    high_m: np.ndarray  # upper corner (2) [m]

    def meets(self, points_m: np.ndarray, margin_m: float) -> bool:
        """Whether `points_m`'s box comes within `margin_m` of this window's box."""
        return bool(
            np.all(points_m.min(axis=0) <= self.high_m + margin_m)
            and np.all(points_m.max(axis=0) >= self.low_m - margin_m)
        )


class RoadPerception:
    """Reads the ego's surroundings from highway-env's road each step (module docstring)."""

    def __init__(
        self,
        network: RoadNetwork,
        path: Path,
        driver: HighwayDriverConfig,
        ego_length_m: float,
        ego_accel_mps2: float,
    ) -> None:
        self._network = network
        self._lanes = LaneSamples(network)
        self._path = path
        self._tracker = ProgressTracker(path)
        self._driver = driver
        self._ego_length_m = ego_length_m
        self._ego_accel_mps2 = ego_accel_mps2
        # Sampled from `follower_horizon_m` before the start, along the start's tangent there.
        self._s_m = np.arange(-driver.follower_horizon_m, path.length_m, SAMPLE_M)
        self._points_m = points_at(path.points, path.s_m, self._s_m)
        before = self._s_m < 0.0
        self._points_m[before] += np.outer(self._s_m[before], _start_tangent(path))
        self._entries_m = junction_entries_m(network, path)
        self._exits_m = junction_exits_m(network, path, self._entries_m)

    def read(self, road: Any, ego: Any, max_speed_mps: float) -> Surroundings:
        """The surroundings of highway-env's `ego` on `road` now."""
        d = self._driver
        centre_m = self._tracker.update(float(ego.position[0]), float(ego.position[1])).s_m
        front_m = centre_m + 0.5 * self._ego_length_m
        limit = getattr(ego.lane, "speed_limit", None)
        limits = () if limit is None else (SpeedLimit(0.0, d.speed_limit_factor * limit),)
        cruise_mps = min(max_speed_mps, limits[0].speed_mps if limits else math.inf)
        lane = self._window(centre_m - d.follower_horizon_m, front_m + d.leader_horizon_m)
        near_from_m = front_m - 2.0 * self._ego_length_m
        near = self._window(near_from_m, front_m + max(CONFLICT_LOOKAHEAD_M, 2.0 * ego.speed))
        if lane is None or near is None:
            return Surroundings(speed_limits=limits)
        queue = _Queue(self._path, centre_m, 0.5 * self._ego_length_m, d.leader_horizon_m)
        conflicts: list[Conflict] = []
        for vehicle in road.vehicles:
            if vehicle is ego:
                continue
            position = np.asarray(vehicle.position, dtype=float)
            if lane.meets(position[None, :], d.corridor_half_width_m) and self._leads(
                vehicle, position, lane
            ):
                queue.add(vehicle, position)
            elif d.give_way:
                conflicts.extend(self._conflicts(vehicle, position, near))
        stops = self._stops(conflicts, front_m, ego, cruise_mps)
        if d.give_way:
            stops += self._keep_clear(queue.leader, front_m, ego, cruise_mps)
        return Surroundings(queue.leader, stops, limits, queue.follower)

    def _keep_clear(
        self, leader: Leader | None, front_m: float, ego: Any, cruise_mps: float
    ) -> tuple[StopPoint, ...]:
        """A `YIELD` stop at the next junction's entry while the queue ahead, predicted at its
        present speed, would leave the ego no room beyond the junction's exit (its length and
        s0 after it) by the time the ego got there: the ego never waits inside the junction,
        in crossing traffic's way (a queue standing behind a wreck on the exit road)."""
        ahead = np.flatnonzero(self._entries_m > front_m)
        if leader is None or not ahead.size:
            return ()
        d = self._driver
        clear_m = self._exits_m[ahead[0]] + self._ego_length_m  # its back past the exit
        accel = 0.5 * self._ego_accel_mps2
        clear_s = time_to_cover(clear_m - front_m, float(ego.speed), accel, cruise_mps)
        back_m = front_m + leader.gap_m + max(leader.speed_mps, 0.0) * clear_s
        if back_m >= clear_m + d.min_gap_m:
            return ()
        return (StopPoint(float(self._entries_m[ahead[0]]) - front_m, StopReason.YIELD),)

    def _stops(
        self, conflicts: list[Conflict], front_m: float, ego: Any, cruise_mps: float
    ) -> tuple[StopPoint, ...]:
        """Where the ego waits for the `conflicts` ahead that it must give way to: before the
        zone each is in (module docstring); it clears those its front is in already."""
        room_m = self._ego_length_m + self._driver.stop_line_margin_m
        ahead = [conflict for conflict in conflicts if conflict.from_m > front_m]
        stops = []
        for zone in conflict_zones(ahead, room_m):
            wait_m = self._zone_wait_m(zone[0].from_m, front_m)
            for conflict in zone:
                stop = self._stop_for(conflict, wait_m, front_m, ego, cruise_mps)
                if stop is not None:
                    stops.append(stop)
        return tuple(stops)

    def _zone_wait_m(self, zone_from_m: float, front_m: float) -> float:
        """Where the ego waits for a zone beginning at `zone_from_m` ahead of its front [m]:
        the entry of the junction the zone begins in, if still ahead, else the zone's start."""
        entries = self._entries_m
        inside = entries[(entries <= zone_from_m) & (entries >= zone_from_m - JUNCTION_REACH_M)]
        return float(inside[-1]) if inside.size and inside[-1] > front_m else zone_from_m

    def _conflicts(self, vehicle: Any, position: np.ndarray, near: Window) -> list[Conflict]:
        """Where `vehicle`'s body now and its predicted path share the `near` stretch of the
        ego's path."""
        d = self._driver
        reach_m = max(float(vehicle.speed), 0.0) * d.prediction_horizon_s + MIN_PREDICTION_M
        if not near.meets(position[None, :], reach_m):
            return []
        width_m = float(vehicle.WIDTH)
        corners = body_corners(position, float(vehicle.heading), float(vehicle.LENGTH), width_m)
        found = []
        corner_m = d.corridor_half_width_m - 0.5 * width_m  # the corridor's margin to the ego
        if near.meets(corners, corner_m + SWEEP_MARGIN_M):
            body = body_conflict(corners, near.points_m, near.s_m, corner_m + SWEEP_MARGIN_M)
            if body is not None and self._along(float(vehicle.heading), body.from_m):
                # going the ego's way (beside it, leaving, a wreck on an exit): no turn sweeps
                body = body_conflict(corners, near.points_m, near.s_m, corner_m)
            found.append(body)
        foe = predicted_foe(vehicle, self._network, self._lanes, d.prediction_horizon_s)
        if near.meets(foe.points_m, d.corridor_half_width_m):
            found.append(conflict_of(foe, near.points_m, near.s_m, d.corridor_half_width_m))
        return [conflict for conflict in found if conflict is not None]

    def _along(self, heading_rad: float, s_m: float) -> bool:
        """Whether `heading_rad` goes the path's way at arclength `s_m` (within 45°)."""
        return math.cos(heading_rad - self._path.heading_at(s_m)) > ALIGNED_COS

    def _window(self, from_m: float, to_m: float) -> Window | None:
        lo, hi = np.searchsorted(self._s_m, (from_m, to_m))
        if hi - lo < 2:
            return None
        points = self._points_m[lo:hi]
        return Window(points, self._s_m[lo:hi], points.min(axis=0), points.max(axis=0))

    def _leads(self, vehicle: Any, position: np.ndarray, ahead: Window) -> bool:
        """Whether `vehicle` is in the ego's corridor now, heading along the path."""
        gaps = ahead.points_m - position
        j = int(np.argmin(np.einsum("ij,ij->i", gaps, gaps)))
        if float(np.hypot(*gaps[j])) >= self._driver.corridor_half_width_m:
            return False
        return self._along(float(vehicle.heading), float(ahead.s_m[j]))

    def _stop_for(
        self, conflict: Conflict, wait_m: float, front_m: float, ego: Any, cruise_mps: float
    ) -> StopPoint | None:
        """The stop at path arclength `wait_m` [m] that gives way to `conflict`, if the ego
        must give way."""
        speed_mps = float(ego.speed)
        ahead_m = conflict.from_m - front_m
        accel = 0.5 * self._ego_accel_mps2
        ego_in = time_to_cover(ahead_m, speed_mps, accel, cruise_mps)
        clear_m = conflict.to_m - front_m + self._ego_length_m
        ego_out = time_to_cover(clear_m, speed_mps, accel, cruise_mps)
        if not must_give_way(ego_in, ego_out, conflict, self._driver.yield_gap_s):
            return None
        reason = StopReason.CROSSING if conflict.now else StopReason.YIELD
        return StopPoint(wait_m - front_m, reason)


def _start_tangent(path: Path) -> np.ndarray:
    """The unit tangent at the path's start."""
    heading = path.heading_at(0.0)
    return np.array([math.cos(heading), math.sin(heading)])


class _Queue:
    """The nearest vehicles ahead of and behind the ego in its lane, from those in its corridor
    going its way."""

    def __init__(self, path: Path, centre_m: float, half_length_m: float, reach_m: float) -> None:
        self._path = path
        self._centre_m = centre_m
        self._half_length_m = half_length_m
        self._reach_m = reach_m
        self._hint = path.segment_at(centre_m)
        self._start_m = path.points[0]
        self._start_tangent = _start_tangent(path)
        self.leader: Leader | None = None
        self.follower: Follower | None = None

    def add(self, vehicle: Any, position: np.ndarray) -> None:
        """Count `vehicle` (at `position`, in the corridor) as leader or follower if nearer."""
        seen = self._path.project_near(
            float(position[0]), float(position[1]), self._hint, self._reach_m
        )
        heading = self._path.heading_at(seen.s_m, seen.segment)
        speed_mps = float(vehicle.speed) * math.cos(float(vehicle.heading) - heading)
        half_m = 0.5 * float(vehicle.LENGTH)
        s_m = seen.s_m
        if s_m <= 0.0:  # behind the path's start: along its first tangent
            s_m = min(0.0, float(np.dot(position - self._start_m, self._start_tangent)))
        if s_m > self._centre_m:
            gap_m = s_m - half_m - self._centre_m - self._half_length_m
            if self.leader is None or gap_m < self.leader.gap_m:
                self.leader = Leader(gap_m, speed_mps)
        else:
            gap_m = self._centre_m - self._half_length_m - s_m - half_m
            if self.follower is None or gap_m < self.follower.gap_m:
                self.follower = Follower(gap_m, speed_mps)
