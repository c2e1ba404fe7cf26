"""The `localmotion` command line."""

from __future__ import annotations

import json
import sys
from collections.abc import Sequence
from pathlib import Path as FilePath
from typing import Annotated, Any

import typer
from rich.console import Console
from rich.markup import escape
from rich.progress import BarColumn, MofNCompleteColumn, Progress, ProgressColumn, TextColumn
from rich.table import Table

from localmotion.cli.listing import show_entries, show_scenarios
from localmotion.cli.options import EpisodeLimit
from localmotion.config.loading import MAX_SEED
from localmotion.errors import UsageError
from localmotion.interfaces.scene import HasScenery
from localmotion.plugins import backends, controllers, make_backend
from localmotion.run.catalogue import file_items, named_items
from localmotion.run.episode import EpisodeResult
from localmotion.run.limits import EPISODE_LIMIT_S
from localmotion.run.output import write_episode
from localmotion.run.profile import profile_run
from localmotion.run.runs import prepare_run
from localmotion.sweep.summary import COLUMNS, episode_value, format_value


class OneLineErrors(typer.core.TyperGroup):
    """The command group; a bad option or argument becomes a one-line `UsageError`."""

    def main(
        self, args: Sequence[str] | None = None, *more: Any, standalone_mode: bool = True, **kw: Any
    ) -> Any:
        """Run the command; what click would print as a usage box is raised as `UsageError`."""
        if not standalone_mode:
            return super().main(args, *more, standalone_mode=False, **kw)
        try:
            code = super().main(args, *more, standalone_mode=False, **kw)
        except _CLICK_ERROR as exc:
            if type(exc).__name__ == "NoArgsIsHelpError":
                return super().main(args, *more, **kw)  # shows the help
            raise UsageError(usage_message(exc)) from None
        sys.exit(code if isinstance(code, int) else 0)


# click's error base class (typer >= 0.26 bundles its own copy of click, so found via typer).
_CLICK_ERROR: type[Exception] = next(
    c for c in typer.BadParameter.__mro__ if c.__name__ == "ClickException"
)


def usage_message(exc: Exception) -> str:
    """A click error as one line: the command, what is wrong, where help is."""
    message = " ".join(exc.format_message().split())  # type: ignore[attr-defined]
    ctx = getattr(exc, "ctx", None)
    if ctx is None:
        return message
    return f"{ctx.command_path}: {message} (see '{ctx.command_path} --help')"


app = typer.Typer(
    cls=OneLineErrors,
    help="Geometric path-tracking controllers on simulated vehicles: run, compare, extend.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    rich_markup_mode="rich",
)
console = Console()
errors = Console(stderr=True)


def progress_bar(*columns: ProgressColumn) -> Progress:
    """A progress bar on the console: the task's name, the bar, done of total, `columns`."""
    bar = (TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn())
    return Progress(*bar, *columns, console=console)


def _episode_table(result: EpisodeResult, title: str) -> Table:
    """The episode's status and the benchmark summary's columns, named and rounded alike."""
    record = {
        "status": result.status.value,
        "metrics": result.metrics,
        "timing": {"mean_compute_us": result.metrics.get("mean_compute_us")},
    }
    table = Table(title=title)
    table.add_column("metric")
    table.add_column("value", justify="right")
    table.add_row("status", result.status.value)
    for column in COLUMNS:
        if column.name != "goal_rate":
            table.add_row(escape(column.title), format_value(episode_value(record, column.name)))
    return table


@app.command("controllers")
def list_controllers() -> None:
    """List the registered controllers with their config fields and defaults."""
    show_entries(console, list(controllers()), "controller")


@app.command("backends")
def list_backends() -> None:
    """List the registered backends with their scenario fields and defaults."""
    show_entries(console, list(backends()), "backend")


@app.command("scenarios")
def list_scenarios() -> None:
    """List every scenario that ships with localmotion: the built-in names, the bundled SUMO
    roads and the example files, one line each."""
    show_scenarios(console, named_items(), file_items(FilePath.cwd()), list(backends()))


