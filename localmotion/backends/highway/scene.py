"""The lanes of a highway-env road network near the reference path, for plots."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from localmotion.geometry import Path
from localmotion.interfaces.scene import Lane, Scenery

SCENERY_MARGIN_M = 30.0  # lanes this far around the reference path's bounding box are drawn
SAMPLE_SPACING_M = 2.0  # spacing of the sampled lane centres [m]


def road_scenery(network: Any, path: Path, margin_m: float = SCENERY_MARGIN_M) -> Scenery:
    """Every lane of `network` (highway-env's `RoadNetwork`), clipped to the path's box."""
    low = path.points.min(axis=0) - margin_m
    high = path.points.max(axis=0) + margin_m
    lanes = []
    for roads in network.graph.values():
        for road_lanes in roads.values():
            for lane in road_lanes:
                count = max(2, math.ceil(lane.length / SAMPLE_SPACING_M) + 1)
                s = np.linspace(0.0, lane.length, count)
                centre = np.array([lane.position(float(v), 0.0) for v in s], dtype=float)
                inside = np.all((centre >= low) & (centre <= high), axis=1)
                if inside.sum() >= 2:
                    lo, hi = np.flatnonzero(inside)[[0, -1]]
                    width = float(lane.width_at(float(s[(lo + hi) // 2])))
                    lanes.append(Lane(centre[lo : hi + 1], width))
    return Scenery(tuple(lanes), (), "highway-env road")
