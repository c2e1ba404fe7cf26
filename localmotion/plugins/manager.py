"""The plugin manager: hookspecs plus every plugin installed under the `localmotion` group."""

from __future__ import annotations

import functools
import importlib.metadata
import os

import pluggy

from localmotion.plugins import hookspecs

ENTRY_POINT_GROUP = "localmotion"
BLOCK_ENV_VAR = "LOCALMOTION_BLOCK_PLUGINS"  # comma-separated entry-point names not to load

_changes = [0]  # bumped whenever the set of plugins changes; registries rebuild on a new value
# What went wrong with plugins, one line each, in order: loading the entry points (until
# they are reloaded), and calling the hooks (until the set of plugins changes).
_load_problems: dict[str, None] = {}
_hook_problems: dict[str, None] = {}


def blocked_plugins() -> list[str]:
    """Entry-point names listed in $LOCALMOTION_BLOCK_PLUGINS."""
    return [name.strip() for name in os.environ.get(BLOCK_ENV_VAR, "").split(",") if name.strip()]


def plugins_version() -> int:
    """A number that changes whenever plugins are registered, unregistered or reloaded."""
    return _changes[0]


def _changed() -> None:
    _changes[0] += 1
    _hook_problems.clear()  # the registries rebuild, and note them again


def plugin_problems() -> list[str]:
    """The plugins left out so far (one that failed to import, or whose hook raised), one
    line each; the rest of localmotion works without them."""
    return [*_load_problems, *_hook_problems]


def note_problem(message: str, loading: bool = False) -> None:
    """Record that a plugin was left out, and why (one line), by its entry point's `loading`
    or by a hook."""
    (_load_problems if loading else _hook_problems)[" ".join(message.split())] = None


@functools.cache
def plugin_manager() -> pluggy.PluginManager:
    """The process-wide plugin manager, loading entry points on first use; an entry point
    that fails to import is blocked and noted (`plugin_problems`), the others load."""
    pm = pluggy.PluginManager(hookspecs.PROJECT)
    pm.add_hookspecs(hookspecs)
    for name in blocked_plugins():
        pm.set_blocked(name)
    for entry_point in importlib.metadata.entry_points(group=ENTRY_POINT_GROUP):
        if pm.is_blocked(entry_point.name):
            continue
        try:
            entry_point.load()  # imported once: pluggy's own load below finds it in sys.modules
        except Exception as exc:
            pm.set_blocked(entry_point.name)
            note_problem(
                f"plugin '{entry_point.name}' ({entry_point.value}) is not loaded: it raised "
                f"{type(exc).__name__}: {exc}",
                loading=True,
            )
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
    _load_problems.clear()
    _changed()
