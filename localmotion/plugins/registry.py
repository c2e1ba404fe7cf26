"""Registries of the controllers and backends that plugins registered.

An entry carries what the rest of localmotion needs to know of a registered class, read from
the class attributes it declares (as gymnasium's `EnvSpec` carries an environment's metadata):
code outside the plugins never names a built-in controller or backend.
"""

from __future__ import annotations

import functools
import importlib.util
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, ClassVar, Generic, Literal, TypeVar, get_args, get_origin

from pydantic import BaseModel

from localmotion.control.controller import Controller, ControllerConfig
from localmotion.control.law import CompiledLaw
from localmotion.errors import (
    ConfigError,
    ControllerError,
    MissingExtraError,
    PluginError,
    UnknownNameError,
)
from localmotion.hints import did_you_mean
from localmotion.interfaces import Backend, ScenarioConfig
from localmotion.plugins.manager import note_problem, plugin_manager, plugins_version

OWN_DISTRIBUTION = "localmotion"  # the installed package whose entry points are the built-ins

__all__ = [
    "BackendEntry",
    "ControllerEntry",
    "Entry",
    "PluginError",
    "Registry",
    "UnknownNameError",
    "backends",
    "controllers",
    "default_controller",
    "make_backend",
    "make_controller",
    "named_scenarios",
]


def registered_name(model: type[BaseModel]) -> str:
    """The name a config model registers: the single value of its `type` Literal."""
    tag = model.model_fields.get("type")
    args = get_args(tag.annotation) if tag is not None else ()
    if tag is None or get_origin(tag.annotation) is not Literal or len(args) != 1:
        raise PluginError(f"{model.__qualname__}.type must be Literal['<name>'] with one name")
    return str(args[0])


def _declared(cls: type, attr: str, kinds: type | tuple[type, ...], default: Any) -> Any:
    """Class attribute `attr` of `cls` (or `default`), checked to be of `kinds`."""
    value = getattr(cls, attr, default)
    if not isinstance(value, kinds):
        raise PluginError(f"{cls.__qualname__}.{attr} must be {_kind_names(kinds)} (got {value!r})")
    return value


def _kind_names(kinds: type | tuple[type, ...]) -> str:
    names = [k.__name__ for k in (kinds if isinstance(kinds, tuple) else (kinds,))]
    return " or ".join("None" if name == "NoneType" else name for name in names)


def _names(cls: type, attr: str) -> tuple[str, ...]:
    """A declared collection of names as a tuple of strings."""
    value = _declared(cls, attr, (tuple, list, set, frozenset), ())
    if not all(isinstance(item, str) for item in value):
        raise PluginError(f"{cls.__qualname__}.{attr} must hold strings (got {value!r})")
    return tuple(value)


@dataclass(frozen=True)
class Entry:
    """A registered class, its name, its config model and the plugin that registered it."""

    config_attr: ClassVar[str] = ""  # the nested config model's attribute on the class
    config_base: ClassVar[type[BaseModel]] = BaseModel

    name: str
    cls: type
    config: type[BaseModel]
    plugin: str
    distribution: str | None = field(default=None, kw_only=True)  # package that installed it

    @property
    def summary(self) -> str:
        """First line of the class docstring ("" without one)."""
        return next(iter((self.cls.__doc__ or "").strip().splitlines()), "")

    @classmethod
    def config_of(cls, registered: type) -> type[BaseModel]:
        """The nested config model of `registered`, or a `PluginError`."""
        config = getattr(registered, cls.config_attr, None)
        if not (isinstance(config, type) and issubclass(config, cls.config_base)):
            raise PluginError(
                f"{registered.__qualname__}.{cls.config_attr} must be a subclass of "
                f"{cls.config_base.__qualname__}"
            )
        return config


