"""Errors of the SUMO backend, and the lazy import of SUMO's Python packages."""

from __future__ import annotations

import importlib
from collections.abc import Iterable
from types import ModuleType

from localmotion.errors import ConfigError, MissingExtraError, SimulatorError
from localmotion.hints import closest_match


class SumoInputError(ConfigError):
    """A scenario input SUMO cannot use: names the field, the bad value and what is allowed."""

    def __init__(self, field: str, value: object, problem: str, allowed: str) -> None:
        self.field = field
        self.value = value
        super().__init__(f"{field}: {value!r} {problem}; {allowed}")


class SumoNotInstalledError(MissingExtraError):
    """SUMO's Python packages are missing."""


class SumoStartError(SimulatorError):
    """SUMO refused the scenario's files or options, or the ego (the message holds SUMO's own
    error, on one line)."""


def did_you_mean(name: str, choices: Iterable[str]) -> str:
    """' (did you mean 'x'?)' for the closest choice, or ''."""
    close = closest_match(name, choices)
    return f" (did you mean {close!r}?)" if close else ""


def some(names: Iterable[str], limit: int = 8) -> str:
    """Up to `limit` names, comma-separated, with '…' when there are more."""
    names = sorted(names)
    shown = ", ".join(names[:limit])
    return shown + (", …" if len(names) > limit else "") if names else "none"


def import_sumo(module: str) -> ModuleType:
    """Import `libsumo`, `traci` or `sumolib`, or say which extra to install."""
    try:
        return importlib.import_module(module)
    except ImportError as exc:
        raise SumoNotInstalledError("The SUMO backend", "sumo", f"{module}: {exc}") from None
