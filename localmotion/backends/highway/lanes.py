"""Reference paths sampled from a highway-env road network.

A lane of highway-env is a curve with arclength coordinates (`position(s, lateral)`,
`local_coordinates(point)`, `length`); roads are the edges `graph[from][to]` of the network.
The ego's reference path is its lane chain: the lane it starts on, then the lane that
`RoadNetwork.next_lane` picks at each road's end (the same lane index on roads with the same
number of lanes, so a multi-lane road keeps the ego's lane), along a planned route when there
is one. The lane centres are sampled every `spacing_m`; where consecutive lanes leave a gap,
overlap or change heading at their join, the path blends from one into the other.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from localmotion.errors import SimulatorError
from localmotion.geometry import Path
from localmotion.geometry.polyline import arclengths, cut_at, points_at

LaneIndex = tuple[str, str, int]

LAP_GAP_M = 3.0  # a lap path stops this far before its start so it never overlaps itself [m]
_MAX_LANES = 10_000  # guard against a cycle in a network that is not a loop
JOIN_TOLERANCE_M = 1e-3  # lanes meeting closer than this… [m]
JOIN_TOLERANCE_RAD = 1e-3  # …with headings closer than this are joined as they are [rad]
JOIN_BLEND_M = 6.0  # a join that is not exact is blended over this much of each lane [m]…
JOIN_GAP_FACTOR = 2.0  # …or this many times the gap between the lanes, if longer
BLEND_OVERSAMPLING = 8  # a blend is computed this much finer than the path, then resampled


class Lane(Protocol):
    """What this module uses of a highway-env lane."""

    length: float

    def position(self, longitudinal: float, lateral: float) -> np.ndarray: ...

    def heading_at(self, longitudinal: float) -> float: ...

    def local_coordinates(self, position: np.ndarray) -> tuple[float, float]: ...


class RoadNetwork(Protocol):
    """What this module uses of highway-env's `RoadNetwork`."""

    def get_lane(self, index: LaneIndex) -> Lane: ...

    def next_lane(
        self,
        current_index: LaneIndex,
        route: list | None = None,
        position: np.ndarray | None = None,
    ) -> LaneIndex: ...

    def shortest_path(self, start: str, goal: str) -> list[str]: ...


class LanePathError(SimulatorError):
    """No reference path could be built from the simulator's road network."""


@dataclass(frozen=True, slots=True)
class LaneSpan:
    """The part [s_from_m, s_to_m] of one lane that the reference path follows."""

    index: LaneIndex
    s_from_m: float
    s_to_m: float


def route_to(network: RoadNetwork, start: LaneIndex, destination: str) -> list[LaneIndex | tuple]:
    """highway-env route (lane indices, lane id None where free) from `start` to a node."""
    nodes = network.shortest_path(start[1], destination)
    if not nodes:
        raise LanePathError(f"no road leads from lane {start} to node {destination!r}")
    return [start, *((a, b, None) for a, b in itertools.pairwise(nodes))]


def lane_chain(
    network: RoadNetwork,
    start: LaneIndex,
    start_s_m: float,
    *,
    route: Sequence[LaneIndex | tuple] | None = None,
    loop: bool = False,
    max_length_m: float = math.inf,
) -> list[LaneSpan]:
    """The lanes from (start, start_s_m) onwards, as spans of arclength.

    With `route`, follow it to its end; with `loop`, stop on returning to the start road (one
    lap, ending at start_s_m); otherwise follow the network until it ends. Always stop after
    `max_length_m`.
    """
    plan = list(route) if route is not None else None
    spans: list[LaneSpan] = []
    index, s_from, total = start, start_s_m, 0.0
    for _ in range(_MAX_LANES):
        lane = network.get_lane(index)
        s_to = min(lane.length, s_from + (max_length_m - total))
        spans.append(LaneSpan(index, s_from, s_to))
        total += s_to - s_from
        if total >= max_length_m:
            return spans
        end_point = lane.position(lane.length, 0.0)
        following = network.next_lane(index, route=plan, position=end_point)
        if following == index or (plan is not None and not plan):
            return spans  # the network (or the planned route) ends here
        index = following
        if loop and index[:2] == start[:2]:
            spans.append(LaneSpan(index, 0.0, start_s_m))
            return spans
        s_from = 0.0
    raise LanePathError(f"lane chain from {start} did not end after {_MAX_LANES} lanes")


def _joined(network: RoadNetwork, before: LaneSpan, after: LaneSpan) -> bool:
    """Whether `after`'s lane starts exactly where and how `before`'s ends (no blend needed)."""
    a, b = network.get_lane(before.index), network.get_lane(after.index)
    end = np.asarray(a.position(before.s_to_m, 0.0), dtype=float)
    start = np.asarray(b.position(after.s_from_m, 0.0), dtype=float)
    if float(np.hypot(*(end - start))) > JOIN_TOLERANCE_M:
        return False
    turn = float(b.heading_at(after.s_from_m)) - float(a.heading_at(before.s_to_m))
    return abs(math.remainder(turn, math.tau)) < JOIN_TOLERANCE_RAD


def _blend_length_m(network: RoadNetwork, before: LaneSpan, after: LaneSpan) -> float:
    """How far the blend of a join reaches into each lane [m]: `JOIN_BLEND_M`, or more for a
    wide gap, but at most half of either span."""
    a, b = network.get_lane(before.index), network.get_lane(after.index)
    gap_m = float(np.hypot(*(a.position(before.s_to_m, 0.0) - b.position(after.s_from_m, 0.0))))
    reach_m = max(JOIN_BLEND_M, JOIN_GAP_FACTOR * gap_m)
    room_m = 0.5 * min(before.s_to_m - before.s_from_m, after.s_to_m - after.s_from_m)
    return min(reach_m, room_m)


