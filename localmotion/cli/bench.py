"""`localmotion bench` and `localmotion compare`."""

from __future__ import annotations

import contextlib
import math
import signal
import sys
from collections import Counter
from collections.abc import Iterator
from pathlib import Path as FilePath
from types import FrameType
from typing import Annotated

import typer
from rich.markup import escape
from rich.progress import TextColumn, TimeElapsedColumn, TimeRemainingColumn

from localmotion.cli.app import app, console, errors, progress_bar
from localmotion.cli.options import (
    Engine,
    EpisodeLimit,
    ExecutorName,
    Plots,
    Scheduler,
    Workers,
    worker_count,
)
from localmotion.cli.tables import comparison_table, percent_text, summary_table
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
from localmotion.sweep.compare import (
    COMPARED,
    CONFIDENCE,
    NO_SPREAD,
    ONE_SEED,
    Change,
    Comparison,
    StatusChange,
    comparison_csv,
    comparison_json,
)
from localmotion.sweep.engines import BatchedExecutor
from localmotion.sweep.episodes import TRACE_TICKS
from localmotion.sweep.store import RESULTS_FILE
from localmotion.sweep.summary import Cell, format_value

TRACE_MODES: dict[str, int | None] = {"decimated": TRACE_TICKS, "full": None, "none": 0}
FORMATS = ("table", "json", "csv")  # `compare --format`
COMPILING = (
    "compiling the compiled engine (numba, 30-45 s of CPU per controller and vehicle model "
    "the first time; cached for the next runs)"
)
DEFAULT_THRESHOLD_PCT = 5.0  # `compare --threshold` [%]
MAX_ROWS_SHOWN = 12  # controllers per scenario in the terminal summary (all in report.md)
MAX_SCENARIOS_SHOWN = 12  # scenarios in the terminal summary
MAX_REGRESSIONS_LISTED = 20  # regression lines `compare` prints at most
MAX_DIFFERENCES_LISTED = 8  # setup differences the warning names at most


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
        raise _stopped(exc, out_dir) from None
    finally:
        runner.close()


def _say(text: str) -> None:
    """`text` on stderr as it is (no markup, no highlighting), one line however long."""
    errors.print(text, markup=False, highlight=False, soft_wrap=True)


def _stopped(exc: BaseException, out_dir: FilePath) -> typer.Exit:
    """Say where the finished episodes are; the exit of a run stopped by Ctrl-C or SIGTERM."""
    what = "terminated" if isinstance(exc, Terminated) else "interrupted"
    _say(
        f"{what}: finished episodes are in {out_dir / RESULTS_FILE}; "
        "run the same command again to resume"
    )
    return typer.Exit(143 if isinstance(exc, Terminated) else 130)


def _run(
    plan: BenchmarkPlan, out_dir: FilePath, runner: BatchedExecutor, trace_ticks: int | None
) -> BenchmarkRun:
    """`run_benchmark` with a progress bar counting the episodes and the errors."""
    progress = progress_bar(
        TextColumn("{task.fields[errors]} errors"),
        TimeElapsedColumn(),
        TextColumn("left"),
        TimeRemainingColumn(),
    )
    task = progress.add_task(escape(plan.name), total=len(plan.episodes), errors=0)
    failed = 0
    runner.inner.on_compile = lambda: console.print(f"[dim]{COMPILING}[/dim]", highlight=False)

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
    shown, hidden = _bounded(report.cells)
    console.print(summary_table(shown, console))
    if hidden:
        console.print(
            f"[dim]… and {hidden} more controller x scenario rows in {report.files['report']} "
            "and summary.csv[/dim]",
            highlight=False,
            soft_wrap=True,
        )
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


def _bounded(cells: list[Cell]) -> tuple[list[Cell], int]:
    """The cells the terminal summary shows (the best MAX_ROWS_SHOWN of each of the first
    MAX_SCENARIOS_SHOWN scenarios) and how many it leaves to the report."""
    scenarios = set(list(dict.fromkeys(c.scenario for c in cells))[:MAX_SCENARIOS_SHOWN])
    rows: Counter[str] = Counter()
    shown: list[Cell] = []
    for cell in cells:
        if cell.scenario in scenarios and rows[cell.scenario] < MAX_ROWS_SHOWN:
            rows[cell.scenario] += 1
            shown.append(cell)
    return shown, len(cells) - len(shown)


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


STATUS_LINES = 10  # status changes listed one a line before "… more" (json lists every one)


def _status_lines(changes: list[StatusChange]) -> list[str]:
    """The paired episodes whose status differs, one a line: whatever the statistics say of
    their cell, an episode that reached its goal in A and not in B is for a person to see."""
    if not changes:
        return []
    lines = [f"Status changed in {len(changes)} of the paired episodes:"]
    lines += [
        f"  {c.scenario} / {c.controller} seed {c.seed}: {c.a} → {c.b}"
        for c in changes[:STATUS_LINES]
    ]
    if len(changes) > STATUS_LINES:
        lines.append(f"  … {len(changes) - STATUS_LINES} more (--format json lists them all)")
    return lines


