"""Command-line options that several commands share (same names, same help)."""

from __future__ import annotations

from typing import Annotated

import typer

from localmotion.sweep.executors import EXECUTOR_NAMES

Workers = Annotated[
    int,
    typer.Option(
        "--workers", "-w", show_default=False, help="Local worker processes (default: CPUs)."
    ),
]
ExecutorName = Annotated[
    str, typer.Option(help=f"Where episodes run: {', '.join(EXECUTOR_NAMES)}.")
]
Scheduler = Annotated[
    str | None, typer.Option(help="Dask scheduler address, e.g. tcp://10.0.0.5:8786.")
]
Plots = Annotated[bool, typer.Option(help="Draw the PNG figures.")]
