"""The hooks a localmotion plugin can implement."""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

import pluggy

if TYPE_CHECKING:
    from localmotion.control.controller import Controller
    from localmotion.interfaces import Backend

PROJECT = "localmotion"
hookspec = pluggy.HookspecMarker(PROJECT)
hookimpl = pluggy.HookimplMarker(PROJECT)


@hookspec
def localmotion_register_controllers(register: Callable[[type[Controller]], None]) -> None:
    """Register controller classes by calling `register(ControllerClass)` for each."""


@hookspec
def localmotion_register_backends(register: Callable[[type[Backend]], None]) -> None:
    """Register simulation backend classes by calling `register(BackendClass)` for each."""
