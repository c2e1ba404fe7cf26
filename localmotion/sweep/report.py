"""The benchmark report: `summary.csv`, `summary.md`, the figures and one `report.md`.

Records are read once, one at a time, into per-cell aggregates; everything is written from
those, so the report's cost beyond that one pass does not grow with the number of episodes.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path as FilePath
from typing import Any

from localmotion.sweep.baseline import BaselineTally
from localmotion.sweep.episodes import Record
from localmotion.sweep.executors import Job, call_here
from localmotion.sweep.plots import (
    FigureData,
    drawn,
    file_slug,
    plot_metrics,
    plot_pareto,
    plot_scenario,
)
from localmotion.sweep.spec import BenchmarkPlan
from localmotion.sweep.summary import (
    CHATTER_METRIC,
    CHATTER_PER_S,
    ERROR,
    GOAL,
    MISSING,
    Cell,
    Summary,
)
from localmotion.sweep.sweepplots import plot_swept_fields
from localmotion.sweep.tables import format_stat, markdown_table, rank_text, write_csv
from localmotion.sweep.traces import read_traces

Draw = Callable[[Sequence[Job]], list[Any]]  # runs figure jobs (e.g. an executor's `call`)

SLOW_FRACTION = 0.5  # a controller set below this share of a scenario's cruise speed is flagged
MAX_LISTED = 20  # failed cells and distinct error messages listed in the report at most
RANKING_RULE = (
    "Within each scenario: first by goal rate (a controller that reached the goal less often "
    "ranks below every one that reached it more often; one that never reached it gets no "
    f"rank, `–`); then by chatter (mean steering-rate reversals of {CHATTER_PER_S:g}/s or more "
    "rank below steady steering); then by a score that counts accuracy, smoothness, speed and "
    "comfort equally: the product of the mean RMS cross-track error, the RMS steering rate "
    "(curvature rate where there is no steering angle) per unit of mean speed, the mean time "
    "to goal, and the RMS lateral jerk per cubed mean speed, each at three significant digits. "
    "Controllers with the same score share a rank, marked `=` (the next rank skips as many); "
    "`*` marks a rank made from one seed, which shows no spread."
)


@dataclass
class _Errors:
    """Distinct error messages with their count and one example episode."""

    counts: Counter[str] = field(default_factory=Counter)
    examples: dict[str, str] = field(default_factory=dict)

    def add(self, record: Record) -> None:
        message = str(record.get("error") or "")
        self.counts[message] += 1
        if message not in self.examples and len(self.examples) < MAX_LISTED:
            self.examples[message] = (
                f"{record['controller_label']} on {record['scenario_label']}, "
                f"seed {record['seed']} (`{record['key']}`)"
            )


@dataclass(frozen=True)
class Report:
    """The files of a report, the summary they were made from and its warnings."""

    cells: list[Cell]
    flags: list[str]
    files: dict[str, FilePath]


def _chatter(scenario: str, cells: list[Cell]) -> list[str]:
    """A warning naming the controllers whose steering chatters on `scenario`, if any."""
    chatter = [c for c in cells if c.chatters]
    if not chatter:
        return []
    listed = ", ".join(f"{c.controller} {c.stats[CHATTER_METRIC].mean:.3g}/s" for c in chatter)
    return [
        f"{scenario}: steering chatter (at least {CHATTER_PER_S:g} reversals/s) from {listed}; "
        "ranked below the steady controllers"
    ]


def scenario_flags(plan: BenchmarkPlan, cells: list[Cell]) -> list[str]:
    """Warnings about scenarios whose results mislead: no controller reached the goal,
    steering that chatters, or controllers set far below the scenario's cruise speed."""
    flags: list[str] = []
    speeds = plan.target_speeds()
    for planned in plan.episodes.scenarios:
        mine = [c for c in cells if c.scenario == planned.label]
        if mine and not any(c.goals for c in mine):
            outcomes = Counter()
            for cell in mine:
                outcomes.update(cell.statuses)
            listed = ", ".join(f"{n} {status}" for status, n in outcomes.most_common())
            flags.append(
                f"{planned.label}: no controller reached the goal ({listed}); it is not ranked"
            )
        flags += _chatter(planned.label, mine)
        cruise = planned.cruise_speed_mps
        slow = {
            c.controller: speeds[planned.label, c.controller]
            for c in mine
            if cruise is not None
            and (speed := speeds[planned.label, c.controller]) is not None
            and speed < SLOW_FRACTION * cruise
        }
        if slow:
            listed = ", ".join(f"{name} {speed:.3g}" for name, speed in slow.items())
            flags.append(
                f"{planned.label}: controllers set far below its cruise speed of {cruise:.3g} "
                f"m/s ({listed} m/s)"
            )
    return flags


