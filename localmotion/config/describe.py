"""Config values and defaults as a reader would type them in a run file.

Shared by `localmotion controllers` / `backends` and the documentation's generated reference,
so both show a default the same way (`1.5708 (= 90°)`, `true`, `null`, `inf`).
"""

from __future__ import annotations

import enum
import math
from pathlib import PurePath
from typing import Any

from pydantic import BaseModel
from pydantic.fields import FieldInfo
from pydantic_core import PydanticUndefined


def format_value(value: Any, name: str = "") -> str:
    """A default value as a reader would type it in a config file."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, enum.Enum):
        return format_value(value.value)
    if isinstance(value, float):
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        text = repr(value) if len(repr(value)) <= 8 else f"{value:.6g}"
        if name.endswith(("_rad", "_radps")) and value != 0:
            text += f" (= {math.degrees(value):.4g}°)"
        return text
    if isinstance(value, str):
        return repr(value)
    if isinstance(value, PurePath):
        return str(value)
    if isinstance(value, (list, tuple, set, frozenset)):
        return "[" + ", ".join(format_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k}: {format_value(v)}" for k, v in value.items()) + "}"
    return repr(value)


def default_text(name: str, field: FieldInfo) -> str:
    """A field's default: the value, `(required)`, or for a nested section its `type`."""
    if field.default is not PydanticUndefined:
        return format_value(field.default, name)
    if field.default_factory is None:
        return "(required)"
    value = field.default_factory()  # type: ignore[call-arg]
    if isinstance(value, BaseModel):
        kind = getattr(value, "type", None)
        return f"{{type: {kind}}}" if isinstance(kind, str) else "(defaults)"
    return format_value(value, name)
