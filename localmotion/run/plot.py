"""The episode figure: the map beside four time panels that share one time axis.

- **map**: the road when the backend describes it (lanes and junctions), the reference path
  and its cusps, the trajectory (stretches driven in reverse dashed), a sample of the points the
  controller aimed at (named for what they are), stops with their length, events, start, goal;
- **tracking error**: cross-track error [m] and heading error [rad] over time;
- **steering**: the commanded curvature [1/m] and, for bicycle models, the wheel angle [rad];
- **speed**: commanded and actual speed [m/s] (and the lanes' limit where a backend logs it);
- **lookahead**: the lookahead distance the controller used [m].

Stops and reversing are shaded on every time panel; events are vertical lines.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path as FilePath

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from localmotion.interfaces.scene import Scenery
from localmotion.run.drawing import draw_path, draw_scenery, fit_view
from localmotion.run.episode import EpisodeResult
from localmotion.run.timeline import (
    Interval,
    direction_changes,
    finite_fraction,
    reference_point_label,
    reversing,
    stops,
    why_stopped,
)

PANELS = ("map", "tracking error", "steering", "speed", "lookahead")
AIM_MARKERS = 40  # aim points drawn per episode
DPI = 100
STOP_COLOUR = "C3"
REVERSE_COLOUR = "C1"
# Logged speed bounds drawn on the speed panel, where a backend logs them: (column, label, style).
SPEED_BOUNDS = (
    ("speed_limit_mps", "speed limit", ":"),
    ("speed_bound_mps", "traffic bound (leader, stops)", "-."),
)
WIDE_MAP_ASPECT = 0.45  # a map flatter than this (height / width) goes above the panels


@dataclass(frozen=True)
class Marks:
    """The episode's stops, reversing stretches and direction changes (ticks)."""

    stops: list[Interval]
    reversing: list[Interval]
    changes: list[int]


def episode_figure(result: EpisodeResult, title: str, scenery: Scenery | None = None) -> Figure:
    """The figure of one episode; each panel's `Axes.get_label()` is its name in `PANELS`."""
    cols = result.log.columns()
    t = cols["time_s"]
    marks = Marks(
        stops(t, cols["speed_mps"]),
        reversing(t, cols["speed_mps"]),
        direction_changes(cols["speed_mps"]),
    )
    low, high = _map_box(result, cols)
    fig, ax_map, panels, ratio = _layout(float((high - low)[1] / max((high - low)[0], 1e-6)))
    _draw_map(ax_map, result, cols, marks, scenery, title)
    fit_view(ax_map, low, high, ratio)
    _draw_errors(panels[0], cols)
    _draw_steering(panels[1], cols)
    _draw_speed(panels[2], cols)
    _draw_lookahead(panels[3], cols)
    for ax in panels:
        _shade(ax, t, marks, result.log.events)
        ax.grid(True, alpha=0.3)
    return fig


def _layout(aspect: float) -> tuple[Figure, Axes, list[Axes], float]:
    """The figure, its map, its time panels and the map's height/width ratio.

    A map about as tall as it is wide sits beside the four time panels; a flat one spans the
    top, above the panels in two columns.
    """
    if aspect >= WIDE_MAP_ASPECT:
        fig = Figure(figsize=(15, 8.5), layout="constrained")
        grid = fig.add_gridspec(4, 2, width_ratios=(1.15, 1))
        cells, ratio = [grid[row, 1] for row in range(4)], 8.0 / 7.5
        ax_map = fig.add_subplot(grid[:, 0], label="map")
    else:
        map_in = min(max(14.0 * aspect, 2.5), 5.0)
        fig = Figure(figsize=(15, map_in + 5.8), layout="constrained")
        grid = fig.add_gridspec(3, 2, height_ratios=(map_in, 2.9, 2.9))
        cells, ratio = [grid[1, 0], grid[1, 1], grid[2, 0], grid[2, 1]], map_in / 14.0
        ax_map = fig.add_subplot(grid[0, :], label="map")
    first = fig.add_subplot(cells[0], label=PANELS[1])
    panels = [first] + [
        fig.add_subplot(cell, sharex=first, label=name)
        for cell, name in zip(cells[1:], PANELS[2:], strict=True)
    ]
    bottom = panels[-2:] if aspect < WIDE_MAP_ASPECT else panels[-1:]
    for ax in panels:
        if ax in bottom:
            ax.set_xlabel("time [s]")
        else:
            ax.tick_params(labelbottom=False)
    return fig, ax_map, panels, ratio