ScenarioArg = Annotated[
    str,
    typer.Argument(
        help="Scenario or run file (.yaml/.toml), or a built-in name (see `scenarios`)."
    ),
]
ControllerOpt = Annotated[
    str | None,
    typer.Option("--controller", "-c", help="Registered controller name (see `controllers`)."),
]
SetOpt = Annotated[
    list[str] | None,
    typer.Option(
        "--set",
        "-s",
        metavar="KEY=VALUE",
        help="Override a field, e.g. lookahead_m=2 or scenario.dt_s=0.05 (repeatable).",
    ),
]
SeedOpt = Annotated[
    int | None, typer.Option(min=0, max=MAX_SEED, help="Episode seed (default: the file's, or 0).")
]
OutOpt = Annotated[
    FilePath | None,
    typer.Option(
        "--out", "-o", help="Output folder (default: localmotion-out/SCENARIO-CONTROLLER)."
    ),
]
PlotOpt = Annotated[bool, typer.Option(help="Write plot.png.")]
RecordOpt = Annotated[
    FilePath | None,
    typer.Option(
        help="Also write an animation of the episode (.gif or .mp4), at the speed of "
        "simulated time.",
    ),
]
GuiOpt = Annotated[bool, typer.Option(help="Show the simulator's GUI (backends that have one).")]


@app.command()
def run(
    scenario: ScenarioArg = "lesson",
    controller: ControllerOpt = None,
    overrides: SetOpt = None,
    seed: SeedOpt = None,
    out: OutOpt = None,
    plot: PlotOpt = True,
    record: RecordOpt = None,
    gui: GuiOpt = False,
    limit_s: EpisodeLimit = EPISODE_LIMIT_S,
) -> None:
    """Run one controller on one scenario; write log.csv, metrics.json and plot.png."""
    prepared = prepare_run(
        scenario,
        controller=controller,
        overrides=overrides or (),
        seed=seed,
        record=record,
        gui=gui,
    )
    for section in prepared.retyped:
        errors.print(f"note: {section.note()}", markup=False, soft_wrap=True)
    if prepared.speed_note is not None:
        errors.print(f"note: {prepared.speed_note}", markup=False, soft_wrap=True)
    config, name = prepared.config, prepared.name
    out_dir = out or FilePath("localmotion-out") / f"{name}-{config.controller.type}"
    backend = make_backend(config.scenario.type)
    result = prepared.execute(backend, limit_s)
    info = {
        "scenario": name,
        "backend": config.scenario.type,
        "controller": config.controller.model_dump(mode="json"),
        "seed": config.seed,
    }
    scenery = backend.scenery() if plot and isinstance(backend, HasScenery) else None
    files = write_episode(result, out_dir, prepared.title, info, plot, scenery)
    if record is not None:
        files["record"] = record
    console.print(_episode_table(result, f"{prepared.title} ({config.scenario.type})"))
    if result.error:
        errors.print(f"episode failed: {result.error}", markup=False)
    for kind, file in files.items():
        console.print(f"{kind:>8}: {file}")
    if result.error:
        raise typer.Exit(1)


ProfiledArg = Annotated[str, typer.Argument(help="Registered controller name (see `controllers`).")]


@app.command()
def profile(
    controller: ProfiledArg,
    scenario: Annotated[
        str, typer.Option("--scenario", help="Scenario or run file, or a built-in name.")
    ] = "lesson",
    overrides: SetOpt = None,
    repeats: Annotated[
        int, typer.Option(min=1, help="Runs of the episode; the fastest counts.")
    ] = 5,
    as_json: Annotated[bool, typer.Option("--json", help="Print the figures as JSON.")] = False,
) -> None:
    """What CONTROLLER costs a tick on the scalar loop: the whole episode and its `compute`."""
    cost = profile_run(
        prepare_run(scenario, controller=controller, overrides=overrides or ()), repeats
    )
    if as_json:
        console.print_json(json.dumps(cost.as_dict()))
        return
    console.print(
        f"{cost.controller} on {cost.scenario} ({cost.status}, {cost.ticks} ticks, best of "
        f"{cost.repeats}): {cost.episode_us:.2f} µs CPU a tick for the episode, "
        f"{cost.compute_us:.2f} µs wall clock in compute",
        markup=False,
        soft_wrap=True,
    )
