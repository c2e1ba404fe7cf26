"""`localmotion bench` and `localmotion compare`."""

from __future__ import annotations

import contextlib
import signal
from collections.abc import Iterator
from pathlib import Path as FilePath
from types import FrameType
from typing import Annotated

import typer
from rich.markup import escape
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

from localmotion.cli.app import app, console, errors
from localmotion.cli.options import (
    Engine,
    EpisodeLimit,
    ExecutorName,
    Plots,
    Scheduler,
    Workers,
    worker_count,
)
from localmotion.cli.tables import comparison_table, summary_table
from localmotion.errors import UsageError
from localmotion.run.limits import EPISODE_LIMIT_S
from localmotion.sweep import (
    BenchmarkPlan,
    BenchmarkRun,
    DaskExecutor,
    ProcessExecutor,
    Record,
    compare_folders,
    default_plan,
    load_benchmark,
    make_executor,
    run_benchmark,
    write_report,
)
from localmotion.sweep.compare import Comparison
from localmotion.sweep.engines import BatchedExecutor
from localmotion.sweep.episodes import TRACE_TICKS
from localmotion.sweep.store import RESULTS_FILE

TRACE_MODES: dict[str, int | None] = {"decimated": TRACE_TICKS, "full": None, "none": 0}


class Terminated(BaseException):
    """SIGTERM arrived: unwind like Ctrl-C, so workers are stopped and files closed."""


@contextlib.contextmanager
def _sigterm_unwinds() -> Iterator[None]:
    def handler(signum: int, frame: FrameType | None) -> None:
        raise Terminated

    previous = signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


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
    traces: Annotated[
        str,
        typer.Option(
            help=f"Per-tick traces in traces/*.parquet: decimated ({TRACE_TICKS} ticks per "
            "episode), full, or none."
        ),
    ] = "decimated",
    engine: Engine = "auto",
    limit_s: EpisodeLimit = EPISODE_LIMIT_S,
) -> None:
    """Run every controller on every scenario and seed; resume what an earlier run left.

    Writes results.jsonl (one record per episode, as each finishes), traces/, summary.csv/.md,
    plots/ and report.md. Exit code 1 if an episode raised an error (it is recorded; the
    others still run).
    """
    if traces not in TRACE_MODES:
        raise UsageError(f"--traces: unknown '{traces}'; choose one of {', '.join(TRACE_MODES)}")
    plan = default_plan() if file is None else load_benchmark(file)
    count = min(worker_count(workers), max(1, len(plan.episodes)))  # no worker left idle
    runner = BatchedExecutor(make_executor(executor, count, scheduler, limit_s), engine)
    out_dir = out or FilePath("localmotion-out") / f"bench-{plan.name}"
    for message in plan.skipped:
        errors.print(f"[yellow]skip:[/yellow] {escape(message)}", highlight=False)
    for message in plan.notes:
        errors.print(f"[dim]note:[/dim] {escape(message)}", highlight=False)
    try:
        with _sigterm_unwinds():
            result = _run(plan, out_dir, runner, TRACE_MODES[traces])
            _report(plan, result, runner, out_dir, plots)  # figures drawn on the workers
    except (KeyboardInterrupt, Terminated) as exc:
        what = "terminated" if isinstance(exc, Terminated) else "interrupted"
        errors.print(
            f"{what}: finished episodes are in {out_dir / RESULTS_FILE}; "
            "run the same command again to resume",
            markup=False,
            highlight=False,
            soft_wrap=True,
        )
        raise typer.Exit(143 if isinstance(exc, Terminated) else 130) from None
    finally:
        runner.close()


def _run(
    plan: BenchmarkPlan, out_dir: FilePath, runner: BatchedExecutor, trace_ticks: int | None
) -> BenchmarkRun:
    """`run_benchmark` with a progress bar counting the episodes and the errors."""
    progress = Progress(
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("{task.fields[errors]} errors"),
        TimeElapsedColumn(),
        console=console,
    )
    task = progress.add_task(escape(plan.name), total=len(plan.episodes), errors=0)
    failed = 0

    def started(to_run: int, done: int) -> None:
        inner = runner.inner
        if isinstance(inner, DaskExecutor) and inner.dashboard_link:
            console.print(f"Dask local cluster started; dashboard: {inner.dashboard_link}")
        progress.update(task, completed=done)
        if done:
            console.print(f"resuming: {done} of {len(plan.episodes)} episodes already recorded")

    def recorded(record: Record) -> None:
        nonlocal failed
        failed += record["status"] == "error"
        progress.update(task, advance=1, errors=failed)

    with progress:
        return run_benchmark(plan, out_dir, runner, started, recorded, trace_ticks)


