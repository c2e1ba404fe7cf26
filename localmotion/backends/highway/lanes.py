"""Reference paths sampled from a highway-env road network.

A lane of highway-env is a curve with arclength coordinates (`position(s, lateral)`,
`local_coordinates(point)`, `length`); roads are the edges `graph[from][to]` of the network.
The ego's reference path is its lane chain: the lane it starts on, then the lane that
`RoadNetwork.next_lane` picks at each road's end (the same lane index on roads with the same
number of lanes, so a multi-lane road keeps the ego's lane), along a planned route when there
is one. The lane centres are sampled every `spacing_m` and joined so the polyline never steps
back where consecutive lanes overlap.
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
from localmotion.geometry.polyline import arclengths, cut_at

LaneIndex = tuple[str, str, int]

LAP_GAP_M = 3.0  # a lap path stops this far before its start so it never overlaps itself [m]
_MAX_LANES = 10_000  # guard against a cycle in a network that is not a loop


class Lane(Protocol):
    """What this module uses of a highway-env lane."""

    length: float

    def position(self, longitudinal: float, lateral: float) -> np.ndarray: ...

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


def sample_spans(network: RoadNetwork, spans: Sequence[LaneSpan], spacing_m: float) -> np.ndarray:
    """Lane-centre points (N x 2) along `spans`, about `spacing_m` apart.

    Where a lane starts behind the previous lane's end (highway-env's arcs often overlap the
    next lane by a degree), its points up to the previous end are skipped, and so is any point
    closer than spacing_m / 2 to the previous one; a gap becomes a straight segment.
    """
    points: list[np.ndarray] = []
    for span in spans:
        lane = network.get_lane(span.index)
        s_from = span.s_from_m
        if points:
            s_from = max(s_from, float(lane.local_coordinates(points[-1])[0]))
        if span.s_to_m <= s_from:
            continue
        count = max(2, math.ceil((span.s_to_m - s_from) / spacing_m) + 1)
        for s in np.linspace(s_from, span.s_to_m, count):
            point = np.asarray(lane.position(float(s), 0.0), dtype=float)
            if points and float(np.hypot(*(point - points[-1]))) < 0.5 * spacing_m:
                continue  # a sliver segment at a join would be a kink (or a false cusp)
            points.append(point)
    if len(points) < 2:
        raise LanePathError(f"lane chain {[s.index for s in spans]} has fewer than 2 points")
    return np.vstack(points)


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
