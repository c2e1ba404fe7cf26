"""Matplotlib pieces the episode plot and the recordings share: road, vehicles, path marks.

Everything draws on a given `Axes` (object-oriented matplotlib: no pyplot state, no backend
switching), in world coordinates [m].
"""

from __future__ import annotations

import math

import numpy as np
from matplotlib.axes import Axes
from matplotlib.collections import PolyCollection

from localmotion.geometry import Path
from localmotion.interfaces.scene import Scenery, VehicleBox

ROAD_COLOUR = "0.86"
ROAD_EDGE_COLOUR = "0.70"
EGO_COLOUR = "C0"
TRAFFIC_COLOUR = "0.45"


def lane_polygon(centre: np.ndarray, width_m: float) -> np.ndarray:
    """The outline of a lane of `width_m` around its centre line (N x 2 -> 2N x 2)."""
    tangent = np.gradient(centre, axis=0)
    norm = np.hypot(tangent[:, 0], tangent[:, 1])
    norm[norm == 0.0] = 1.0
    normal = np.column_stack([-tangent[:, 1], tangent[:, 0]]) / norm[:, None]
    left = centre + 0.5 * width_m * normal
    right = centre - 0.5 * width_m * normal
    return np.vstack([left, right[::-1]])


def draw_scenery(ax: Axes, scenery: Scenery | None) -> None:
    """The road: lane surfaces and junction areas, under everything else."""
    if scenery is None or not (scenery.lanes or scenery.areas):
        return
    shapes = [lane_polygon(lane.centre, lane.width_m) for lane in scenery.lanes]
    shapes += list(scenery.areas)
    road = PolyCollection(
        shapes,
        facecolors=ROAD_COLOUR,
        edgecolors=ROAD_EDGE_COLOUR,
        linewidths=0.4,
        zorder=0,
        label=f"lanes ({scenery.source})" if scenery.source else "lanes",
    )
    ax.add_collection(road)


def box_corners(box: VehicleBox) -> np.ndarray:
    """The four corners of a vehicle's footprint (4 x 2) [m]."""
    c, s = math.cos(box.yaw_rad), math.sin(box.yaw_rad)
    half_l, half_w = 0.5 * box.length_m, 0.5 * box.width_m
    local = np.array([[half_l, half_w], [-half_l, half_w], [-half_l, -half_w], [half_l, -half_w]])
    return local @ np.array([[c, s], [-s, c]]) + np.array([box.x_m, box.y_m])


def draw_path(ax: Axes, path: Path) -> None:
    """The reference path, its cusps and its goal."""
    pts = path.points
    ax.plot(pts[:, 0], pts[:, 1], color="0.25", lw=1.0, ls="--", label="reference path", zorder=2)
    cusps = list(path.cusp_vertices)
    if cusps:
        ax.plot(
            pts[cusps, 0], pts[cusps, 1], "X", color="C4", ms=9, label="cusp (reverses)", zorder=5
        )
    ax.plot(pts[-1, 0], pts[-1, 1], "*", color="k", ms=12, label="goal", zorder=5)


def fit_view(ax: Axes, low: np.ndarray, high: np.ndarray, ratio: float, pad: float = 0.06) -> None:
    """Show the box [low, high] at equal scale, widened to a height/width `ratio` [1]."""
    centre = 0.5 * (low + high)
    width, height = (1.0 + 2.0 * pad) * (high - low) + 1e-6
    width, height = max(width, height / ratio), max(height, width * ratio)
    ax.set_xlim(centre[0] - 0.5 * width, centre[0] + 0.5 * width)
    ax.set_ylim(centre[1] - 0.5 * height, centre[1] + 0.5 * height)
    ax.set_aspect("equal", adjustable="box")
