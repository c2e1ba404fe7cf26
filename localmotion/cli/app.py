"""The `localmotion` command line."""

from __future__ import annotations

import sys
from collections.abc import Sequence
from pathlib import Path as FilePath
from typing import Annotated, Any

import typer
from pydantic import BaseModel
from pydantic_core import PydanticUndefined
from rich.console import Console
from rich.markup import escape
from rich.table import Table

from localmotion.config.loading import (
    MAX_SEED,
    ConfigError,
    apply_overrides,
    check_inputs,
    load_run,
    switch_controller,
)
from localmotion.errors import UsageError
from localmotion.plugins import backends, controllers, make_backend, make_controller
from localmotion.plugins.registry import Entry, named_scenarios
from localmotion.run.episode import run_episode
from localmotion.run.output import write_episode
from localmotion.run.scenarios import scenario_ref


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

SUMMARY_METRICS = (
    "status",
    "time_to_goal_s",
    "rms_cross_track_m",
    "max_cross_track_m",
    "rms_heading_error_rad",
    "rms_curvature_rate_1pms",
    "collisions",
    "mean_compute_us",
)


def _fields_table(model: type[BaseModel]) -> Table:
    table = Table(show_edge=False, pad_edge=False, box=None)
    for header in ("field", "default", "description"):
        table.add_column(header, style="cyan" if header == "field" else None)
    for name, field in model.model_fields.items():
        if name == "type":
            continue
        if field.default is not PydanticUndefined:
            default = repr(field.default)
        elif field.default_factory is not None:
            default = type(field.default_factory()).__name__  # type: ignore[call-arg]
        else:
            default = "(required)"
        table.add_row(name, escape(default), escape(field.description or ""))
    return table


def _show_entries(entries: list[Entry], kind: str) -> None:
    if not entries:
        console.print(f"No {kind}s installed.")
    for entry in entries:
        console.print(
            f"[bold]{entry.name}[/bold]  [dim](plugin {escape(entry.plugin)})[/dim]\n"
            f"  {escape(entry.summary)}"
        )
        console.print(_fields_table(entry.config))
        console.print()


@app.command("controllers")
def list_controllers() -> None:
    """List the registered controllers with their config fields and defaults."""
    _show_entries(list(controllers()), "controller")


@app.command("backends")
def list_backends() -> None:
    """List the registered backends with their scenario fields and defaults."""
    _show_entries(list(backends()), "backend")


@app.command("scenarios")
def list_scenarios() -> None:
    """List the built-in scenarios (named by the backends) that `localmotion run NAME` accepts."""
    for name in named_scenarios():
        console.print(name)


def _flag_override(flag: str, field: str, value: object, scenario_type: str) -> str:
    """`scenario.<field>=<value>` if the scenario's backend has `field`, else a clear error
    (a missing or unknown backend is left for the run file's validation to report)."""
    if scenario_type not in backends():
        return f"scenario.{field}={value}"
    model = backends().get(scenario_type).config
    if field not in model.model_fields:
        able = [e.name for e in backends() if field in e.config.model_fields]
        raise ConfigError(
            f"{flag}: backend '{scenario_type}' does not support it; backends that do: "
            f"{', '.join(able) or 'none installed'}"
        )
    return f"scenario.{field}={value}"


@app.command()
def run(
    scenario: Annotated[
        str,
        typer.Argument(
            help="Scenario or run file (.yaml/.toml), or a built-in name (see `scenarios`).",
        ),
    ] = "lesson",
    controller: Annotated[
        str | None,
        typer.Option("--controller", "-c", help="Registered controller name (see `controllers`)."),
    ] = None,
    overrides: Annotated[
        list[str] | None,
        typer.Option(
            "--set",
            "-s",
            metavar="KEY=VALUE",
            help="Override a field, e.g. lookahead_m=2 or scenario.dt_s=0.05 (repeatable).",
        ),
    ] = None,
    seed: Annotated[
        int | None,
        typer.Option(min=0, max=MAX_SEED, help="Episode seed (default: the file's, or 0)."),
    ] = None,
    out: Annotated[
        FilePath | None,
        typer.Option(
            "--out", "-o", help="Output folder (default: localmotion-out/SCENARIO-CONTROLLER)."
        ),
    ] = None,
    plot: Annotated[bool, typer.Option(help="Write plot.png.")] = True,
    record: Annotated[
        FilePath | None, typer.Option(help="Render the episode to a GIF/MP4 (backends that can).")
    ] = None,
    gui: Annotated[
        bool, typer.Option(help="Show the simulator's GUI (backends that have one).")
    ] = False,
) -> None:
    """Run one controller on one scenario; write log.csv, metrics.json and plot.png."""
    try:
        name, data, base_dir = scenario_ref(scenario, FilePath.cwd())
    except ConfigError as exc:
        raise ConfigError(f"SCENARIO: {exc}") from None
    if controller is not None:
        data, dropped = switch_controller(data, controller)
        if dropped:
            errors.print(
                f"note: {controller} has no {', '.join(dropped)}; those keys of the file's "
                "controller section are not used",
                markup=False,
            )
    sets = list(overrides or [])
    if seed is not None:
        sets.append(f"seed={seed}")
    data = apply_overrides(data, sets)
    section = data.get("scenario")
    scenario_type = str(section.get("type", "")) if isinstance(section, dict) else ""
    flags = [
        _flag_override("--record", "record_path", record.resolve(), scenario_type)
        if record
        else None,
        _flag_override("--gui", "gui", "true", scenario_type) if gui else None,
    ]
    data = apply_overrides(data, [f for f in flags if f])
    config = load_run(data, base_dir)
    check_inputs(config.scenario, "scenario")
    out_dir = out or FilePath("localmotion-out") / f"{name}-{config.controller.type}"
    result = run_episode(
        make_backend(config.scenario.type),
        config.scenario,
        make_controller(config.controller),
        config.seed,
    )
    info = {
        "scenario": name,
        "backend": config.scenario.type,
        "controller": config.controller.model_dump(mode="json"),
        "seed": config.seed,
    }
    files = write_episode(result, out_dir, f"{config.controller.type} on {name}", info, plot)
    table = Table(title=f"{config.controller.type} on {name} ({config.scenario.type})")
    table.add_column("metric")
    table.add_column("value", justify="right")
    for key in SUMMARY_METRICS:
        value = result.metrics.get(key)
        table.add_row(key, f"{value:.4g}" if isinstance(value, float) else str(value))
    console.print(table)
    if result.error:
        errors.print(f"episode failed: {result.error}", markup=False)
    for kind, file in files.items():
        console.print(f"{kind:>8}: {file}")
    if result.error:
        raise typer.Exit(1)