def _ranking(cells: list[Cell]) -> list[str]:
    lines = ["## Ranking per scenario", "", RANKING_RULE, ""]
    for scenario in dict.fromkeys(c.scenario for c in cells):
        ranked = [c for c in cells if c.scenario == scenario]
        order = ", ".join(
            f"{rank_text(c)}. {c.controller} "
            f"({c.goals}/{c.episodes} goal, {format_stat(c.stats['rms_cross_track_m'])} m)"
            for c in ranked
        )
        lines.append(f"- **{scenario}**: {order}")
    return [*lines, ""]


def _not_at_goal(cells: list[Cell]) -> list[str]:
    failed = [c for c in cells if c.failed]
    if not failed:
        return []
    lines = [
        "## Episodes that did not reach the goal",
        "",
        "| scenario | controller | episodes | " + " | ".join(_failure_kinds(failed)) + " |",
        "|---|---|---:|" + "---:|" * len(_failure_kinds(failed)),
    ]
    for cell in failed[:MAX_LISTED]:
        counts = [str(cell.statuses.get(kind, 0)) for kind in _failure_kinds(failed)]
        lines.append(
            f"| {cell.scenario} | {cell.controller} | {cell.episodes} | "
            + " | ".join(counts)
            + " |"
        )
    if len(failed) > MAX_LISTED:
        lines.append(
            f"\nand {len(failed) - MAX_LISTED} more controller x scenario cells "
            "(`summary.csv` has them all)"
        )
    return [*lines, ""]


def _failure_kinds(cells: list[Cell]) -> list[str]:
    return sorted({kind for c in cells for kind in c.statuses if kind != GOAL})


def _error_lines(errors: _Errors) -> list[str]:
    if not errors.counts:
        return []
    lines = ["## Errors", "", "Episodes that raised, by message (first example in brackets):", ""]
    for message, count in errors.counts.most_common(MAX_LISTED):
        example = errors.examples.get(message, "")
        lines.append(f"- {count}× {message} ({example})")
    if len(errors.counts) > MAX_LISTED:
        lines.append(f"- and {len(errors.counts) - MAX_LISTED} other messages")
    return [*lines, ""]


def _seed_count(plan: BenchmarkPlan) -> str:
    """'3 seeds', or how many by default where some scenarios give their own."""
    seeds = len(plan.seeds)
    uniform = len(plan.episodes) == len(plan.controllers) * len(plan.scenarios) * seeds
    return f"{seeds} seeds" + ("" if uniform else " (or a scenario's own seeds)")


def _gather(
    records: Iterable[Record], plots: bool
) -> tuple[Summary, BaselineTally, _Errors, FigureData | None]:
    """One pass over `records`: the summary, the comparison with SUMO's driver, the errors and
    (with `plots`) the figures' data."""
    summary, baseline, errors = Summary(), BaselineTally(), _Errors()
    figures = FigureData() if plots else None
    for record in records:
        summary.add(record)
        baseline.add(record)
        if record["status"] == ERROR:
            errors.add(record)
        if figures is not None:
            figures.add(record)
    return summary, baseline, errors, figures


