"""Random ego routes drawn from a seed: shortest paths between random edges of a network.

A draw picks an origin edge, finds by Dijkstra every car edge reachable from it within the
longest length asked for (edge lengths summed, the origin's included), and picks a destination
among those whose route length falls in [min, max]; a route the ego cannot drive (a turn too
tight for it) is drawn again. Ties are broken by edge ID, so one seed gives one route on one
network, on every machine.
"""

from __future__ import annotations

import heapq
from collections.abc import Callable
from typing import Any

import numpy as np

from localmotion.backends.sumo.errors import SumoInputError
from localmotion.backends.sumo.network import VEHICLE_CLASS

MAX_ROUTE_DRAWS = 200  # origins tried before a route request is refused


def _car_edges(net: Any, min_edge_m: float) -> list[Any]:
    """The network's car edges at least `min_edge_m` long, by ID."""
    edges = [
        e
        for e in net.getEdges()
        if not e.isSpecial() and e.allows(VEHICLE_CLASS) and e.getLength() >= min_edge_m
    ]
    return sorted(edges, key=lambda e: e.getID())


def _reachable(origin: Any, max_length_m: float) -> dict[str, tuple[float, str]]:
    """Edge ID -> (route length to its end [m], previous edge ID) within `max_length_m`."""
    best: dict[str, tuple[float, str]] = {origin.getID(): (origin.getLength(), "")}
    queue = [(origin.getLength(), origin.getID(), origin)]
    while queue:
        length_m, edge_id, edge = heapq.heappop(queue)
        if length_m > best[edge_id][0]:
            continue
        for nxt in edge.getAllowedOutgoing(VEHICLE_CLASS):
            total = length_m + nxt.getLength()
            nxt_id = nxt.getID()
            if total <= max_length_m and total < best.get(nxt_id, (np.inf, ""))[0]:
                best[nxt_id] = (total, edge_id)
                heapq.heappush(queue, (total, nxt_id, nxt))
    return best


def random_route(
    net: Any,
    seed: int,
    lengths_m: tuple[float, float],
    min_edge_m: float,
    drivable: Callable[[tuple[str, ...]], bool],
) -> tuple[str, ...]:
    """A `drivable` route of `lengths_m` (min, max) drawn from `seed`, between edges at least
    `min_edge_m` long (so the ego departs and arrives on a whole edge)."""
    min_length_m, max_length_m = lengths_m
    rng = np.random.default_rng(seed)
    candidates = _car_edges(net, min_edge_m)
    ends = {e.getID() for e in candidates}
    for _ in range(MAX_ROUTE_DRAWS if candidates else 0):
        origin = candidates[int(rng.integers(len(candidates)))]
        reach = _reachable(origin, max_length_m)
        fits = sorted(e for e, (m, _) in reach.items() if m >= min_length_m and e in ends)
        if fits:
            route = [fits[int(rng.integers(len(fits)))]]
            while reach[route[-1]][1]:
                route.append(reach[route[-1]][1])
            if drivable(edges := tuple(reversed(route))):
                return edges
    raise SumoInputError(
        "random_route",
        f"{min_length_m:g}-{max_length_m:g} m",
        f"was not found in {MAX_ROUTE_DRAWS} draws",
        "give lengths the network's roads can make (on turns the ego can drive)",
    )
