"""Benchmark figures (PNG), drawn from aggregates so their cost does not grow with the number
of episodes: per scenario the trajectory of one episode per controller (from its trace) and
the cross-track profile along the path (mean ± spread over the episodes); the main metrics as
bars; and the error-vs-smoothness plane with its Pareto front, every point labelled. A figure
draws every controller that failed an episode, and the best ranked up to MAX_DRAWN in all;
"± std" appears only where there are several seeds. Each figure is one picklable call (the
report may draw them on the executor's workers); matplotlib is imported by the drawing
functions only."""

from __future__ import annotations

import hashlib
import math
import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path as FilePath
from typing import Any

import numpy as np

from localmotion.sweep.episodes import PROFILE_BINS, Record
from localmotion.sweep.summary import (
    ERROR_METRIC,
    TITLES,
    Cell,
    pareto_fronts,
    smoothness_metric,
)
from localmotion.sweep.tables import rank_text

MAX_DRAWN = 8  # controllers drawn per figure, best ranked first
SLUG_CHARS = 80  # of a label kept in a file name
CHART_COLUMNS = ("rms_cross_track_m", "rms_steer_rate_radps", "steer_rate_reversals_per_s")


def file_slug(label: str) -> str:
    """A label made safe for a file name; one that had to change ends in a hash of the label,
    so that two labels never share a file ('a b' and 'a/b' both become 'a_b')."""
    slug = re.sub(r"[^A-Za-z0-9_.-]+", "_", label).strip("_")[:SLUG_CHARS] or "scenario"
    if slug == label:
        return slug
    return f"{slug}-{hashlib.sha256(label.encode()).hexdigest()[:8]}"


@dataclass
class _Profile:
    total: np.ndarray = field(default_factory=lambda: np.zeros(PROFILE_BINS))
    squares: np.ndarray = field(default_factory=lambda: np.zeros(PROFILE_BINS))
    count: np.ndarray = field(default_factory=lambda: np.zeros(PROFILE_BINS))
    first: tuple[int, str] | None = None  # (seed, key) of the episode with the lowest seed


class FigureData:
    """What the figures need, accumulated one record at a time: per controller x scenario the
    cross-track profile's sums and the key of its lowest-seed episode."""

    def __init__(self) -> None:
        self._cells: dict[tuple[str, str], _Profile] = {}

    def add(self, record: Record) -> None:
        """Count one episode's record."""
        key = (str(record["scenario_label"]), str(record["controller_label"]))
        cell = self._cells.setdefault(key, _Profile())
        seed = int(record["seed"])
        if cell.first is None or seed < cell.first[0]:
            cell.first = (seed, str(record["key"]))
        profile = record.get("profile")
        if profile:
            values = np.array([math.nan if v is None else v for v in profile], dtype=float)
            ok = np.isfinite(values)
            cell.total[ok] += values[ok]
            cell.squares[ok] += values[ok] ** 2
            cell.count += ok

    def only(self, scenario: str, controllers: Sequence[str]) -> FigureData:
        """The part of the data for `controllers` on `scenario` (what one figure needs)."""
        part = FigureData()
        part._cells = {
            (scenario, c): self._cells[scenario, c]
            for c in controllers
            if (scenario, c) in self._cells
        }
        return part

    def first_key(self, scenario: str, controller: str) -> str | None:
        """Key of the cell's lowest-seed episode."""
        cell = self._cells.get((scenario, controller))
        return None if cell is None or cell.first is None else cell.first[1]

    def profile(self, scenario: str, controller: str) -> tuple[np.ndarray, np.ndarray]:
        """Mean and standard deviation of the cross-track error per stretch of the path [m]."""
        cell = self._cells.get((scenario, controller), _Profile())
        with np.errstate(invalid="ignore", divide="ignore"):
            mean = cell.total / cell.count
            var = (cell.squares - cell.count * mean**2) / np.maximum(cell.count - 1, 1)
        return mean, np.sqrt(np.maximum(var, 0.0))


def _pick(ranked: Sequence[str], failing: set[str]) -> list[str]:
    """Every failing one of `ranked` (best first) and the best others up to MAX_DRAWN in all,
    in `ranked` order."""
    room = max(0, MAX_DRAWN - len(failing))
    others = [c for c in ranked if c not in failing][:room]
    return [c for c in ranked if c in failing or c in others]


def drawn(cells: Sequence[Cell]) -> list[Cell]:
    """The cells a figure draws (cells come ranked): every one that failed an episode, and the
    best ranked others up to MAX_DRAWN in all."""
    chosen = set(_pick([c.controller for c in cells], {c.controller for c in cells if c.failed}))
    return [c for c in cells if c.controller in chosen]