def blend(
    network: RoadNetwork, before: LaneSpan, after: LaneSpan, reach_m: float, spacing_m: float
) -> np.ndarray:
    """Points (N x 2) from `reach_m` before `before`'s end to `reach_m` into `after`.

    Both lanes are run over the same stretch, each continued past its own end, and the points
    are mixed with the weight w(t) = 10t³ - 15t⁴ + 6t⁵ (0 → 1, flat at both ends), so the
    path leaves the first lane and meets the second with their own heading and curvature —
    across a gap or an overlap, and without a kink. The mix is resampled by arclength.
    """
    a, b = network.get_lane(before.index), network.get_lane(after.index)
    s_a0 = before.s_to_m - reach_m
    sigma0 = float(b.local_coordinates(np.asarray(a.position(s_a0, 0.0)))[0])
    length_m = max(after.s_from_m + reach_m - sigma0, reach_m)
    t = np.linspace(0.0, 1.0, max(2, math.ceil(BLEND_OVERSAMPLING * length_m / spacing_m) + 1))
    w = t**3 * (10.0 - 15.0 * t + 6.0 * t * t)
    on_a = np.array([a.position(s_a0 + u * length_m, 0.0) for u in t], dtype=float)
    on_b = np.array([b.position(sigma0 + u * length_m, 0.0) for u in t], dtype=float)
    mixed = (1.0 - w)[:, None] * on_a + w[:, None] * on_b
    s_m = arclengths(mixed)
    count = max(2, math.ceil(float(s_m[-1]) / spacing_m) + 1)
    return points_at(mixed, s_m, np.linspace(0.0, float(s_m[-1]), count))


def _entered(network: RoadNetwork, spans: Sequence[LaneSpan]) -> list[LaneSpan]:
    """`spans`, each starting no earlier than where the previous lane's end falls on its lane
    (highway-env's lanes can overlap the next one, by a metre on the racetrack, by 135 m in
    lane-keeping); a span that this leaves empty is dropped."""
    kept = [spans[0]]
    for span in spans[1:]:
        end = network.get_lane(kept[-1].index).position(kept[-1].s_to_m, 0.0)
        entry_m = float(network.get_lane(span.index).local_coordinates(np.asarray(end))[0])
        if max(span.s_from_m, entry_m) < span.s_to_m:
            kept.append(LaneSpan(span.index, max(span.s_from_m, entry_m), span.s_to_m))
    return kept


def _sample(lane: Lane, s_from_m: float, s_to_m: float, spacing_m: float) -> np.ndarray:
    """Lane-centre points (N x 2) over [s_from_m, s_to_m], about `spacing_m` apart."""
    count = max(2, math.ceil((s_to_m - s_from_m) / spacing_m) + 1)
    return np.array(
        [lane.position(float(s), 0.0) for s in np.linspace(s_from_m, s_to_m, count)], dtype=float
    )


def sample_spans(network: RoadNetwork, spans: Sequence[LaneSpan], spacing_m: float) -> np.ndarray:
    """Lane-centre points (N x 2) along `spans`, about `spacing_m` apart.

    A lane is entered where the previous one's end falls on it (`_entered`). Where consecutive
    lanes then still do not meet with the same heading (highway-env's lanes leave gaps of
    0.14–5.6 m and heading steps of up to 0.8 rad at some joins), the path runs from one to
    the other along a `blend`, so it has no kink and no gap; points closer than half the
    spacing (at exact joins) are dropped.
    """
    spans = _entered(network, spans)
    reaches = [
        0.0 if _joined(network, a, b) else _blend_length_m(network, a, b)
        for a, b in itertools.pairwise(spans)
    ]
    pieces: list[np.ndarray] = []
    for k, span in enumerate(spans):
        head_m = reaches[k - 1] if k > 0 else 0.0
        tail_m = reaches[k] if k < len(reaches) else 0.0
        s_from, s_to = span.s_from_m + head_m, span.s_to_m - tail_m
        if s_to > s_from:
            pieces.append(_sample(network.get_lane(span.index), s_from, s_to, spacing_m))
        if tail_m > 0.0:
            pieces.append(blend(network, span, spans[k + 1], tail_m, spacing_m))
    if not pieces:
        raise LanePathError(f"lane chain {[s.index for s in spans]} has fewer than 2 points")
    return _without_close_points(np.vstack(pieces), 0.5 * spacing_m)


def _without_close_points(points: np.ndarray, min_step_m: float) -> np.ndarray:
    """`points` without any point closer than `min_step_m` to the one kept before it."""
    kept = [points[0]]
    for point in points[1:]:
        if float(np.hypot(*(point - kept[-1]))) >= min_step_m:
            kept.append(point)
    if len(kept) < 2:
        raise LanePathError(f"a lane chain of {len(points)} points is shorter than {min_step_m} m")
    return np.vstack(kept)


def reference_path(
    network: RoadNetwork,
    start: LaneIndex,
    start_s_m: float,
    spacing_m: float,
    *,
    route: Sequence[LaneIndex | tuple] | None = None,
    loop: bool = False,
    max_length_m: float = math.inf,
) -> Path:
    """The ego's reference `Path` along its lane chain (see `lane_chain`).

    A lap (`loop=True`) ends `LAP_GAP_M` before its start, so the path never overlaps itself
    and its end is not mistaken for its start.
    """
    spans = lane_chain(network, start, start_s_m, route=route, loop=loop, max_length_m=max_length_m)
    points = sample_spans(network, spans, spacing_m)
    if loop:
        s_m = arclengths(points)
        points = cut_at(points, float(s_m[-1]) - LAP_GAP_M, s_m)
    return Path(points)
