"""`localmotion tune`."""

from __future__ import annotations

import logging
import time
from pathlib import Path as FilePath
from typing import Annotated

import typer
from rich.markup import escape
from rich.progress import TextColumn, TimeElapsedColumn
from rich.table import Table

from localmotion.cli.app import app, console, errors, progress_bar
from localmotion.cli.options import Engine, ExecutorName, Plots, Scheduler, Workers, worker_count
from localmotion.sweep.engines import BatchedExecutor
from localmotion.sweep.executors import make_executor
from localmotion.sweep.tune import TuneProgress, TuneRun, default_values, import_optuna, run_tune
from localmotion.sweep.tunereport import describe_space, improvement, write_tune_report
from localmotion.sweep.tunespec import TunePlan, load_tune


def _number(value: object) -> str:
    return escape(f"{value:.4g}" if isinstance(value, float) else str(value))


def _result_table(result: TuneRun) -> Table:
    objective = result.plan.objective
    table = Table(title=f"tune {result.plan.name}: defaults and best feasible trial")
    table.add_column("")
    table.add_column("defaults", justify="right")
    table.add_column("best", justify="right")
    best = result.best.user_attrs.get("aggregates", {}) if result.best is not None else {}
    for label, value in result.baseline.aggregates.items():
        shown = best.get(label)
        table.add_row(escape(label), _number(value), "–" if shown is None else _number(shown))
    if result.best is not None:
        defaults = default_values(result.plan)
        for name, value in result.best.params.items():
            table.add_row(escape(name), _number(defaults[name]), _number(value))
    table.caption = f"objective: {objective.direction} {objective.aggregate}({objective.metric})"
    return table


@app.command()
def tune(
    file: Annotated[FilePath, typer.Argument(help="Tune file (.yaml/.toml).")],
    out: Annotated[
        FilePath | None,
        typer.Option("--out", "-o", help="Output folder (default: localmotion-out/tune-NAME)."),
    ] = None,
    trials: Annotated[
        int | None,
        typer.Option(help="Trials to complete, counting earlier runs' (default: the file's)."),
    ] = None,
    batch: Annotated[
        int,
        typer.Option(show_default=False, help="Trials run at once (default: 2 per worker)."),
    ] = 0,
    workers: Workers = None,
    executor: ExecutorName = "process",
    scheduler: Scheduler = None,
    plots: Plots = True,
    engine: Engine = "auto",
) -> None:
    """Tune a controller's parameters with Optuna; resume what an earlier run left.

    Writes study.db (the resumable Optuna study), trials.csv, best.yaml (a run file with the
    best feasible parameters), bench.yaml (defaults vs tuned), history.png and importance.png.
    Exit code 1 if no trial met the constraints.
    """
    plan = load_tune(file)
    if trials is not None:
        plan = plan.with_trials(trials)
    worker_total = worker_count(workers)
    runner = BatchedExecutor(make_executor(executor, worker_total, scheduler), engine)
    out_dir = out or FilePath("localmotion-out") / f"tune-{plan.name}"
    for message in plan.notes:
        errors.print(f"[dim]note:[/dim] {escape(message)}", highlight=False)
    for line in describe_space(plan.space):
        console.print(f"[dim]search:[/dim] {escape(line)}", highlight=False)
    import_optuna().logging.set_verbosity(logging.WARNING)  # no log line per trial
    start_s = time.perf_counter()
    try:
        result = _run_with_progress(plan, out_dir, runner, batch or 2 * worker_total)
    except KeyboardInterrupt:
        errors.print(
            f"interrupted: completed trials are in {out_dir / 'study.db'}; "
            "run the same command again to resume"
        )
        raise typer.Exit(130) from None
    finally:
        runner.close()  # a Dask local cluster, if one was started
    _report(result, out_dir, plots, time.perf_counter() - start_s, runner)


def _run_with_progress(
    plan: TunePlan, out_dir: FilePath, runner: BatchedExecutor, batch: int
) -> TuneRun:
    """`run_tune` with a progress bar showing the trials done and the best objective."""
    progress = progress_bar(TextColumn("best {task.fields[best]}"), TimeElapsedColumn())
    task = progress.add_task(escape(plan.name), total=plan.trials, best="–")

    def update(state: TuneProgress) -> None:
        best = "–" if state.best is None else f"{state.best:.4g}"
        progress.update(task, completed=state.done, best=best)

    def started(state: TuneProgress) -> None:
        update(state)
        if state.done:
            console.print(f"resuming: {state.done} of {state.total} trials already completed")

    with progress:
        return run_tune(plan, out_dir, runner, batch, started, update)


def _report(
    result: TuneRun, out_dir: FilePath, plots: bool, elapsed_s: float, runner: BatchedExecutor
) -> None:
    """Write the tune report, print the table, the totals and the files; exit 1 if no trial
    met the constraints."""
    if result.rerun:
        console.print(f"{result.rerun} trial(s) interrupted by an earlier run were run again")
    files = write_tune_report(result, out_dir, plots)
    console.print(_result_table(result))
    gain = improvement(result)
    summary = f"{len(result.trials)} trials in {elapsed_s:.1f} s"
    if gain is not None:
        summary += f"; best is {100 * gain:.1f} % better than the defaults"
    console.print(summary)
    console.print(f"[dim]engines: {runner.describe()}[/dim]")
    for kind, path in files.items():
        console.print(f"{kind:>10}: {path}")
    if result.best is None:
        errors.print("no trial met the constraints; best.yaml was not written")
        raise typer.Exit(1)
