"""Terminal tables of the benchmark that fit the console: compact cells, units in headers,
and as many columns as the width allows (the first ones always), so no cell is ever cut."""

from __future__ import annotations

import math
import re
import textwrap
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TypeVar

from rich import box
from rich.console import Console
from rich.table import Table
from rich.text import Text

from localmotion.sweep.compare import CONFIDENCE, ONE_SEED, Change
from localmotion.sweep.summary import MISSING, TITLES, Cell, format_value
from localmotion.sweep.tables import REPORT_COLUMNS, goal_text, rank_text

PADDING = 3  # characters between two columns: a space on each side and a divider
MAX_LABEL = 22  # a wrapping column gets its full width up to this; beyond, it wraps
MAX_WORD = 40  # a wrapping column is as wide as its longest word up to this; beyond, it folds
HEADER_WIDTH = 7  # a number column is at least this wide (or as its header), so headers wrap less
# Summary columns in the order they are given room (after rank, controller and goal).
SUMMARY_ORDER = (*REPORT_COLUMNS, "rms_curvature_rate_1pms", "collisions")
METRIC_TITLES = {"goal": "goal share", **TITLES}


@dataclass(frozen=True)
class _Column:
    header: str
    cells: list[Text]  # one per row; section rows get an empty cell
    justify: str = "right"
    wraps: int = 0  # text that may wrap: the width below which it must not (0: never wraps)

    @property
    def width(self) -> int:
        """Room it takes: a number column its widest cell or header word; a wrapping column
        at least its `wraps` floor (or all it needs, if less)."""
        words = max((len(w) for w in self.header.split()), default=1)
        natural = max([words, *(c.cell_len for c in self.cells)])
        if self.wraps:  # wraps between words, never within one (up to MAX_WORD)
            longest = max((len(w) for c in self.cells for w in _words(c.plain)), default=0)
            return max(min(natural, self.wraps), min(longest, MAX_WORD))
        return max(natural, min(HEADER_WIDTH, len(self.header)))

    @property
    def wrapped_header(self) -> str:
        """The header on as many lines as it needs to fit the column's width."""
        return "\n".join(textwrap.wrap(self.header, self.width)) or self.header


def _words(text: str) -> list[str]:
    """`text` cut where a line may break: at spaces and after `(` and `,` (a grid label's
    `name(field=value, …)` breaks between its fields)."""
    return [w for w in re.split(r"\s+|(?<=[(,])", text) if w]


def wrap_words(text: str, width: int) -> str:
    """`text` on lines of at most `width` characters, broken between `_words` (a word
    longer than `width` alone on its line, folded by the table)."""
    lines: list[str] = []
    for word in _words(text):
        glue = "" if lines and lines[-1].endswith("(") else " "
        if lines and len(lines[-1]) + len(glue) + len(word) <= width:
            lines[-1] += glue + word
        else:
            lines.append(word)
    return "\n".join(lines)


def _fit(required: list[_Column], optional: list[_Column], width: int) -> list[_Column]:
    """As many `optional` columns (in order) as fit in `width` beside the `required` ones."""
    used = sum(c.width for c in required) + PADDING * (len(required) - 1)
    chosen: list[_Column] = []
    for column in optional:
        if used + column.width + PADDING > width:
            break
        chosen.append(column)
        used += column.width + PADDING
    return chosen


def _widths(columns: list[_Column], width: int) -> list[int]:
    """Final column widths: each its `width`, then what is left of `width` to the wrapping
    columns, in order, up to all they need."""
    widths = [c.width for c in columns]
    spare = width - sum(widths) - PADDING * (len(columns) - 1)
    for k, column in enumerate(columns):
        if column.wraps and spare > 0:
            natural = max([len(column.header), *(c.cell_len for c in column.cells)])
            extra = min(spare, natural - widths[k])
            widths[k] += extra
            spare -= extra
    return widths


def _table(title: str, columns: list[_Column], sections: list[int], width: int) -> Table:
    table = Table(
        title=title, box=box.SIMPLE_HEAD, show_edge=False, pad_edge=False, title_justify="left"
    )
    sizes = _widths(columns, width)
    cells = [
        [Text(wrap_words(c.plain, size), style=c.style) for c in column.cells]
        if column.wraps
        else column.cells
        for column, size in zip(columns, sizes, strict=True)
    ]
    for column, size in zip(columns, sizes, strict=True):
        if column.wraps:
            table.add_column(Text(column.header), overflow="fold", width=size)
        else:
            table.add_column(
                Text(column.wrapped_header), justify=column.justify, no_wrap=True, width=size
            )
    for row in range(len(columns[0].cells)):
        table.add_row(*(c[row] for c in cells), end_section=row in sections)
    return table


