"""The summary as text: numbers, `summary.csv` and the Markdown tables of the report."""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path as FilePath
from typing import Any

from localmotion.interfaces import Status
from localmotion.sweep.summary import (
    COLUMNS,
    MAIN_METRICS,
    MISSING,
    Cell,
    Column,
    Stat,
    format_value,
)

# Columns of the Markdown tables (the CSV has them all).
REPORT_COLUMNS: tuple[str, ...] = (
    *MAIN_METRICS,
    "rms_lateral_accel_mps2",
    "rms_lateral_jerk_mps3",
    "mean_speed_mps",
    "compute_us_per_tick",
)


def format_stat(stat: Stat) -> str:
    """`mean ± std`, or MISSING without values."""
    if not math.isfinite(stat.mean):
        return MISSING
    return f"{format_value(stat.mean)} ± {format_value(stat.std, 2)}"


def goal_text(cell: Cell) -> str:
    """Goals out of episodes, e.g. `2/3`."""
    return f"{cell.goals}/{cell.episodes}"


def rank_text(cell: Cell) -> str:
    """The rank, `=` after it when shared (a tie) and `*` when made from one seed; MISSING
    for a controller that never reached the goal."""
    if cell.rank is None:
        return MISSING
    return f"{cell.rank}{'=' * cell.tied}{'*' * cell.single_seed}"


def columns(names: tuple[str, ...]) -> list[Column]:
    """The columns called `names`, in that order."""
    by_name = {column.name: column for column in COLUMNS}
    return [by_name[name] for name in names]


def table_rows(cells: list[Cell]) -> list[dict[str, Any]]:
    """One flat row per cell: labels, rank, episodes per status and `<column>_mean` /
    `<column>_std`."""
    rows = []
    for cell in cells:
        row: dict[str, Any] = {
            "scenario": cell.scenario,
            "controller": cell.controller,
            "rank": cell.rank,
            "episodes": cell.episodes,
        }
        row.update({status.value: cell.statuses.get(status.value, 0) for status in Status})
        for column in COLUMNS:
            stat = cell.stats[column.name]
            row[f"{column.name}_mean"] = stat.mean if math.isfinite(stat.mean) else None
            row[f"{column.name}_std"] = stat.std if math.isfinite(stat.std) else None
        row["best"] = " ".join(sorted(cell.best))
        rows.append(row)
    return rows


def csv_text(rows: list[dict[str, Any]], line_end: str = "\r\n") -> str:
    """`rows` as CSV under a header of their keys: empty where a value is None, floats at
    full precision."""
    handle = io.StringIO()
    fields = list(rows[0]) if rows else ["scenario"]
    writer = csv.DictWriter(handle, fieldnames=fields, lineterminator=line_end)
    writer.writeheader()
    for row in rows:
        writer.writerow(
            {k: "" if v is None else repr(v) if isinstance(v, float) else v for k, v in row.items()}
        )
    return handle.getvalue()


def write_csv(cells: list[Cell], file: FilePath) -> FilePath:
    """`summary.csv`: `table_rows`, empty where a value does not apply."""
    file.write_text(csv_text(table_rows(cells)), newline="")
    return file


def markdown_table(cells: list[Cell]) -> str:
    """The summary as a Markdown table per scenario, best per column in bold."""
    shown = columns(REPORT_COLUMNS)
    lines: list[str] = []
    for scenario in dict.fromkeys(cell.scenario for cell in cells):
        lines += [f"### {scenario}", ""]
        header = ["rank", "controller", "goal", *(c.title for c in shown)]
        lines.append("| " + " | ".join(header) + " |")
        lines.append("|" + "|".join(["---:", "---", "---:"] + ["---:"] * len(shown)) + "|")
        for cell in (c for c in cells if c.scenario == scenario):
            values = [
                f"**{format_stat(cell.stats[c.name])}**"
                if c.name in cell.best
                else format_stat(cell.stats[c.name])
                for c in shown
            ]
            lines.append(
                "| "
                + " | ".join([rank_text(cell), cell.controller, goal_text(cell), *values])
                + " |"
            )
        lines.append("")
    return "\n".join(lines)