def _report(
    plan: BenchmarkPlan,
    result: BenchmarkRun,
    runner: BatchedExecutor,
    out_dir: FilePath,
    plots: bool,
) -> None:
    """Write the report and print the warnings, the summary and the totals."""
    for item in result.set_aside:
        errors.print(f"[yellow]set aside:[/yellow] {escape(item)}", highlight=False, soft_wrap=True)
    if result.refilled:
        errors.print(
            f"[dim]note:[/dim] {result.refilled} recorded episodes had lost their traces; they "
            "ran again for them",
            highlight=False,
        )
    inner = runner.inner
    if isinstance(inner, ProcessExecutor) and inner.worker_deaths:
        errors.print(
            f"[yellow]warning:[/yellow] a worker process died {inner.worker_deaths} time(s); "
            "the episode it was running was rerun in a fresh process",
            soft_wrap=True,
        )
    report = write_report(plan, result.iter_records(), out_dir, plots, runner.call)
    for flag in report.flags:
        console.print(
            f"[bold yellow]warning:[/bold yellow] {escape(flag)}", highlight=False, soft_wrap=True
        )
    console.print(summary_table(report.cells, console))
    if result.stale:
        console.print(f"[dim]{result.stale} stored records are not part of this benchmark[/dim]")
    if result.ran:
        console.print(f"[dim]engines: {runner.describe()}[/dim]")
    console.print(
        f"{result.ran} episodes run, {result.reused} reused, {result.failed} failed, "
        f"{result.not_at_goal} did not reach the goal; report: {report.files['report']}",
        highlight=False,
        soft_wrap=True,
    )
    if result.failed:
        raise typer.Exit(1)


def _seeds(seeds: frozenset[int]) -> str:
    """`0–4, 7` for {0, 1, 2, 3, 4, 7}."""
    ordered, runs = sorted(seeds), []
    for seed in ordered:
        if runs and seed == runs[-1][1] + 1:
            runs[-1][1] = seed
        else:
            runs.append([seed, seed])
    return ", ".join(f"{a}–{b}" if b > a else str(a) for a, b in runs)


def _unmatched(comparison: Comparison) -> str:
    """One line on the episodes only one folder holds."""
    parts = [
        f"{only.count} {'episodes ' * (not k)}only in {name} (seeds {_seeds(only.seeds)})"
        for k, (name, only) in enumerate((("A", comparison.only_a), ("B", comparison.only_b)))
        if only.count
    ]
    return f"Unmatched: {', '.join(parts) if parts else 'none'}."


def _verdict(comparison: Comparison) -> str:
    tests = comparison.tests
    shown = len(comparison.significant)
    if not tests:
        return "Nothing to test: no controller x scenario has two episodes on both sides."
    if comparison.pairs and not comparison.changed_episodes and not comparison.only_a.count:
        return f"No change: the {comparison.pairs} episodes in both folders are identical."
    if not shown:
        return (
            f"No significant change: none of the {tests} tested changes is significant "
            "(Holm-corrected p < 0.05)."
        )
    return (
        f"{shown} of {tests} tested changes are significant (Holm-corrected p < 0.05); "
        "no significant change in the others."
    )


@app.command()
def compare(
    folder_a: Annotated[FilePath, typer.Argument(help="Benchmark output folder A (before).")],
    folder_b: Annotated[FilePath, typer.Argument(help="Benchmark output folder B (after).")],
    show_all: Annotated[
        bool, typer.Option("--all", help="List every tested change, not only significant ones.")
    ] = False,
) -> None:
    """Show what changed between two benchmark result folders, with confidence intervals and
    paired tests (episodes paired by scenario, controller and seed)."""
    comparison = compare_folders(folder_a, folder_b)
    console.print(
        f"Paired: {comparison.pairs} episodes in both folders "
        f"({comparison.changed_episodes} with a different outcome).",
        highlight=False,
    )
    console.print(_unmatched(comparison), highlight=False, soft_wrap=True)
    rows = comparison.changes if show_all else comparison.significant
    if rows:
        console.print(comparison_table(rows, console))
    console.print(_verdict(comparison), highlight=False, soft_wrap=True)