def _of_more(shown: int, total: int) -> str:
    return f"({shown} of {total} controllers: the failing and the best)" if total > shown else ""


def _spread(cells: Sequence[Cell]) -> str:
    """What a figure's spread shows: "mean ± std over seeds", or "one seed" without any."""
    if any(c.stats[ERROR_METRIC].count > 1 for c in cells):
        return "mean ± std over seeds"
    return "one seed, no spread"


def plot_scenario(
    cells: Sequence[Cell],
    data: FigureData,
    traces: dict[str, dict[str, np.ndarray]],
    colours: dict[str, str],
    file: FilePath,
) -> FilePath:
    """One scenario: the lowest-seed trajectory of each drawn controller over the reference
    path (left) and the cross-track profile along the path, mean ± std over seeds (right)."""
    from matplotlib.figure import Figure  # no pyplot: no GUI backend, no global figure state

    scenario = cells[0].scenario
    shown = drawn(cells)
    fig = Figure(figsize=(13, 5), layout="constrained")
    ax_xy, ax_err = fig.subplots(1, 2, gridspec_kw={"width_ratios": [1.2, 1]})
    paths_drawn: list[np.ndarray] = []
    centres = (np.arange(PROFILE_BINS) + 0.5) * 100.0 / PROFILE_BINS
    for cell in shown:
        colour = colours[cell.controller]
        trace = traces.get(data.first_key(scenario, cell.controller) or "")
        if trace is not None:
            path = np.column_stack([trace["path_x_m"], trace["path_y_m"]])
            if not any(p.shape == path.shape and np.allclose(p, path) for p in paths_drawn):
                first = not paths_drawn
                paths_drawn.append(path)
                ax_xy.plot(*path.T, color="0.75", lw=4, zorder=1, label="reference path" * first)
                ax_xy.plot(*path[-1], "*", color="k", ms=10, label="goal" * first or None)
            ax_xy.plot(trace["x_m"], trace["y_m"], color=colour, lw=1.2, label=cell.controller)
        mean, std = data.profile(scenario, cell.controller)
        ax_err.plot(centres, mean, color=colour, lw=1.2, label=cell.controller)
        if cell.stats[ERROR_METRIC].count > 1:
            ax_err.fill_between(centres, mean - std, mean + std, color=colour, alpha=0.15, lw=0)
    if not paths_drawn:
        ax_xy.text(0.5, 0.5, "no trace recorded", ha="center", transform=ax_xy.transAxes)
    ax_xy.set_aspect("equal", adjustable="datalim")
    ax_xy.set(xlabel="x [m]", ylabel="y [m]")
    ax_xy.set_title(f"{scenario}: lowest-seed trajectory {_of_more(len(shown), len(cells))}")
    ax_err.axhline(0.0, color="0.5", lw=0.8)
    ax_err.set(xlabel="position along the path [% of its length]")
    ax_err.set(ylabel="cross-track error [m] (+ left)", xlim=(0, 100))
    ax_err.set_title(f"{scenario}: cross-track error, {_spread(shown)}")
    ax_err.grid(True, alpha=0.3)
    for ax in (ax_xy, ax_err):
        if ax.get_legend_handles_labels()[1]:
            ax.legend(loc="best", fontsize=8)
    fig.savefig(file, dpi=100)
    return file


def chart_controllers(cells: Sequence[Cell]) -> list[str]:
    """The controllers the bar chart draws, by mean rank over the scenarios: every one that
    failed an episode somewhere, and the best others up to MAX_DRAWN in all."""
    ranks: dict[str, list[float]] = {}
    for cell in cells:
        ranks.setdefault(cell.controller, []).append(math.inf if cell.rank is None else cell.rank)
    order = sorted(ranks, key=lambda c: (float(np.mean(ranks[c])), list(ranks).index(c)))
    return _pick(order, {c.controller for c in cells if c.failed})


