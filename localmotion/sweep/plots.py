"""Benchmark figures (PNG): trajectories and error along arclength per scenario, and a
metric-by-controller chart, drawn from the decimated trajectories stored in the records."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path as FilePath

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure  # no pyplot: no GUI backend, no global figure state

from localmotion.sweep.episodes import Record
from localmotion.sweep.summary import COLUMNS, Cell

CHART_COLUMNS = ("rms_cross_track_m", "max_cross_track_m", "goal_rate", "compute_us_per_tick")


def file_slug(label: str) -> str:
    """A label made safe for a file name."""
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", label).strip("_") or "scenario"


def _array(values: list[float | None]) -> np.ndarray:
    return np.array([math.nan if v is None else v for v in values], dtype=float)


def plot_scenario(
    records: list[Record], scenario: str, controllers: list[str], file: FilePath
) -> FilePath:
    """Trajectories of every controller and seed over the reference path (left) and the
    cross-track error along arclength (right), one colour per controller."""
    fig = Figure(figsize=(13, 5), layout="constrained")
    ax_xy, ax_err = fig.subplots(1, 2, gridspec_kw={"width_ratios": [1.2, 1]})
    mine = [r for r in records if r["scenario_label"] == scenario]
    _draw_reference_paths(ax_xy, mine)
    for index, controller in enumerate(controllers):
        color = f"C{index % 10}"
        runs = [r for r in mine if r["controller_label"] == controller and r.get("trajectory")]
        for k, record in enumerate(runs):
            traj = record["trajectory"]
            label = controller if k == 0 else None
            ax_xy.plot(
                _array(traj["x_m"]),
                _array(traj["y_m"]),
                color=color,
                lw=1.2,
                alpha=0.8,
                label=label,
                zorder=2,
            )
            ax_err.plot(
                _array(traj["s_m"]),
                _array(traj["cross_track_m"]),
                color=color,
                lw=1.0,
                alpha=0.8,
                label=label,
            )
    if not any(r.get("trajectory") for r in mine):
        for ax in (ax_xy, ax_err):
            ax.text(
                0.5, 0.5, "no episode produced a trajectory", ha="center", transform=ax.transAxes
            )
    ax_xy.set_aspect("equal", adjustable="datalim")
    ax_xy.set_xlabel("x [m]")
    ax_xy.set_ylabel("y [m]")
    ax_xy.set_title(f"{scenario}: trajectories (all seeds)")
    ax_err.axhline(0.0, color="0.5", lw=0.8)
    ax_err.set_xlabel("arclength along path [m]")
    ax_err.set_ylabel("cross-track error [m] (+ left)")
    ax_err.set_title(f"{scenario}: cross-track error along the path")
    ax_err.grid(True, alpha=0.3)
    for ax in (ax_xy, ax_err):
        if ax.get_legend_handles_labels()[1]:
            ax.legend(loc="best", fontsize=8)
    fig.savefig(file, dpi=100)
    return file


def _draw_reference_paths(ax: Axes, records: list[Record]) -> None:
    """Each distinct reference path of `records` and its goal (seeds may change the path, e.g.
    another start lane), drawn once."""
    paths = {json.dumps(r["path"]): r["path"] for r in records if r.get("path")}
    for k, path in enumerate(paths.values()):
        first = k == 0
        ax.plot(
            path["x_m"],
            path["y_m"],
            color="0.75",
            lw=4,
            zorder=1,
            label="reference path" if first else None,
        )
        ax.plot(
            path["x_m"][-1:],
            path["y_m"][-1:],
            "*",
            color="k",
            ms=10,
            label="goal" if first else None,
        )


def plot_metrics(
    cells: list[Cell], controllers: list[str], scenarios: list[str], file: FilePath
) -> FilePath:
    """Grouped bars (mean, with the spread over seeds as error bars) of the main metrics:
    one panel per metric, one group per scenario, one bar per controller."""
    titles = {c.name: c.title for c in COLUMNS}
    fig = Figure(
        figsize=(max(7.0, 1.6 * len(scenarios) + 3), 3.0 * len(CHART_COLUMNS)),
        layout="constrained",
    )
    axes = fig.subplots(len(CHART_COLUMNS), 1, squeeze=False)
    width = 0.8 / max(1, len(controllers))
    positions = np.arange(len(scenarios))
    by_key = {(c.controller, c.scenario): c for c in cells}
    for ax, column in zip(axes[:, 0], CHART_COLUMNS, strict=True):
        for index, controller in enumerate(controllers):
            stats = [by_key.get((controller, s)) for s in scenarios]
            means = [c.stats[column].mean if c else math.nan for c in stats]
            stds = [c.stats[column].std if c else math.nan for c in stats]
            ax.bar(
                positions + (index - (len(controllers) - 1) / 2) * width,
                means,
                width,
                yerr=stds,
                capsize=2,
                color=f"C{index % 10}",
                label=controller,
            )
        ax.set_xticks(positions, scenarios)
        ax.set_ylabel(titles[column])
        ax.grid(True, axis="y", alpha=0.3)
    axes[0, 0].legend(loc="best", fontsize=8, ncols=min(3, len(controllers)))
    axes[0, 0].set_title("metrics by controller (mean ± std over seeds)")
    fig.savefig(file, dpi=100)
    return file