@dataclass(frozen=True)
class ControllerEntry(Entry):
    """A registered controller and what it declares.

    `speed_field`: the name of the `Config` field that is the controller's cruise speed
    [m/s] (class attribute `speed_field`; None when it has none). Benchmarks set it from
    `speeds_mps`. `is_default`: the controller a run without a `controller:` section uses
    (class attribute `is_default`; one controller declares it). `reverses`: it drives the
    reversing sections of paths with cusps (class attribute `reverses`; True unless declared
    False). `compiled_law`: the controller's law as the compiled engine runs it (class
    attribute `compiled_law`, a `localmotion.control.CompiledLaw`; None runs it on the scalar
    loop only).
    """

    config_attr: ClassVar[str] = "Config"
    config_base: ClassVar[type[BaseModel]] = ControllerConfig

    speed_field: str | None = None
    is_default: bool = False
    reverses: bool = True
    compiled_law: CompiledLaw | None = None

    @classmethod
    def of(cls, controller: type, plugin: str = "", **kwargs: Any) -> ControllerEntry:
        """The entry of controller class `controller` (registered or not)."""
        config = cls.config_of(controller)
        speed = _declared(controller, "speed_field", (str, type(None)), None)
        if speed is not None and speed not in config.model_fields:
            raise PluginError(
                f"{controller.__qualname__}.speed_field: '{speed}' is not a field of its "
                f"Config.{did_you_mean(speed, config.model_fields)}"
            )
        default = _declared(controller, "is_default", bool, False)
        reverse = _declared(controller, "reverses", bool, True)
        law = _declared(controller, "compiled_law", (CompiledLaw, type(None)), None)
        name = registered_name(config)
        return cls(name, controller, config, plugin, speed, default, reverse, law, **kwargs)


@dataclass(frozen=True)
class BackendEntry(Entry):
    """A registered backend and what it declares (class attributes of the same names).

    `runs_in_own_process`: the simulator allows one simulation per process (libsumo), so
    each episode runs in a fresh interpreter. `extra`: the localmotion extra that installs
    its simulator; `requires`: the modules it imports when used (checked without importing).
    `length_extras`: the observation extras that are lengths [m]; the metrics add their RMS
    and max |·| (`rms_<name>`, `max_abs_<name>`). `named_scenarios`: scenarios a user can
    give by name (`localmotion run lesson`), name -> scenario mapping. `batchable`: its
    episodes are the kinematic vehicle models the compiled engine (`localmotion.run.batch`)
    runs, so a benchmark may hand them to it.
    """

    config_attr: ClassVar[str] = "Scenario"
    config_base: ClassVar[type[BaseModel]] = ScenarioConfig

    runs_in_own_process: bool = False
    extra: str | None = None
    requires: tuple[str, ...] = ()
    length_extras: tuple[str, ...] = ()
    named_scenarios: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    batchable: bool = False

    @classmethod
    def of(cls, backend: type, plugin: str = "", **kwargs: Any) -> BackendEntry:
        """The entry of backend class `backend` (registered or not)."""
        config = cls.config_of(backend)
        return cls(
            registered_name(config),
            backend,
            config,
            plugin,
            **kwargs,
            runs_in_own_process=_declared(backend, "runs_in_own_process", bool, False),
            extra=_declared(backend, "extra", (str, type(None)), None),
            requires=_names(backend, "requires"),
            length_extras=_names(backend, "length_extras"),
            named_scenarios=_named_scenarios(backend, registered_name(config)),
            batchable=_declared(backend, "batchable", bool, False),
        )

    def missing(self) -> MissingExtraError | None:
        """Why this backend cannot run here (a module it requires is absent), or None."""
        absent = [m for m in self.requires if importlib.util.find_spec(m) is None]
        if not absent:
            return None
        return MissingExtraError(f"backend '{self.name}'", self.extra, ", ".join(absent))


def _named_scenarios(backend: type, name: str) -> Mapping[str, Mapping[str, Any]]:
    """The declared named scenarios, each a mapping whose `type` is the backend's name."""
    scenarios = _declared(backend, "named_scenarios", Mapping, {})
    for label, data in scenarios.items():
        if not (isinstance(label, str) and isinstance(data, Mapping)):
            raise PluginError(
                f"{backend.__qualname__}.named_scenarios must map names to scenario mappings "
                f"(got {label!r}: {data!r})"
            )
        if data.get("type") != name:
            raise PluginError(
                f"{backend.__qualname__}.named_scenarios['{label}'].type must be '{name}' "
                f"(got {data.get('type')!r})"
            )
    return MappingProxyType(dict(scenarios))


E = TypeVar("E", bound=Entry)


