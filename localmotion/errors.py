"""The user-error hierarchy (standard library only, so every layer may raise these).

A `LocalmotionError` is the user's to fix: bad config, a bad input file, a missing extra, a
simulator that refuses the scenario. The CLI prints it as one line and exits with code 2.
Anything else that escapes is a bug in localmotion and keeps its traceback.
"""

from __future__ import annotations

import importlib
from types import ModuleType


class LocalmotionError(Exception):
    """Base of every error the user can fix; the message is one line saying what and where.

    It pickles as its type, message and attributes, whatever its subclass's `__init__` takes, so
    that it crosses from a worker process to the one that reports it.
    """

    def __reduce__(self) -> tuple[object, ...]:
        return (_rebuilt, (type(self), str(self), self.__dict__))


def _rebuilt(
    kind: type[LocalmotionError], message: str, attributes: dict[str, object]
) -> LocalmotionError:
    """A `kind` error with `message` and `attributes`, made without calling its `__init__`."""
    error = kind.__new__(kind)
    Exception.__init__(error, message)
    error.__dict__.update(attributes)
    return error


class ConfigError(LocalmotionError, ValueError):
    """A configuration value, option or file content that does not validate."""


class InputFileError(ConfigError):
    """A file that cannot be read or parsed; the message names the file."""

    def __init__(self, file: object, problem: str) -> None:
        self.file = file
        super().__init__(f"{file}: {problem}")


class UnknownNameError(ConfigError):
    """A name (controller, backend, scenario, shape…) that nothing registered."""


class PluginError(LocalmotionError, ValueError):
    """A plugin registered something invalid."""


def clipped(text: str, max_chars: int = 40) -> str:
    """`text`, cut to `max_chars` characters with "..." where it is longer (for quoting a
    user's value in a one-line message)."""
    return text if len(text) <= max_chars else text[: max_chars - 3] + "..."


def install_line(extra: str) -> str:
    """The command that installs one of localmotion's extras."""
    return f"python3 -m pip install 'localmotion[{extra}]'"


class MissingExtraError(LocalmotionError, ImportError):
    """An optional dependency is not installed; the message carries its install line.

    `extra` is the localmotion extra that installs it (None for a third-party plugin's own
    dependency: the message then names the missing modules only).
    """

    def __init__(self, feature: str, extra: str | None, missing: str | None = None) -> None:
        self.feature = feature
        self.extra = extra
        self.missing = missing
        if extra is None:
            super().__init__(f"{feature} needs {missing or 'a module'}, which is not installed")
            return
        detail = f" ({missing} is missing)" if missing else ""
        super().__init__(f"{feature} needs the '{extra}' extra{detail}: {install_line(extra)}")


def import_extra(module: str, feature: str, extra: str | None) -> ModuleType:
    """Import `module` for `feature`, or raise the `MissingExtraError` naming `extra`."""
    try:
        return importlib.import_module(module)
    except ImportError:
        raise MissingExtraError(feature, extra, module) from None


class SimulatorError(LocalmotionError, RuntimeError):
    """A simulator failed to start or rejected the scenario."""


class UsageError(LocalmotionError, ValueError):
    """A command-line option or API argument that cannot be used as given."""


class ControllerError(LocalmotionError, RuntimeError):
    """A controller raised, or returned something other than a `Command`; the message names
    the controller, the method and what happened."""

    def __init__(self, controller: str, method: str, problem: str) -> None:
        self.controller = controller
        self.method = method
        super().__init__(f"controller '{controller}' {method}: {problem}")

    @classmethod
    def raised(cls, controller: str, method: str, exc: BaseException) -> ControllerError:
        """The error for an exception `exc` raised by `controller`'s `method`."""
        detail = " ".join(str(exc).split())
        return cls(
            controller, method, f"raised {type(exc).__name__}" + f": {detail}" * bool(detail)
        )


class DiskFullError(LocalmotionError, OSError):
    """An output could not be written for want of room (no space left, a file-size limit or
    a quota); what was written is kept, so the run can resume."""
