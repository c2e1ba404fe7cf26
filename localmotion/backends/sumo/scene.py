"""What the SUMO backend shows of its world: the network's lanes and junctions near the route
(sumolib) and every vehicle's footprint (libsumo/traci), for plots and recordings."""

from __future__ import annotations

import math
from types import ModuleType
from typing import Any

import numpy as np

from localmotion.geometry import Path
from localmotion.interfaces.scene import Lane, Scenery, VehicleBox

SCENERY_MARGIN_M = 40.0  # lanes this far around the reference path's bounding box are drawn


def _box_of(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return points.min(axis=0), points.max(axis=0)


def _overlaps(points: np.ndarray, low: np.ndarray, high: np.ndarray) -> bool:
    lo, hi = _box_of(points)
    return bool(np.all(hi >= low) and np.all(lo <= high))


def net_scenery(net: Any, path: Path, margin_m: float = SCENERY_MARGIN_M) -> Scenery:
    """The network's normal lanes and junction shapes within `margin_m` of the path's box."""
    low, high = _box_of(path.points)
    low, high = low - margin_m, high + margin_m
    lanes = []
    for edge in net.getEdges(withInternal=False):
        for lane in edge.getLanes():
            centre = np.asarray(lane.getShape(), dtype=float)
            if len(centre) >= 2 and _overlaps(centre, low, high):
                lanes.append(Lane(centre, float(lane.getWidth())))
    areas = []
    for node in net.getNodes():
        shape = np.asarray(node.getShape(), dtype=float)
        if len(shape) >= 3 and _overlaps(shape, low, high):
            areas.append(shape)
    return Scenery(tuple(lanes), tuple(areas), "SUMO network")


def vehicle_boxes(sim: ModuleType, ego_id: str) -> tuple[VehicleBox, ...]:
    """Every vehicle's rectangle; SUMO reports the front-bumper centre and a compass angle."""
    boxes = []
    for vehicle in sim.vehicle.getIDList():
        fx, fy = sim.vehicle.getPosition(vehicle)
        yaw = math.radians(90.0 - sim.vehicle.getAngle(vehicle))
        length_m = sim.vehicle.getLength(vehicle)
        half = 0.5 * length_m
        boxes.append(
            VehicleBox(
                fx - half * math.cos(yaw),
                fy - half * math.sin(yaw),
                yaw,
                length_m,
                sim.vehicle.getWidth(vehicle),
                vehicle == ego_id,
            )
        )
    return tuple(boxes)
