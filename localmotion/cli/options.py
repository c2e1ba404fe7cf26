"""Command-line options that several commands share (same names, same help)."""

from __future__ import annotations

import math
import os
import re
from typing import Annotated

import typer

from localmotion.sweep.executors import EXECUTOR_NAMES, check_workers

SCHEDULER_PROTOCOLS = ("tcp", "tls", "inproc", "ucx", "ws", "wss")
_SCHEDULER = re.compile(
    rf"^(?:(?:{'|'.join(SCHEDULER_PROTOCOLS)})://)?[^\s/:]+(?::\d{{1,5}})?(?:/\S*)?$"
)


def scheduler_address(value: str | None) -> str | None:
    """A Dask scheduler address, `[PROTOCOL://]HOST[:PORT]`, or a one-line error."""
    if value is not None and not _SCHEDULER.match(value):
        raise typer.BadParameter(
            f"{value!r} is not a scheduler address; expected [PROTOCOL://]HOST[:PORT] such as "
            f"tcp://10.0.0.5:8786 (protocols: {', '.join(SCHEDULER_PROTOCOLS)})"
        )
    return value


def worker_count(workers: int | None) -> int:
    """The `--workers` in force: as given, else one per CPU; below 1 is a `UsageError`
    whatever the executor (inline runs one episode at a time but still refuses it)."""
    return (os.cpu_count() or 1) if workers is None else check_workers(workers)


def episode_limit(value: float) -> float:
    """A positive, finite `--episode-timeout` [s], or a one-line error."""
    if not (math.isfinite(value) and value > 0):
        raise typer.BadParameter(f"{value:g} is not a positive number of seconds")
    return value


EpisodeLimit = Annotated[
    float,
    typer.Option(
        "--episode-timeout",
        callback=episode_limit,
        metavar="SECONDS",
        help="Wall-clock limit of one episode [s]; an episode past it is recorded as an "
        "error ('timed out after N s') and the others go on.",
    ),
]
Workers = Annotated[
    int | None,
    typer.Option(
        "--workers",
        "-w",
        show_default=False,
        help="Local worker processes, 1 or more (default: one per CPU).",
    ),
]
ExecutorName = Annotated[
    str, typer.Option(help=f"Where episodes run: {', '.join(EXECUTOR_NAMES)}.")
]
Scheduler = Annotated[
    str | None,
    typer.Option(
        callback=scheduler_address,
        help="Dask scheduler address, e.g. tcp://10.0.0.5:8786; without it, --executor dask "
        "starts a local cluster of --workers processes.",
    ),
]
Plots = Annotated[bool, typer.Option(help="Draw the PNG figures.")]
Engine = Annotated[
    str,
    typer.Option(
        help="auto: the compiled kinematic engine for the episodes it applies to, the executor "
        "for the rest; scalar: every episode on the executor."
    ),
]
