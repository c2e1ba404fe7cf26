"""Registries of the controllers and backends that plugins registered."""

from __future__ import annotations

import functools
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Literal, get_args, get_origin

from pydantic import BaseModel

from localmotion.control.controller import Controller, ControllerConfig
from localmotion.hints import did_you_mean
from localmotion.interfaces import Backend, ScenarioConfig
from localmotion.plugins.manager import plugin_manager


class PluginError(ValueError):
    """A plugin registered something invalid, or a name is not registered."""


class UnknownNameError(PluginError):
    """A controller or backend name that no installed plugin registered."""


def registered_name(model: type[BaseModel]) -> str:
    """The name a config model registers: the single value of its `type` Literal."""
    field = model.model_fields.get("type")
    args = get_args(field.annotation) if field is not None else ()
    if field is None or get_origin(field.annotation) is not Literal or len(args) != 1:
        raise PluginError(f"{model.__qualname__}.type must be Literal['<name>'] with one name")
    return str(args[0])


@dataclass(frozen=True)
class Entry:
    """A registered class, its name and the plugin that registered it."""

    name: str
    cls: type
    config: type[BaseModel]
    plugin: str

    @property
    def summary(self) -> str:
        """First line of the class docstring."""
        return (self.cls.__doc__ or "").strip().splitlines()[0] if self.cls.__doc__ else ""


class Registry:
    """Name -> registered class, for one kind of plugin object."""

    def __init__(self, kind: str, entries: dict[str, Entry]) -> None:
        self.kind = kind
        self._entries = dict(sorted(entries.items()))

    def __iter__(self) -> Iterator[Entry]:
        return iter(self._entries.values())

    def __contains__(self, name: object) -> bool:
        return name in self._entries

    def names(self) -> list[str]:
        """Registered names, sorted."""
        return list(self._entries)

    def get(self, name: str) -> Entry:
        """The entry for `name`, or an `UnknownNameError` listing what is installed."""
        try:
            return self._entries[name]
        except KeyError:
            raise UnknownNameError(
                f"Unknown {self.kind} '{name}'.{did_you_mean(name, self.names())} "
                f"Installed: {', '.join(self.names()) or 'none'}"
            ) from None


def _collect(hook_name: str, kind: str, base: type[BaseModel], attr: str) -> Registry:
    entries: dict[str, Entry] = {}
    hook = getattr(plugin_manager().hook, hook_name)
    for impl in hook.get_hookimpls():  # in registration order

        def register(cls: type, plugin: str = impl.plugin_name) -> None:
            config = getattr(cls, attr, None)
            if not (isinstance(config, type) and issubclass(config, base)):
                raise PluginError(
                    f"plugin '{plugin}': {cls.__qualname__}.{attr} must be a subclass of "
                    f"{base.__qualname__}"
                )
            name = registered_name(config)
            if name in entries:
                raise PluginError(
                    f"plugin '{plugin}': {kind} '{name}' is already registered by plugin "
                    f"'{entries[name].plugin}'"
                )
            entries[name] = Entry(name, cls, config, plugin)

        impl.function(register=register)
    return Registry(kind, entries)


@functools.cache
def controllers() -> Registry:
    """Every registered controller."""
    return _collect("localmotion_register_controllers", "controller", ControllerConfig, "Config")


@functools.cache
def backends() -> Registry:
    """Every registered backend."""
    return _collect("localmotion_register_backends", "backend", ScenarioConfig, "Scenario")


def forget() -> None:
    """Drop cached registries (after plugins change)."""
    controllers.cache_clear()
    backends.cache_clear()


def make_controller(config: ControllerConfig) -> Controller:
    """Build the registered controller that `config.type` names."""
    return controllers().get(config.type).cls(config)


def make_backend(name: str) -> Backend:
    """Build the registered backend called `name`."""
    return backends().get(name).cls()
