"""Errors of the SUMO backend, and the lazy import of SUMO's Python packages."""

from __future__ import annotations

from collections.abc import Iterable
from types import ModuleType

from localmotion.errors import ConfigError, SimulatorError, import_extra
from localmotion.hints import did_you_mean


class SumoInputError(ConfigError):
    """A scenario input SUMO cannot use: names the field, the bad value and what is allowed.

    With `choices`, the message ends in a did-you-mean for the closest one.
    """

    def __init__(
        self,
        field: str,
        value: object,
        problem: str,
        allowed: str,
        choices: Iterable[str] = (),
    ) -> None:
        self.field = field
        self.value = value
        hint = did_you_mean(str(value), choices)
        super().__init__(f"{field}: {value!r} {problem}; {allowed}{hint}")


class SumoStartError(SimulatorError):
    """SUMO refused the scenario's files or options, or the ego (the message holds SUMO's own
    error, on one line)."""


def some(names: Iterable[str], limit: int = 8) -> str:
    """Up to `limit` names, comma-separated, with '…' when there are more."""
    names = sorted(names)
    shown = ", ".join(names[:limit])
    return shown + (", …" if len(names) > limit else "") if names else "none"


def import_sumo(module: str) -> ModuleType:
    """Import `libsumo`, `traci` or `sumolib`, or raise the `MissingExtraError` for `sumo`."""
    return import_extra(module, "the SUMO backend", "sumo")