def _verdict(comparison: Comparison) -> str:
    tests, shown = comparison.tests, len(comparison.significant)
    method = f"simultaneous {CONFIDENCE:.0%} t intervals over {tests} tests"
    if comparison.pairs and not comparison.changed_episodes:
        alone = comparison.only_a.count + comparison.only_b.count
        rest = f" ({alone} more are in one folder only)" * bool(alone)
        return f"No change: the {comparison.pairs} episodes in both folders are identical{rest}."
    untested = sum(c.untested in (ONE_SEED, NO_SPREAD) for c in comparison.changes)
    counted = f"; {untested} changes cannot be tested (one seed, or no spread)" * bool(untested)
    if not tests:
        return f"Nothing to test: no cell has two episodes with a spread on both sides{counted}."
    if not shown:
        return f"No significant change: none of the {tests} tested changes ({method}){counted}."
    return f"{shown} of {tests} tested changes are significant ({method}){counted}."


def _threshold(text: str) -> float:
    """`--threshold` in percent: `5%` or `5`."""
    try:
        value = float(text.strip().removesuffix("%"))
    except ValueError:
        value = math.nan
    if not math.isfinite(value) or value < 0:
        raise UsageError(f"--threshold: '{text}' is not a percentage >= 0 (e.g. 5%)")
    return value


def _fail_on(text: str | None) -> list[str]:
    """`--fail-on` as metric names, each one that `compare` compares."""
    names = [name.strip() for name in (text or "").split(",") if name.strip()]
    for name in names:
        if name not in COMPARED:
            raise UsageError(
                f"--fail-on: unknown metric '{name}'; choose from {', '.join(COMPARED)}"
            )
    return names


def _shown_rows(comparison: Comparison, show_all: bool, threshold_pct: float) -> list[Change]:
    """What the table lists: every change with --all; else the significant ones and the
    untestable ones beyond the threshold."""
    if show_all:
        return comparison.changes
    return [
        c
        for c in comparison.changes
        if c.significant
        or (c.untested in (ONE_SEED, NO_SPREAD) and not abs(c.percent) <= threshold_pct)
    ]


def _gate(regressions: list[Change], threshold_pct: float) -> None:
    """One line per regression on stderr, then exit 1 (nothing when there are none)."""
    if not regressions:
        return
    for c in regressions[:MAX_REGRESSIONS_LISTED]:
        _say(
            f"regression: {c.metric} of {c.controller} on {c.scenario}: "
            f"{format_value(c.mean_a)} → {format_value(c.mean_b)} ({percent_text(c)}, "
            f"{c.verdict}; threshold {threshold_pct:g}%)"
        )
    more = len(regressions) - MAX_REGRESSIONS_LISTED
    if more > 0:
        errors.print(f"… and {more} more regressions", markup=False, highlight=False)
    raise typer.Exit(1)


def _warnings(comparison: Comparison) -> None:
    """The setup differences and the stale records, on stderr."""
    differences = comparison.setup_differences
    if differences:
        listed = "; ".join(differences[:MAX_DIFFERENCES_LISTED])
        more = len(differences) - MAX_DIFFERENCES_LISTED
        _say(
            f"warning: the two setups differ in {len(differences)} "
            f"field{'s' * (len(differences) > 1)}: {listed}" + f"; and {more} more" * (more > 0)
        )
    for name, stale in zip("AB", comparison.stale, strict=True):
        if stale:
            errors.print(
                f"note: {stale} records in {name} are not of its benchmark (an earlier "
                "version of the file) and are left out",
                markup=False,
                highlight=False,
            )


@app.command()
def compare(
    folder_a: Annotated[FilePath, typer.Argument(help="Benchmark output folder A (before).")],
    folder_b: Annotated[FilePath, typer.Argument(help="Benchmark output folder B (after).")],
    show_all: Annotated[
        bool, typer.Option("--all", help="List every change, not only the notable ones.")
    ] = False,
    fail_on: Annotated[
        str | None,
        typer.Option(
            metavar="METRIC[,METRIC]",
            help="Exit 1 if one of these metrics regresses: gets worse by more than "
            "--threshold, and significantly so (or untestably: one seed, no spread).",
        ),
    ] = None,
    threshold: Annotated[
        str, typer.Option(help="Smallest change that counts as a regression, in % of A.")
    ] = f"{DEFAULT_THRESHOLD_PCT:g}%",
    output_format: Annotated[
        str, typer.Option("--format", help="Output: table, json or csv (one row per change).")
    ] = "table",
) -> None:
    """Show what changed between two benchmark result folders, with simultaneous t
    intervals and tests (episodes paired by scenario, controller and seed); optionally a
    gate that exits 1 on a regression."""
    if output_format not in FORMATS:
        raise UsageError(f"--format: unknown '{output_format}'; choose one of {', '.join(FORMATS)}")
    metrics, threshold_pct = _fail_on(fail_on), _threshold(threshold)
    comparison = compare_folders(folder_a, folder_b)
    _warnings(comparison)
    regressions = [
        c for c in comparison.changes if c.metric in metrics and c.regresses(threshold_pct)
    ]
    if output_format == "json":
        sys.stdout.write(comparison_json(comparison, regressions))
    elif output_format == "csv":
        sys.stdout.write(comparison_csv(comparison.changes))
    else:
        _print_comparison(comparison, _shown_rows(comparison, show_all, threshold_pct))
    _gate(regressions, threshold_pct)


def _print_comparison(comparison: Comparison, rows: list[Change]) -> None:
    console.print(
        f"Paired: {comparison.pairs} episodes in both folders "
        f"({comparison.changed_episodes} with a different outcome).",
        highlight=False,
    )
    console.print(_unmatched(comparison), highlight=False, soft_wrap=True)
    for line in _status_lines(comparison.status_changes):
        console.print(line, highlight=False, soft_wrap=True)
    if rows:
        console.print(comparison_table(rows, console))
    console.print(_verdict(comparison), highlight=False, soft_wrap=True)
