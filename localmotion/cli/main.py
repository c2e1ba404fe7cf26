"""Entry point of the `localmotion` command: every command module registers on one app."""

from __future__ import annotations

import contextlib
import faulthandler
import sys

from rich.markup import escape

from localmotion.cli import app as core_commands
from localmotion.cli import bench, tune  # noqa: F401 (importing them registers their commands)
from localmotion.errors import LocalmotionError
from localmotion.plugins.manager import plugin_problems


def main() -> None:
    """Run the CLI: a user error (`LocalmotionError`) is one line on stderr and exit code 2;
    anything else is a bug in localmotion and keeps its traceback (exit code 1). Plugins
    left out (they failed to import, or their hook raised) are named once, at the end. A
    crash in native code (a simulator, a compiled controller) names where it happened."""
    with contextlib.suppress(AttributeError, OSError):  # no stderr with a file descriptor
        faulthandler.enable(sys.__stderr__)
    try:
        core_commands.app()
    except LocalmotionError as exc:
        core_commands.errors.print(
            f"[red]error:[/red] {escape(str(exc))}", highlight=False, soft_wrap=True
        )
        sys.exit(2)
    finally:
        for problem in plugin_problems():
            core_commands.errors.print(
                f"[yellow]warning:[/yellow] {escape(problem)}", highlight=False, soft_wrap=True
            )
