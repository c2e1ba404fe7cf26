"""`localmotion bench` and `localmotion compare`."""

from __future__ import annotations

import math
from pathlib import Path as FilePath
from typing import Annotated

import typer
from rich.markup import escape
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table

from localmotion.cli.app import app, console, errors
from localmotion.cli.options import Engine, ExecutorName, Plots, Scheduler, Workers, worker_count
from localmotion.sweep import (
    Comparison,
    ProcessExecutor,
    Record,
    compare_folders,
    default_plan,
    load_benchmark,
    make_executor,
    run_benchmark,
    write_report,
)
from localmotion.sweep.engines import BatchedExecutor
from localmotion.sweep.summary import COLUMNS, Cell, Stat


def _cell_text(stat: Stat, best: bool) -> str:
    """Mean over a dim spread, on two lines to keep the columns narrow."""
    if not math.isfinite(stat.mean):
        return "–"
    mean = f"[bold green]{stat.mean:.3g}[/]" if best else f"{stat.mean:.3g}"
    return f"{mean}\n[dim]±{stat.std:.1g}[/]"


def _label_columns(table: Table, headers: tuple[str, ...]) -> None:
    for header in headers:
        table.add_column(header, overflow="fold")


def _summary_table(cells: list[Cell], scenarios: list[str]) -> Table:
    table = Table(title="Benchmark summary: mean ± std over seeds, best per scenario in green")
    _label_columns(table, ("scenario", "#", "controller"))
    for column in COLUMNS:
        table.add_column(column.short, justify="right")
    ordered = sorted(cells, key=lambda c: (scenarios.index(c.scenario), c.rank))
    for index, cell in enumerate(ordered):
        first = index == 0 or ordered[index - 1].scenario != cell.scenario
        last = index == len(ordered) - 1 or ordered[index + 1].scenario != cell.scenario
        table.add_row(
            escape(cell.scenario) if first else "",
            str(cell.rank),
            escape(cell.controller),
            *(_cell_text(cell.stats[c.name], c.name in cell.best) for c in COLUMNS),
            end_section=last,
        )
    return table


@app.command()
def bench(
    file: Annotated[
        FilePath | None,
        typer.Argument(help="Benchmark file (.yaml/.toml); omit for the built-in default suite."),
    ] = None,
    out: Annotated[
        FilePath | None,
        typer.Option("--out", "-o", help="Output folder (default: localmotion-out/bench-NAME)."),
    ] = None,
    workers: Workers = None,
    executor: ExecutorName = "process",
    scheduler: Scheduler = None,
    plots: Plots = True,
    engine: Engine = "auto",
) -> None:
    """Run every controller on every scenario and seed; resume what an earlier run left.

    Writes results.jsonl (one record per episode, as each finishes), summary.csv/.md, plots/
    and report.md. Exit code 1 if an episode failed (it is recorded; the others still run).
    """
    plan = default_plan() if file is None else load_benchmark(file)
    runner = BatchedExecutor(make_executor(executor, worker_count(workers), scheduler), engine)
    out_dir = out or FilePath("localmotion-out") / f"bench-{plan.name}"
    for message in plan.skipped:
        errors.print(f"[yellow]skip:[/yellow] {escape(message)}", highlight=False)
    for message in plan.notes:
        errors.print(f"[dim]note:[/dim] {escape(message)}", highlight=False)
    progress = Progress(
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("{task.fields[failed]} failed"),
        TimeElapsedColumn(),
        console=console,
    )
    task = progress.add_task(escape(plan.name), total=len(plan.episodes), failed=0)
    failed = 0

    def started(to_run: int, done: int) -> None:
        progress.update(task, completed=done)
        if done:
            console.print(f"resuming: {done} of {len(plan.episodes)} episodes already recorded")

    def recorded(record: Record) -> None:
        nonlocal failed
        failed += record["status"] == "error"
        progress.update(task, advance=1, failed=failed)

    try:
        with progress:
            result = run_benchmark(plan, out_dir, runner, started, recorded)
    except KeyboardInterrupt:
        errors.print(
            f"interrupted: finished episodes are in {out_dir / 'results.jsonl'}; "
            "run the same command again to resume"
        )
        raise typer.Exit(130) from None
    if isinstance(runner.inner, ProcessExecutor) and runner.inner.worker_deaths:
        errors.print(
            f"[yellow]warning:[/yellow] a worker process died {runner.inner.worker_deaths} "
            "time(s); "
            "the episodes it may have held were rerun one per fresh process"
        )
    report = write_report(plan, list(result.records), out_dir, plots)
    console.print(_summary_table(report.cells, list(plan.scenarios)))
    if result.stale:
        console.print(f"[dim]{result.stale} stored records are not part of this benchmark[/dim]")
    if result.ran:
        console.print(f"[dim]engines: {runner.describe()}[/dim]")
    console.print(
        f"{result.ran} episodes run, {result.reused} reused, {result.failed} failed; "
        f"report: {report.files['report']}"
    )
    if result.failed:
        raise typer.Exit(1)


def _delta(value: float) -> str:
    return "–" if not math.isfinite(value) else f"{value:+.4g}"


def _comparison_table(comparison: Comparison) -> Table:
    table = Table(title="Change of the mean, B − A ('changed': episodes in both that differ)")
    _label_columns(table, ("scenario", "controller"))
    for header in ("changed", *(c.short for c in COLUMNS)):
        table.add_column(header, justify="right")
    for delta in comparison.deltas:
        table.add_row(
            escape(delta.scenario),
            escape(delta.controller),
            str(delta.changed_episodes),
            *(_delta(delta.change(c.name)) for c in COLUMNS),
        )
    return table


@app.command()
def compare(
    folder_a: Annotated[FilePath, typer.Argument(help="Benchmark output folder A (before).")],
    folder_b: Annotated[FilePath, typer.Argument(help="Benchmark output folder B (after).")],
) -> None:
    """Show what changed between two benchmark result folders."""
    comparison = compare_folders(folder_a, folder_b)
    console.print(_comparison_table(comparison))
    for name, only in (("A", comparison.only_a), ("B", comparison.only_b)):
        if only:
            console.print(f"{len(only)} episodes only in {name}:")
            for r in only:
                console.print(
                    escape(
                        f"  {r['controller_label']} on {r['scenario_label']}, seed {r['seed']}"
                        f" ({r['status']})"
                    ),
                    highlight=False,
                )
    if not (comparison.only_a or comparison.only_b):
        console.print("Both folders hold the same episodes.")
