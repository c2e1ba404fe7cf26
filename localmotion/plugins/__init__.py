"""Plugin layer: hookspecs, the plugin manager and the controller/backend registries."""

from localmotion.errors import PluginError, UnknownNameError
from localmotion.plugins.hookspecs import hookimpl
from localmotion.plugins.manager import plugin_manager, register_plugin, reload_plugins
from localmotion.plugins.registry import (
    BackendEntry,
    ControllerEntry,
    backends,
    controllers,
    make_backend,
    make_controller,
)

__all__ = [
    "BackendEntry",
    "ControllerEntry",
    "PluginError",
    "UnknownNameError",
    "backends",
    "controllers",
    "hookimpl",
    "make_backend",
    "make_controller",
    "plugin_manager",
    "register_plugin",
    "reload_plugins",
]