def plot_episode(
    result: EpisodeResult, file: FilePath, title: str, scenery: Scenery | None = None
) -> FilePath:
    """Write the episode figure of `result` to `file` (PNG)."""
    fig = episode_figure(result, title, scenery)
    FigureCanvasAgg(fig)
    file.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(file, dpi=DPI)
    return file


def _draw_map(
    ax: Axes,
    result: EpisodeResult,
    cols: dict[str, np.ndarray],
    marks: Marks,
    scenery: Scenery | None,
    title: str,
) -> None:
    draw_scenery(ax, scenery)
    draw_path(ax, result.path)
    x, y = cols["x_m"], cols["y_m"]
    _draw_trajectory(ax, x, y, marks.reversing)
    look = np.flatnonzero(np.isfinite(cols["lookahead_x_m"]))
    if look.size:
        sample = look[:: max(1, look.size // AIM_MARKERS)]
        label = reference_point_label(cols["lookahead_m"])
        ax.scatter(
            cols["lookahead_x_m"][sample],
            cols["lookahead_y_m"][sample],
            s=12,
            color="C2",
            label=label,
            zorder=4,
        )
    _mark_stops(ax, cols, marks.stops)
    _mark_events(ax, cols, result.log.events)
    ax.plot(x[:1], y[:1], "o", color="C0", ms=7, label="start", zorder=5)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    m = result.metrics
    ax.set_title(
        f"{title}\nstatus {m['status']}, RMS cross-track {m['rms_cross_track_m']:.3f} m, "
        f"max {m['max_cross_track_m']:.3f} m"
    )
    ax.legend(loc="best", fontsize=8)


def _draw_trajectory(ax: Axes, x: np.ndarray, y: np.ndarray, back: list[Interval]) -> None:
    ax.plot(x, y, color="C0", lw=1.6, label="trajectory", zorder=3)
    for k, stretch in enumerate(back):
        part = slice(stretch.first, stretch.last + 2)
        ax.plot(
            x[part],
            y[part],
            color=REVERSE_COLOUR,
            lw=2.0,
            ls="--",
            zorder=3,
            label="driven in reverse" if k == 0 else None,
        )


def _mark_stops(ax: Axes, cols: dict[str, np.ndarray], found: list[Interval]) -> None:
    x, y = cols["x_m"], cols["y_m"]
    for k, stop in enumerate(found):
        reason = why_stopped(cols, stop)
        ax.plot(
            x[stop.first],
            y[stop.first],
            "8",
            color=STOP_COLOUR,
            ms=9,
            zorder=6,
            label="stop (standing ≥ 1 s)" if k == 0 else None,
        )
        ax.annotate(
            f"{stop.duration_s:.0f} s" + (f", {reason}" if reason else ""),
            (x[stop.first], y[stop.first]),
            xytext=(6, 6),
            textcoords="offset points",
            fontsize=8,
            color=STOP_COLOUR,
        )


def _mark_events(ax: Axes, cols: dict[str, np.ndarray], events: list[tuple[float, str]]) -> None:
    shown = [(t, name) for t, name in events if name not in ("goal", "time_limit")]
    for k, (time_s, name) in enumerate(shown):
        tick = min(int(np.searchsorted(cols["time_s"], time_s)), len(cols["time_s"]) - 1)
        ax.plot(
            cols["x_m"][tick],
            cols["y_m"][tick],
            "x",
            color="k",
            ms=9,
            mew=2,
            zorder=6,
            label="event" if k == 0 else None,
        )
        ax.annotate(
            name,
            (cols["x_m"][tick], cols["y_m"][tick]),
            xytext=(6, -10),
            textcoords="offset points",
            fontsize=8,
        )


def _map_box(result: EpisodeResult, cols: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Corners of the box around the path and the trajectory (not the whole road network)."""
    pts = np.vstack([result.path.points, np.column_stack([cols["x_m"], cols["y_m"]])])
    pts = pts[np.all(np.isfinite(pts), axis=1)]
    return pts.min(axis=0) - 1.0, pts.max(axis=0) + 1.0


def _draw_errors(ax: Axes, cols: dict[str, np.ndarray]) -> None:
    t = cols["time_s"]
    ax.plot(t, cols["cross_track_m"], color="C3", label="cross-track [m] (+ left)")
    ax.axhline(0.0, color="0.5", lw=0.8)
    ax.set_ylabel("cross-track [m]")
    twin = ax.twinx()
    twin.plot(t, cols["heading_error_rad"], color="C4", lw=1.0, label="heading error [rad]")
    twin.set_ylabel("heading error [rad]")
    _legend(ax, twin)
    ax.set_title("tracking error: cross-track and heading", fontsize=10)


def _draw_steering(ax: Axes, cols: dict[str, np.ndarray]) -> None:
    t = cols["time_s"]
    ax.plot(t, cols["cmd_curvature_1pm"], color="C0", lw=1.0, label="curvature command [1/m]")
    ax.set_ylabel("curvature [1/m]")
    if np.any(cols["steer_rad"] != 0.0):
        twin = ax.twinx()
        twin.plot(t, cols["steer_rad"], color="C1", lw=1.0, label="wheel angle δ [rad]")
        twin.set_ylabel("wheel angle [rad]")
        _legend(ax, twin)
    else:
        ax.legend(loc="upper right", fontsize=8)
    ax.set_title("steering: curvature command and wheel angle", fontsize=10)


def _draw_speed(ax: Axes, cols: dict[str, np.ndarray]) -> None:
    t = cols["time_s"]
    ax.plot(t, cols["speed_mps"], color="C0", label="actual")
    ax.plot(t, cols["cmd_speed_mps"], color="C1", ls="--", lw=1.0, label="commanded")
    for name, label, style in SPEED_BOUNDS:
        values = cols.get(name)
        if values is not None and finite_fraction(values) > 0.0:
            ax.plot(t, values, color="0.45", ls=style, lw=1.0, label=label)
    ax.axhline(0.0, color="0.5", lw=0.8)
    ax.set_ylabel("speed [m/s]")
    ax.legend(loc="upper right", fontsize=8)
    ax.set_title("speed: commanded and actual", fontsize=10)


def _draw_lookahead(ax: Axes, cols: dict[str, np.ndarray]) -> None:
    lookahead = cols["lookahead_m"]
    if finite_fraction(lookahead) > 0.0:
        ax.plot(cols["time_s"], lookahead, color="C2", label="lookahead distance")
    else:
        ax.text(
            0.5,
            0.5,
            "this controller reports no lookahead distance",
            transform=ax.transAxes,
            ha="center",
            va="center",
            color="0.4",
        )
    ax.set_ylabel("lookahead [m]")
    ax.set_title("lookahead distance", fontsize=10)


def _shade(ax: Axes, t: np.ndarray, marks: Marks, events: list[tuple[float, str]]) -> None:
    """Stops and reversing as bands, direction changes and events as vertical lines."""
    for stop in marks.stops:
        ax.axvspan(stop.start_s, stop.end_s, color=STOP_COLOUR, alpha=0.12, lw=0)
    for stretch in marks.reversing:
        ax.axvspan(stretch.start_s, stretch.end_s, color=REVERSE_COLOUR, alpha=0.12, lw=0)
    for tick in marks.changes:
        ax.axvline(t[tick], color="C4", ls=":", lw=1.0)
    for time_s, name in events:
        if name not in ("goal", "time_limit"):
            ax.axvline(time_s, color="k", lw=0.8)


def _legend(ax: Axes, twin: Axes) -> None:
    handles, labels = ax.get_legend_handles_labels()
    more, more_labels = twin.get_legend_handles_labels()
    ax.legend(handles + more, labels + more_labels, loc="upper right", fontsize=8)
