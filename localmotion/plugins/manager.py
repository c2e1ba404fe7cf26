"""The plugin manager: hookspecs plus every plugin installed under the `localmotion` group."""

from __future__ import annotations

import functools
import os

import pluggy

from localmotion.plugins import hookspecs

ENTRY_POINT_GROUP = "localmotion"
BLOCK_ENV_VAR = "LOCALMOTION_BLOCK_PLUGINS"  # comma-separated entry-point names not to load

_changes = [0]  # bumped whenever the set of plugins changes; registries rebuild on a new value


def blocked_plugins() -> list[str]:
    """Entry-point names listed in $LOCALMOTION_BLOCK_PLUGINS."""
    return [name.strip() for name in os.environ.get(BLOCK_ENV_VAR, "").split(",") if name.strip()]


def plugins_version() -> int:
    """A number that changes whenever plugins are registered, unregistered or reloaded."""
    return _changes[0]


def _changed() -> None:
    _changes[0] += 1


@functools.cache
def plugin_manager() -> pluggy.PluginManager:
    """The process-wide plugin manager, loading entry points on first use."""
    pm = pluggy.PluginManager(hookspecs.PROJECT)
    pm.add_hookspecs(hookspecs)
    for name in blocked_plugins():
        pm.set_blocked(name)
    pm.load_setuptools_entrypoints(ENTRY_POINT_GROUP)
    pm.check_pending()
    return pm


def register_plugin(plugin: object, name: str | None = None) -> None:
    """Register an in-process plugin (a module or object with hook implementations)."""
    plugin_manager().register(plugin, name)
    _changed()
    plugin_manager().check_pending()


def unregister_plugin(name: str) -> None:
    """Remove an in-process plugin registered under `name`."""
    plugin_manager().unregister(name=name)
    _changed()


def reload_plugins() -> None:
    """Forget all plugins; the next use loads the entry points again (honours the block list)."""
    plugin_manager.cache_clear()
    _changed()