def _number(value: float, best: bool, colour: bool) -> Text:
    return Text(format_value(value), style="bold green" if best and colour else "")


Row = TypeVar("Row", Cell, Change)


def _sectioned(items: Sequence[Row]) -> tuple[list[Row | str], list[int]]:
    """Rows grouped by scenario, each group after a heading row (the scenario's name), and
    the rows that end a group."""
    rows: list[Row | str] = []
    for scenario in dict.fromkeys(item.scenario for item in items):
        rows += [scenario, *(item for item in items if item.scenario == scenario)]
    return rows, [i - 1 for i, row in enumerate(rows) if isinstance(row, str) and i > 0]


def _column(
    rows: Sequence[Row | str],
    header: str,
    text: Callable[[Row], Text | str],
    justify: str = "right",
    wraps: int = 0,
) -> _Column:
    cells = [Text("") if isinstance(r, str) else text(r) for r in rows]
    return _Column(header, [Text(c) if isinstance(c, str) else c for c in cells], justify, wraps)


def _label(rows: Sequence[Row | str]) -> _Column:
    """The controller column, with the scenario headings in bold."""
    cells = [Text(r, style="bold") if isinstance(r, str) else Text(r.controller) for r in rows]
    return _Column("controller", cells, "left", MAX_LABEL)


def summary_table(cells: Sequence[Cell], console: Console) -> Table:
    """The benchmark summary: per scenario a heading row, then its controllers best first."""
    colour = console.color_system is not None
    rows, sections = _sectioned(cells)
    required = [
        _label(rows),
        _column(rows, "#", rank_text),
        _column(rows, "goal", goal_text),
    ]
    optional = [
        _column(rows, TITLES[n], lambda c, n=n: _number(c.stats[n].mean, n in c.best, colour))
        for n in SUMMARY_ORDER
        if any(math.isfinite(c.stats[n].mean) for c in cells)
    ]
    chosen = _fit(required, optional, console.width)
    best = ", best per scenario in green" if colour else ""
    marks = [
        text
        for text, shown in (
            ("= a tie", any(c.tied for c in cells)),
            ("* one seed", any(c.single_seed and c.rank is not None for c in cells)),
        )
        if shown
    ]
    legend = f"; rank {', '.join(marks)}" if marks else ""
    title = f"Benchmark summary (mean over seeds{best}; ± std in report.md{legend})"
    return _table(title, [*required, *chosen], sections, console.width)


def _interval(change: Change) -> str:
    if not math.isfinite(change.low):
        return MISSING
    return f"{format_value(change.low, 2)} to {format_value(change.high, 2)}"


def percent_text(change: Change) -> str:
    """The change in % of A, signed (`+12%`, `-0.5%`), or MISSING from a mean of 0."""
    percent = change.percent
    if not math.isfinite(percent):
        return MISSING if math.isnan(percent) or not change.change else f"{change.change:+.3g}"
    return f"{percent:+.1f}%" if abs(percent) < 100 else f"{percent:+.0f}%"


def _verdict(change: Change, colour: bool) -> Text:
    style = {"worse": "bold red", "better": "green"}.get(change.verdict, "") if colour else ""
    return Text(change.verdict, style=style)


def comparison_table(changes: Sequence[Change], console: Console) -> Table:
    """Changes B − A: per scenario a heading row, then one row per controller and metric,
    with A's and B's means, the change in %, the verdict, then (where they fit) the
    interval and the adjusted p."""
    colour = console.color_system is not None
    rows, sections = _sectioned(changes)
    required = [
        _label(rows),
        _column(rows, "metric", lambda c: METRIC_TITLES.get(c.metric, c.metric), "left", 12),
        _column(rows, "A", lambda c: format_value(c.mean_a)),
        _column(rows, "B", lambda c: format_value(c.mean_b)),
        _column(rows, "B−A", percent_text),
        _column(rows, "verdict", lambda c: _verdict(c, colour), "left", len(ONE_SEED)),
    ]
    optional = [
        _column(rows, "interval", _interval),
        _column(rows, "p (adj.)", lambda c: format_value(c.p_adjusted, 2)),
        _column(rows, "pairs", lambda c: str(c.pairs) if c.pairs else "unpaired"),
    ]
    chosen = _fit(required, optional, console.width)
    title = f"Changes from A to B ({CONFIDENCE:.0%} simultaneous t intervals of B−A)"
    return _table(title, [*required, *chosen], sections, console.width)
