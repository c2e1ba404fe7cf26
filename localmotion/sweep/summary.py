"""Per controller x scenario statistics over seeds, the best per column, and a ranking.

Tracking metrics are averaged over the episodes that did not fail (status 'error'); the goal
rate counts every episode. Spread is the sample standard deviation (0 for one episode).
"""

from __future__ import annotations

import csv
import math
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path as FilePath
from typing import Any

import numpy as np

from localmotion.sweep.episodes import Record


@dataclass(frozen=True)
class Column:
    """A summary column: where its per-episode value comes from and which way is better."""

    name: str  # identifier, used in CSV headers and `compare`
    title: str  # table header
    short: str  # narrow header for the terminal
    lower_is_better: bool


COLUMNS: tuple[Column, ...] = (
    Column("rms_cross_track_m", "RMS cross-track [m]", "RMS xte m", True),
    Column("max_cross_track_m", "max cross-track [m]", "max xte m", True),
    Column("rms_heading_error_rad", "RMS heading err [rad]", "head rad", True),
    Column("goal_rate", "goal rate", "goal", False),
    Column("time_to_goal_s", "time to goal [s]", "t goal s", True),
    Column("rms_steer_rate_radps", "RMS steer rate [rad/s]", "steer rad/s", True),
    Column("collisions", "collisions", "coll", True),
    Column("compute_us_per_tick", "compute/tick [µs]", "µs/tick", True),
)
COLUMN_NAMES = tuple(column.name for column in COLUMNS)


def episode_value(record: Record, column: str) -> float:
    """One episode's value of a summary column (NaN where it does not apply)."""
    if column == "goal_rate":
        return 1.0 if record["status"] == "goal" else 0.0
    if record["status"] == "error" or not record.get("metrics"):
        return math.nan
    if column == "compute_us_per_tick":
        value = (record.get("timing") or {}).get("mean_compute_us")
    else:
        value = record["metrics"].get(column)
    return math.nan if value is None else float(value)


@dataclass(frozen=True)
class Stat:
    """Mean and spread of a column over the seeds of one controller x scenario."""

    mean: float  # NaN when no episode has a value
    std: float
    count: int  # episodes with a value


def _stat(values: Iterable[float]) -> Stat:
    finite = np.array([v for v in values if math.isfinite(v)], dtype=float)
    if not finite.size:
        return Stat(math.nan, math.nan, 0)
    std = float(np.std(finite, ddof=1)) if finite.size > 1 else 0.0
    return Stat(float(np.mean(finite)), std, int(finite.size))


@dataclass(frozen=True)
class Cell:
    """One controller on one scenario: statistics per column, failures, and best marks."""

    controller: str
    scenario: str
    episodes: int
    failed: int
    stats: dict[str, Stat]
    best: frozenset[str]  # columns in which this controller is the best on this scenario
    rank: int  # 1 = best on this scenario


def _sort_key(cell_stats: dict[str, Stat]) -> tuple[float, float]:
    goal = cell_stats["goal_rate"].mean
    rms = cell_stats["rms_cross_track_m"].mean
    return (-goal if math.isfinite(goal) else 0.0, rms if math.isfinite(rms) else math.inf)


def summarize(records: list[Record], controllers: list[str], scenarios: list[str]) -> list[Cell]:
    """Cells for every controller x scenario that has records, grouped by scenario and ranked
    by goal rate, then RMS cross-track error; best marks compare controllers per scenario."""
    cells: list[Cell] = []
    for scenario in scenarios:
        groups: dict[str, list[Record]] = {}
        for record in records:
            if record["scenario_label"] == scenario:
                groups.setdefault(record["controller_label"], []).append(record)
        present = [c for c in controllers if c in groups]
        stats = {
            c: {col: _stat(episode_value(r, col) for r in groups[c]) for col in COLUMN_NAMES}
            for c in present
        }
        best = {c: set[str]() for c in present}
        for column in COLUMNS:
            means = {c: stats[c][column.name].mean for c in present}
            finite = [m for m in means.values() if math.isfinite(m)]
            if len(finite) < 2:
                continue
            target = min(finite) if column.lower_is_better else max(finite)
            if min(finite) == max(finite):
                continue  # a tie across the board marks nobody
            for c, mean in means.items():
                if mean == target:
                    best[c].add(column.name)
        ranked = sorted(present, key=lambda c: _sort_key(stats[c]))
        for c in present:
            cells.append(
                Cell(
                    controller=c,
                    scenario=scenario,
                    episodes=len(groups[c]),
                    failed=sum(1 for r in groups[c] if r["status"] == "error"),
                    stats=stats[c],
                    best=frozenset(best[c]),
                    rank=ranked.index(c) + 1,
                )
            )
    return cells


MISSING = "–"  # a value that does not apply or was not reached (no time to goal)


def format_value(value: float, digits: int = 4) -> str:
    """One value with `digits` significant digits, or `MISSING`."""
    return f"{value:.{digits}g}" if math.isfinite(value) else MISSING


def format_stat(stat: Stat, digits: int = 4) -> str:
    """`mean ± std` with `digits` significant digits (2 for the spread), or `MISSING`."""
    if not math.isfinite(stat.mean):
        return MISSING
    return f"{format_value(stat.mean, digits)} ± {stat.std:.2g}"


def table_rows(cells: list[Cell]) -> list[dict[str, Any]]:
    """One flat row per cell: labels, counts, rank and `<column>_mean` / `<column>_std`."""
    rows = []
    for cell in cells:
        row: dict[str, Any] = {
            "scenario": cell.scenario,
            "controller": cell.controller,
            "rank": cell.rank,
            "episodes": cell.episodes,
            "failed": cell.failed,
        }
        for name in COLUMN_NAMES:
            stat = cell.stats[name]
            row[f"{name}_mean"] = stat.mean if math.isfinite(stat.mean) else None
            row[f"{name}_std"] = stat.std if math.isfinite(stat.std) else None
        row["best"] = " ".join(sorted(cell.best))
        rows.append(row)
    return rows


def write_csv(cells: list[Cell], file: FilePath) -> FilePath:
    """`summary.csv`: `table_rows`, empty where a value does not apply."""
    rows = table_rows(cells)
    with file.open("w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(rows[0]) if rows else ["scenario"])
        writer.writeheader()
        for row in rows:
            writer.writerow(
                {
                    k: "" if v is None else repr(v) if isinstance(v, float) else v
                    for k, v in row.items()
                }
            )
    return file


def markdown_table(cells: list[Cell]) -> str:
    """The summary as a Markdown table per scenario, best per column in bold."""
    lines: list[str] = []
    for scenario in dict.fromkeys(cell.scenario for cell in cells):
        lines += [f"### {scenario}", ""]
        header = ["rank", "controller", "episodes", *(c.title for c in COLUMNS)]
        lines.append("| " + " | ".join(header) + " |")
        lines.append("|" + "|".join(["---"] * 3 + ["---:"] * len(COLUMNS)) + "|")
        for cell in sorted((c for c in cells if c.scenario == scenario), key=lambda c: c.rank):
            values = [
                f"**{format_stat(cell.stats[c.name])}**"
                if c.name in cell.best
                else format_stat(cell.stats[c.name])
                for c in COLUMNS
            ]
            failed = f" ({cell.failed} failed)" if cell.failed else ""
            lines.append(
                "| "
                + " | ".join([str(cell.rank), cell.controller, f"{cell.episodes}{failed}", *values])
                + " |"
            )
        lines.append("")
    return "\n".join(lines)
