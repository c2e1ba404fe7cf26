"""Pydantic validation errors as one line: `field.path: problem (got value)`.

The path is the one the user wrote (`scenario.path.radius_m`, `controllers[0].lookahead_m`):
union tags pydantic puts into its locations are dropped, and an unknown key or type gets a
did-you-mean and the allowed choices. A check of a whole model (a model validator) says which
field it is about by starting its message with `field: ` (a dotted path for a nested field);
the field then joins the path.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Annotated, Any, Literal, get_args, get_origin

from pydantic import BaseModel, Discriminator, ValidationError
from pydantic.fields import FieldInfo
from pydantic_core import ErrorDetails

from localmotion.hints import did_you_mean
from localmotion.plugins.registry import Registry, UnknownNameError

NOT_A_MAPPING = frozenset({"model_type", "model_attributes_type", "dict_type"})


@dataclass(frozen=True)
class RegistryUnion:
    """Marks a union of the configs a registry holds (its unknown names are worded so)."""

    registry: Registry


@dataclass(frozen=True)
class _Slot:
    """What a location can hold: a type with the metadata of the field that declared it."""

    annotation: Any
    metadata: tuple[Any, ...] = ()
    discriminator: str | None = None

    @classmethod
    def of_field(cls, field: FieldInfo) -> _Slot:
        tag = field.discriminator if isinstance(field.discriminator, str) else None
        return cls(field.annotation, tuple(field.metadata), tag)

    @classmethod
    def of_type(cls, annotation: Any) -> _Slot:
        if get_origin(annotation) is not Annotated:
            return cls(annotation)
        inner, *metadata = get_args(annotation)
        tags = [m.discriminator for m in metadata if isinstance(m, FieldInfo)]
        return cls(inner, tuple(metadata), next((t for t in tags if isinstance(t, str)), None))

    @property
    def tagged(self) -> bool:
        """Whether pydantic puts the member's tag into error locations below this slot."""
        return self.discriminator is not None or any(
            isinstance(m, Discriminator | FieldInfo) for m in self.metadata
        )

    @property
    def registry(self) -> Registry | None:
        return next((m.registry for m in self.metadata if isinstance(m, RegistryUnion)), None)


def format_validation_error(exc: ValidationError, model: Any, loc: str) -> str:
    """One error of `exc` (validating `model`, a model class or a type) as one line.

    An unknown key is reported first: it often explains why another field is missing.
    """
    errors = exc.errors()
    err = next((e for e in errors if e["type"] == "extra_forbidden"), errors[0])
    root = _Slot(model) if isinstance(model, type) else _Slot.of_type(model)
    parts, parent, here = _walk(root, err["loc"])
    path = ".".join(p for p in (loc, *parts) if p)
    kind = err["type"]
    if kind == "extra_forbidden":
        allowed = sorted(_fields(parent))
        key = str(err["loc"][-1])
        return f"{path}: unknown key.{did_you_mean(key, allowed)} Allowed: {', '.join(allowed)}"
    if kind.startswith("union_tag"):
        return _tag_message(err, here, path)
    if kind in NOT_A_MAPPING:
        return f"{path}: expected a mapping of keys (got {err['input']!r})"
    message = err["msg"].removeprefix("Value error, ")
    field, sep, rest = message.partition(": ")
    if sep and field.split(".")[0] in _fields(here):  # a model check naming its field
        path, message = f"{path}.{field}" if path else field, rest
    if kind == "missing" or isinstance(err["input"], Mapping):
        return f"{path}: {message}"
    return f"{path}: {message} (got {err['input']!r})"


def _tag_message(err: ErrorDetails, here: _Slot, path: str) -> str:
    ctx = err.get("ctx", {})
    key = str(ctx.get("discriminator", "")).strip("'")
    key = key if key.isidentifier() else here.discriminator or "type"
    registry = here.registry
    if not isinstance(err["input"], Mapping):
        return f"{path}: expected a mapping with a '{key}' key (got {err['input']!r})"
    if err["type"] == "union_tag_not_found":
        installed = ", ".join(registry.names()) if registry else ""
        return f"{path}.{key}: missing" + (
            f"; installed {registry.kind}s: {installed}" if registry else ""
        )
    tag = str(ctx.get("tag"))
    if registry is not None:
        try:
            registry.get(tag)
        except UnknownNameError as unknown:
            return f"{path}.{key}: {unknown}"
    expected = [part.strip().strip("'") for part in str(ctx.get("expected_tags")).split(",")]
    return (
        f"{path}.{key}: unknown {key} '{tag}'.{did_you_mean(tag, expected)} "
        f"Allowed: {', '.join(expected)}"
    )


def _walk(root: _Slot, loc: tuple[Any, ...]) -> tuple[list[str], _Slot, _Slot]:
    """Follow an error location: (parts to show, slot holding the last part, slot at it)."""
    parts: list[str] = []
    parent = here = root
    for part in loc:
        parent = here
        members = _models_in(here.annotation)
        if len(members) == 1 and part in members[0].model_fields:
            parts.append(str(part))
            here = _Slot.of_field(members[0].model_fields[part])
            continue
        chosen = [m for m in members if part in _tags(m)] if here.tagged else []
        if chosen:  # a union member's tag: not part of the user's path
            here = _Slot(chosen[0])
            continue
        parts.append(str(part))  # a list index (the slot's models are still below it) or a key
    return parts, parent, here


def member_fields(root: Any, path: Sequence[str], data: Any, tag: Any) -> list[str] | None:
    """The fields of the model the section at `path` of `data` (validated as `root`, a model
    or a type) would be with `type` `tag`; None where no model there has that tag. Unions on
    the way are resolved by the `type` the data gives them."""
    members, node = _models_in(root), data
    for part in path:
        chosen = _tagged(members, node.get("type") if isinstance(node, Mapping) else None)
        model = members[0] if len(members) == 1 else chosen
        if model is None or part not in model.model_fields:
            return None
        members = _models_in(model.model_fields[part].annotation)
        node = node.get(part) if isinstance(node, Mapping) else None
    model = _tagged(members, tag)
    return None if model is None else list(model.model_fields)


def _tagged(members: list[type[BaseModel]], tag: Any) -> type[BaseModel] | None:
    """The one member whose `type` field is the literal `tag`, if there is one."""
    chosen = [
        m
        for m in members
        if "type" in m.model_fields and tag in get_args(m.model_fields["type"].annotation)
    ]
    return chosen[0] if len(chosen) == 1 else None


def _fields(slot: _Slot) -> list[str]:
    members = _models_in(slot.annotation)
    return list(members[0].model_fields) if len(members) == 1 else []


def _tags(model: type[BaseModel]) -> set[Any]:
    """The values of the model's Literal fields (the tags a union can select it by)."""
    return {
        value
        for field in model.model_fields.values()
        if get_origin(field.annotation) is Literal
        for value in get_args(field.annotation)
    }


def _models_in(annotation: Any) -> list[type[BaseModel]]:
    """The pydantic models an annotation can hold (through Optional, unions, lists)."""
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return [annotation]
    found: list[type[BaseModel]] = []
    for arg in get_args(annotation):
        found.extend(m for m in _models_in(arg) if m not in found)
    return found