class Registry(Generic[E]):
    """Name -> registered class, for one kind of plugin object."""

    def __init__(self, kind: str, entries: dict[str, E]) -> None:
        self.kind = kind
        self._entries = dict(sorted(entries.items()))

    def __iter__(self) -> Iterator[E]:
        return iter(self._entries.values())

    def __contains__(self, name: object) -> bool:
        return name in self._entries

    def names(self) -> list[str]:
        """Registered names, sorted."""
        return list(self._entries)

    def builtin(self) -> list[E]:
        """The entries that localmotion's own entry points registered, by name."""
        return [entry for entry in self if entry.distribution == OWN_DISTRIBUTION]

    def get(self, name: str) -> E:
        """The entry for `name`, or an `UnknownNameError` listing what is installed."""
        try:
            return self._entries[name]
        except KeyError:
            raise UnknownNameError(
                f"Unknown {self.kind} '{name}'.{did_you_mean(name, self.names())} "
                f"Installed: {', '.join(self.names()) or 'none'}"
            ) from None


def _collect(hook_name: str, kind: str, make: Callable[..., E]) -> Registry[E]:
    entries: dict[str, E] = {}
    pm = plugin_manager()
    installed_by = {id(plugin): dist.project_name for plugin, dist in pm.list_plugin_distinfo()}
    for impl in getattr(pm.hook, hook_name).get_hookimpls():  # in registration order

        def register(
            cls: type,
            plugin: str = impl.plugin_name,
            distribution: str | None = installed_by.get(id(impl.plugin)),
        ) -> None:
            try:
                entry = make(cls, plugin, distribution=distribution)
            except PluginError as exc:
                raise PluginError(f"plugin '{plugin}': {exc}") from None
            if entry.name in entries:
                raise PluginError(
                    f"plugin '{plugin}': {kind} '{entry.name}' is already registered by plugin "
                    f"'{entries[entry.name].plugin}'"
                )
            entries[entry.name] = entry

        before = set(entries)
        try:
            impl.function(register=register)
        except Exception as exc:  # that plugin is left out; the others still register
            for name in set(entries) - before:
                del entries[name]
            detail = str(exc).removeprefix(f"plugin '{impl.plugin_name}': ")
            note_problem(
                f"plugin '{impl.plugin_name}' registers no {kind}: {hook_name} raised "
                f"{type(exc).__name__}: {detail}"
            )
    return Registry(kind, entries)


@functools.lru_cache(maxsize=1)
def _controllers(version: int) -> Registry[ControllerEntry]:
    return _collect("localmotion_register_controllers", "controller", ControllerEntry.of)


@functools.lru_cache(maxsize=1)
def _backends(version: int) -> Registry[BackendEntry]:
    return _collect("localmotion_register_backends", "backend", BackendEntry.of)


def controllers() -> Registry[ControllerEntry]:
    """Every registered controller."""
    return _controllers(plugins_version())


def backends() -> Registry[BackendEntry]:
    """Every registered backend."""
    return _backends(plugins_version())


def named_scenarios() -> dict[str, Mapping[str, Any]]:
    """Every scenario a registered backend names, name -> scenario mapping (backends by name).

    Two backends naming the same scenario is a `PluginError`.
    """
    found: dict[str, Mapping[str, Any]] = {}
    for entry in backends():
        for label, data in entry.named_scenarios.items():
            if label in found:
                raise PluginError(
                    f"scenario '{label}' is named by backends '{found[label]['type']}' and "
                    f"'{entry.name}'"
                )
            found[label] = data
    return found


def default_controller() -> ControllerEntry:
    """The one registered controller that declares `is_default`, or a `ConfigError`."""
    chosen = [entry for entry in controllers() if entry.is_default]
    if len(chosen) != 1:
        which = ", ".join(entry.name for entry in chosen) or "none is installed"
        raise ConfigError(
            f"controller: not given, and no single default controller ({which}); "
            f"set controller.type to one of: {', '.join(controllers().names()) or 'none'}"
        )
    return chosen[0]


def make_controller(config: ControllerConfig) -> Controller:
    """Build the registered controller that `config.type` names; an exception in its
    `__init__` is a `ControllerError` naming it."""
    cls = controllers().get(config.type).cls
    try:
        return cls(config)
    except (Exception, SystemExit) as exc:  # sys.exit() in a plugin is its failure too
        raise ControllerError.raised(config.type, "__init__", exc) from exc


def make_backend(name: str) -> Backend:
    """Build the registered backend called `name`."""
    return backends().get(name).cls()
