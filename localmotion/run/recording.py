"""Recordings drawn by localmotion (matplotlib) for backends that do not render themselves.

`RecordingBackend` wraps any backend and, as the episode runs, draws every due frame: the road
(if the backend describes it), the reference path, the trajectory so far, the ego's footprint,
the point the controller aims at, other vehicles (if the backend reports them) and a clock. The
frame timing is that of `localmotion.backends.recording.FrameWriter`: the animation plays at the
speed of simulated time.
"""

from __future__ import annotations

import math
from pathlib import Path as FilePath
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import PolyCollection
from matplotlib.figure import Figure
from matplotlib.patches import Polygon
from mpl_toolkits.axes_grid1.anchored_artists import AnchoredSizeBar

from localmotion.backends.recording import DEFAULT_MAX_FPS, FrameWriter, check_record_file
from localmotion.control import Command, VehicleSpec
from localmotion.geometry import Path
from localmotion.interfaces import Backend, Observation, ScenarioConfig
from localmotion.interfaces.scene import HasScenery, HasVehicles, Scenery, VehicleBox
from localmotion.run.drawing import (
    EGO_COLOUR,
    TRAFFIC_COLOUR,
    box_corners,
    draw_path,
    draw_scenery,
    fit_view,
)

__all__ = ["RecordingBackend", "SceneDrawer", "check_record_file"]

FRAME_SIZE_IN = (8.0, 6.0)  # figure size [in]; at FRAME_DPI: 800 x 600 px
FRAME_DPI = 100
FRAME_RATIO = 0.78  # height / width of the map inside a frame [1]
FOLLOW_WINDOW_M = 70.0  # a path wider than this is shown through a window following the ego [m]


class SceneDrawer:
    """Draws frames of one episode onto one matplotlib figure.

    The title, the legend and (for a fixed view) the road and the path are drawn once into a
    background; each frame restores it and draws only what moves. A view that follows the ego
    redraws the map under the moving artists.
    """

    def __init__(
        self, path: Path, vehicle: VehicleSpec, scenery: Scenery | None, title: str
    ) -> None:
        self.figure = Figure(figsize=FRAME_SIZE_IN, dpi=FRAME_DPI, layout="constrained")
        self.canvas = FigureCanvasAgg(self.figure)
        ax = self.ax = self.figure.add_subplot()
        draw_scenery(ax, scenery)
        draw_path(ax, path)
        extent = path.points.max(axis=0) - path.points.min(axis=0)
        self.follow = bool(max(extent) > FOLLOW_WINDOW_M)
        length_m = max(1.5 * vehicle.wheelbase_m, 0.04 * float(max(extent)), 0.3)
        self.ego_size_m = (length_m, 0.5 * length_m)
        self.ego_ahead_m = 0.5 * vehicle.wheelbase_m  # rear axle to the box centre [m]
        (self.trail,) = ax.plot([], [], color=EGO_COLOUR, lw=1.5, zorder=3, label="trajectory")
        self.ego = Polygon(np.zeros((4, 2)), closed=True, color=EGO_COLOUR, zorder=7, label="ego")
        ax.add_patch(self.ego)
        self.traffic = PolyCollection([], facecolors=TRAFFIC_COLOUR, zorder=6, label="traffic")
        ax.add_collection(self.traffic)
        (self.aim,) = ax.plot([], [], "o", color="C2", mec="k", ms=6, zorder=8, label="aim point")
        self.clock = ax.text(0.02, 0.97, "", transform=ax.transAxes, va="top", family="monospace")
        self.moving = (self.trail, self.traffic, self.ego, self.aim, self.clock)
        for artist in self.moving:
            artist.set_animated(True)
        self.figure.suptitle(title)
        low, high = path.points.min(axis=0), path.points.max(axis=0)
        fit_view(ax, low - 1.0, high + 1.0, FRAME_RATIO)
        if self.follow:  # no ticks to lay out anew each frame: a scale bar instead
            ax.set_xticks([])
            ax.set_yticks([])
            ax.add_artist(AnchoredSizeBar(ax.transData, 10.0, "10 m", "lower left", frameon=False))
        else:
            ax.set_xlabel("x [m]")
            ax.set_ylabel("y [m]")
        self.legend: Any = None
        self._background: Any = None
        self._relegend()
        self.canvas.draw()
        self.figure.set_layout_engine("none")  # keep the first frame's layout
        self.xy: list[tuple[float, float]] = []
        self._aim_label = ""

    def frame(
        self, obs: Observation, command: Command | None, vehicles: tuple[VehicleBox, ...]
    ) -> np.ndarray:
        """The RGB image (H x W x 3, uint8) of the scene at `obs`."""
        self._update(obs, command, vehicles)
        if self._background is None:
            self.ax.set_visible(not self.follow)  # a following view draws its map each frame
            self.canvas.draw()
            self._background = self.canvas.copy_from_bbox(self.figure.bbox)
            self.ax.set_visible(True)
        self.canvas.restore_region(self._background)
        if self.follow:
            self.ax.draw(self.canvas.get_renderer())  # skips the moving (animated) artists
        for artist in self.moving:
            self.ax.draw_artist(artist)
        return np.asarray(self.canvas.buffer_rgba())[..., :3].copy()

    def _relegend(self) -> None:
        """The figure's legend below the map, from the map's labelled artists."""
        if self.legend is not None:
            self.legend.remove()
        handles, labels = self.ax.get_legend_handles_labels()
        self.legend = self.figure.legend(
            handles, labels, loc="outside lower center", ncols=4, fontsize=8, frameon=False
        )
        self._background = None

    def _update(
        self, obs: Observation, command: Command | None, vehicles: tuple[VehicleBox, ...]
    ) -> None:
        pose, state = obs.state.pose, obs.state
        self.xy.append((pose.x_m, pose.y_m))
        trail = np.asarray(self.xy)
        self.trail.set_data(trail[:, 0], trail[:, 1])
        ego = next((box for box in vehicles if box.ego), None)
        if ego is None:
            cx, cy = pose.to_world(self.ego_ahead_m, 0.0)
            ego = VehicleBox(cx, cy, pose.yaw_rad, *self.ego_size_m, ego=True)
        self.ego.set_xy(box_corners(ego))
        self.traffic.set_verts([box_corners(box) for box in vehicles if not box.ego])
        wanted = ""
        if command is not None:
            aim = command.diagnostics
            if math.isfinite(aim.lookahead_x_m):
                self.aim.set_data([aim.lookahead_x_m], [aim.lookahead_y_m])
                self._label_aim(math.isfinite(aim.lookahead_m))
            wanted = f" (cmd {command.speed_mps:6.2f})"
        self.clock.set_text(f"t = {state.time_s:7.2f} s   v = {state.speed_mps:6.2f} m/s{wanted}")
        if self.follow:
            half = np.array([0.5, 0.5 * FRAME_RATIO]) * FOLLOW_WINDOW_M
            centre = np.array([pose.x_m, pose.y_m])
            fit_view(self.ax, centre - half, centre + half, FRAME_RATIO, pad=0.0)

    def _label_aim(self, lookahead: bool) -> None:
        """Name the aim point for what it is, and (re)draw the legend once it is known."""
        label = "lookahead point" if lookahead else "reference point"
        if label != self._aim_label:
            self._aim_label = label
            self.aim.set_label(label)
            self._relegend()