def write_report(
    plan: BenchmarkPlan,
    records: Iterable[Record],
    out_dir: FilePath,
    plots: bool = True,
    draw: Draw = call_here,
) -> Report:
    """Summarise `records` (the plan's episodes, read once) and write the report files; the
    figures are drawn by `draw` (default: here, one after another)."""
    summary, baseline, errors, figures = _gather(records, plots)
    cells = summary.cells(plan.controllers, plan.scenarios)
    flags = scenario_flags(plan, cells)
    files = {"csv": write_csv(cells, out_dir / "summary.csv")}
    table = markdown_table(cells)
    files["summary"] = out_dir / "summary.md"
    files["summary"].write_text(table + "\n")
    figure_lines = _figures(plan, cells, figures, out_dir, files, draw) if figures and cells else []
    episodes = sum(c.episodes for c in cells)
    goals = sum(c.goals for c in cells)
    lines = [
        f"# Benchmark `{plan.name}`",
        "",
        *[f"> **Warning** — {flag}\n" for flag in flags],
        f"{len(plan.controllers)} controllers x {len(plan.scenarios)} scenarios x "
        f"{_seed_count(plan)}: {episodes} of {len(plan.episodes)} episodes recorded, "
        f"{goals} reached the goal, {sum(c.errors for c in cells)} raised an error. "
        "Raw records: `results.jsonl`; per-tick traces: `traces/`; this table as CSV: "
        "`summary.csv`.",
        "",
        *[f"- {message}" for message in (*plan.skipped, *plan.notes)],
        *([""] if plan.skipped or plan.notes else []),
        *_ranking(cells),
        "## Summary",
        "",
        "Mean ± sample standard deviation over seeds; the best per column and scenario is in "
        "bold. `goal` counts every episode; the other columns leave out episodes that raised "
        f"an error. {MISSING} where a value does not apply. Compute time per tick depends on "
        "the machine.",
        "",
        table,
        *baseline.lines(plan.controllers, plan.scenarios),
        *_not_at_goal(cells),
        *_error_lines(errors),
        *figure_lines,
    ]
    files["report"] = out_dir / "report.md"
    files["report"].write_text("\n".join(lines).rstrip() + "\n")
    return Report(cells, flags, files)


def _figures(
    plan: BenchmarkPlan,
    cells: list[Cell],
    figures: FigureData,
    out_dir: FilePath,
    files: dict[str, FilePath],
    draw: Draw,
) -> list[str]:
    """Draw the figures (one job each, through `draw`); their lines for `report.md`."""
    folder = out_dir / "plots"
    folder.mkdir(exist_ok=True)
    colours = {c: f"C{i % 10}" for i, c in enumerate(plan.controllers)}
    scenarios = [s for s in plan.scenarios if any(c.scenario == s for c in cells)]
    ranked = {s: [c for c in cells if c.scenario == s] for s in scenarios}
    shown = {s: [c.controller for c in drawn(ranked[s])] for s in scenarios}
    keys = {s: [figures.first_key(s, c) for c in shown[s]] for s in scenarios}
    traces = read_traces(out_dir, [k for s in scenarios for k in keys[s] if k])
    jobs: list[Job] = [
        (plot_metrics, (cells, scenarios, colours, folder / "metrics.png")),
        (plot_pareto, (cells, scenarios, folder / "pareto.png")),
    ]
    for scenario in scenarios:
        mine = {k: traces[k] for k in keys[scenario] if k in traces}
        png = folder / f"scenario-{file_slug(scenario)}.png"
        part = figures.only(scenario, shown[scenario])
        jobs.append((plot_scenario, (ranked[scenario], part, mine, colours, png)))
    drawn_files = draw(jobs)
    files["metrics_plot"], files["pareto_plot"] = drawn_files[:2]
    swept = [f.name for f in plot_swept_fields(plan, cells, folder)]  # metric vs swept field
    lines = [
        "## Figures",
        "",
        "![metrics by controller](plots/metrics.png)",
        "",
        "![tracking error vs smoothness](plots/pareto.png)",
        "",
    ]
    lines += [f"![metrics against a swept field](plots/{name})\n" for name in swept]
    for scenario, png in zip(scenarios, drawn_files[2:], strict=True):
        files[f"plot:{scenario}"] = png
        lines += [f"### {scenario}", "", f"![{scenario}](plots/{png.name})", ""]
    return lines
