"""Built-in kinematic scenarios, by name: the lesson's demo and one per path shape."""

from __future__ import annotations

import math
from collections.abc import Mapping
from types import MappingProxyType
from typing import Any

from localmotion.backends.kinematic.shapes import SHAPE_NAMES

# The lesson's demo: sinusoid, start (-2, -2, 0.2), 1.5 m/s, wheelbase 0.33 m, κmax 1.6, δmax 32°.
LESSON_SCENARIO: dict[str, Any] = {
    "type": "kinematic",
    "path": {"type": "sinusoid"},
    "vehicle": {
        "type": "bicycle",
        "wheelbase_m": 0.33,
        "max_steer_rad": math.radians(32.0),
        "max_curvature_1pm": 1.6,
    },
    "initial_pose": {"x_m": -2.0, "y_m": -2.0, "yaw_rad": 0.2},
    "initial_speed_mps": 1.5,
    "dt_s": 0.02,
    "time_limit_s": 40.0,
}

BUILTIN_SCENARIO_NAMES: tuple[str, ...] = ("lesson", *SHAPE_NAMES)
REVERSING_SHAPES = frozenset({"three_point_turn"})  # built-in shapes with cusps


def builtin_scenario(name: str) -> dict[str, Any] | None:
    """The scenario mapping called `name`, or None: 'lesson', or a shape with default vehicle."""
    if name == "lesson":
        return {k: dict(v) if isinstance(v, dict) else v for k, v in LESSON_SCENARIO.items()}
    if name in SHAPE_NAMES:
        scenario: dict[str, Any] = {"type": "kinematic", "path": {"type": name}}
        if name in REVERSING_SHAPES:
            scenario["vehicle"] = {"type": "bicycle", "max_reverse_speed_mps": 1.0}
        return scenario
    return None


# What the backend declares as its named scenarios (`KinematicBackend.named_scenarios`).
BUILTIN_SCENARIOS: Mapping[str, Mapping[str, Any]] = MappingProxyType(
    {name: builtin_scenario(name) for name in BUILTIN_SCENARIO_NAMES}
)