class RecordingBackend:
    """A backend that records the episode it runs to a GIF or MP4 drawn with matplotlib."""

    def __init__(
        self, backend: Backend, path: FilePath, title: str, max_fps: float = DEFAULT_MAX_FPS
    ) -> None:
        self.inner = backend
        self.path = check_record_file(path)
        self.title = title
        self.max_fps = max_fps
        self.Scenario = backend.Scenario
        self._writer: FrameWriter | None = None
        self._drawer: SceneDrawer | None = None
        self._ticks = 0

    @property
    def vehicle(self) -> VehicleSpec:
        """The wrapped backend's vehicle."""
        return self.inner.vehicle

    @property
    def dt_s(self) -> float:
        """The wrapped backend's control period [s]."""
        return self.inner.dt_s

    def reset(self, scenario: ScenarioConfig, seed: int) -> Observation:
        """Start the wrapped episode and draw its first frame."""
        self._finish()
        obs = self.inner.reset(scenario, seed)
        scenery = self.inner.scenery() if isinstance(self.inner, HasScenery) else None
        self._drawer = SceneDrawer(obs.path, self.inner.vehicle, scenery, self.title)
        self._writer = FrameWriter(self.path, self.inner.dt_s, self.max_fps)
        self._ticks = 0
        self._draw(obs, None)
        return obs

    def step(self, command: Command) -> Observation:
        """Step the wrapped backend; draw the frame if it is due; finish the file at the end."""
        obs = self.inner.step(command)
        self._ticks += 1
        if self._writer is not None and self._writer.due(self._ticks):
            self._draw(obs, command)
        if obs.status is not None:
            self._finish()
        return obs

    def close(self) -> None:
        """Finish the file and close the wrapped backend."""
        self._finish()
        self.inner.close()

    def _draw(self, obs: Observation, command: Command | None) -> None:
        assert self._drawer is not None and self._writer is not None
        vehicles = self.inner.vehicles() if isinstance(self.inner, HasVehicles) else ()
        self._writer.append(self._drawer.frame(obs, command, vehicles))

    def _finish(self) -> None:
        if self._writer is not None:
            self._writer.close()
            self._writer = None