def plot_metrics(
    cells: Sequence[Cell], scenarios: list[str], colours: dict[str, str], file: FilePath
) -> FilePath:
    """Grouped bars (mean, spread over seeds as error bars): goal share and the main metrics,
    one panel each, one group per scenario, one bar per drawn controller."""
    from matplotlib.figure import Figure  # no pyplot: no GUI backend, no global figure state

    shown = chart_controllers(cells)
    panels = ("goal", *CHART_COLUMNS)
    fig = Figure(
        figsize=(max(7.0, 1.6 * len(scenarios) + 3), 2.6 * len(panels)), layout="constrained"
    )
    axes = fig.subplots(len(panels), 1, squeeze=False)
    width = 0.8 / max(1, len(shown))
    positions = np.arange(len(scenarios))
    by_key = {(c.controller, c.scenario): c for c in cells}
    for ax, panel in zip(axes[:, 0], panels, strict=True):
        for index, controller in enumerate(shown):
            found = [by_key.get((controller, s)) for s in scenarios]
            if panel == "goal":
                means = [c.goals / c.episodes if c else math.nan for c in found]
                stds = [0.0] * len(found)
            else:
                means = [c.stats[panel].mean if c else math.nan for c in found]
                stds = [
                    c.stats[panel].std if c and c.stats[panel].count > 1 else 0.0 for c in found
                ]
            offset = (index - (len(shown) - 1) / 2) * width
            ax.bar(
                positions + offset,
                means,
                width,
                yerr=stds,
                capsize=2,
                color=colours[controller],
                label=controller,
            )
        ax.set_xticks(positions, scenarios)
        ax.set_ylabel("goal share" if panel == "goal" else TITLES[panel])
        ax.grid(True, axis="y", alpha=0.3)
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", fontsize=8, ncols=2, frameon=False)
    total = len({c.controller for c in cells})
    fig.suptitle(f"metrics by controller, {_spread(cells)}\n{_of_more(len(shown), total)}")
    fig.savefig(file, dpi=100)
    return file


def _coincident(points: dict[str, tuple[float, float]]) -> dict[tuple[float, float], list[str]]:
    """The controllers on each spot (equal at the ranking's 3 significant digits), one label
    for each spot."""
    grouped: dict[tuple[float, float], list[str]] = {}
    for controller, (x, y) in points.items():
        grouped.setdefault((float(f"{x:.3g}"), float(f"{y:.3g}")), []).append(controller)
    return grouped


def _label_points(ax: Any, cells: Sequence[Cell], points: dict[str, tuple[float, float]]) -> None:
    """Every point named with its controllers and ranks; right of the point in the left half
    of the plot, left of it in the right half, so labels stay inside."""
    ranks = {c.controller: rank_text(c) for c in cells}
    xs = [x for x, _ in points.values()]
    middle = (min(xs) + max(xs)) / 2
    for (x, y), names in _coincident(points).items():
        marks = ", ".join(dict.fromkeys(f"#{ranks[n]}" for n in names))
        right = x > middle
        ax.annotate(
            f"{', '.join(names)} ({marks})",
            (x, y),
            fontsize=7,
            xytext=(-3 if right else 3, 3),
            textcoords="offset points",
            ha="right" if right else "left",
        )


def plot_pareto(cells: Sequence[Cell], scenarios: list[str], file: FilePath) -> FilePath:
    """Per scenario, every ranked controller in the plane of RMS cross-track error and
    smoothness, each labelled with its name and rank; the first Pareto front is joined."""
    from matplotlib.figure import Figure  # no pyplot: no GUI backend, no global figure state

    columns = min(3, len(scenarios))
    rows = math.ceil(len(scenarios) / columns)
    fig = Figure(figsize=(4.6 * columns, 3.8 * rows), layout="constrained")
    axes = fig.subplots(rows, columns, squeeze=False)
    for ax, scenario in zip(axes.flat, scenarios, strict=False):
        mine = [c for c in cells if c.scenario == scenario and c.rank is not None]
        smooth = smoothness_metric(c.stats for c in mine) if mine else ERROR_METRIC
        points = {c.controller: (c.stats[ERROR_METRIC].mean, c.stats[smooth].mean) for c in mine}
        fronts = pareto_fronts(points) if points else {}
        front = sorted((p for c, p in points.items() if fronts[c] == 1), key=lambda p: p[0])
        xs, ys = zip(*points.values(), strict=True) if points else ((), ())
        ax.scatter(xs, ys, s=14, color="0.55", label="controller")
        if front:
            ax.plot(*zip(*front, strict=True), "o-", color="C3", ms=5, label="Pareto front")
        if points:
            _label_points(ax, mine, points)
        ax.set(xlabel=TITLES[ERROR_METRIC], ylabel=TITLES.get(smooth, smooth), title=scenario)
        ax.grid(True, alpha=0.3)
        if not mine:
            ax.text(0.5, 0.5, "no controller reached the goal", ha="center", transform=ax.transAxes)
    for ax in axes.flat[len(scenarios) :]:
        ax.set_visible(False)
    fig.suptitle("tracking error vs steering smoothness (lower left is better)")
    fig.savefig(file, dpi=100)
    return file
