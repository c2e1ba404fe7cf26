"""Episodes the compiled and batched engines are checked on against the scalar loop: the
built-in laws, three vehicles (one saturating its limits), the built-in shapes, random
polylines and starts."""

from __future__ import annotations

import math

from hypothesis import strategies as st

from localmotion.backends.kinematic.builtin import builtin_scenario
from localmotion.config.loading import load_run
from localmotion.run.tasks import EpisodeTask

VEHICLES = {
    "bicycle": None,  # the scenario's own
    "unicycle": {"type": "unicycle", "max_yaw_rate_radps": 1.2, "max_curvature_1pm": 2.5},
    # steering and speed limits that bind: saturation, a slow start, missed goals
    "saturated": {
        "type": "bicycle",
        "max_steer_rad": 0.3,
        "max_steer_rate_radps": 0.8,
        "max_accel_mps2": 0.6,
        "max_reverse_speed_mps": 1.0,
    },
}
BUILT_IN = (
    "pure_pursuit",
    "pure_pursuit_circle",
    "adaptive_pure_pursuit",
    "regulated_pure_pursuit",
    "stanley",
)


def close(a: object, b: object) -> bool:
    """Equal to 1e-9 (relative above 1), NaN equal to NaN; other values exactly equal."""
    if isinstance(a, float) and isinstance(b, float):
        if math.isnan(a) or math.isnan(b):
            return math.isnan(a) and math.isnan(b)
        return abs(a - b) <= 1e-9 * max(1.0, abs(a))
    return a == b


def builtin_task(shape: str, vehicle: str, controller: str, seed: int) -> EpisodeTask:
    """A built-in shape's scenario, its start perturbed, on `vehicle` (a key of VEHICLES)."""
    scenario = builtin_scenario(shape)
    assert scenario is not None
    scenario["perturbation"] = {"lateral_std_m": 0.2, "yaw_std_rad": 0.1}
    if VEHICLES[vehicle] is not None:
        scenario["vehicle"] = VEHICLES[vehicle]
    config = load_run({"scenario": scenario, "controller": {"type": controller}, "seed": seed})
    return EpisodeTask(config.scenario, config.controller, seed)


@st.composite
def random_episode(draw: st.DrawFn) -> tuple[dict[str, object], str]:
    """A sparse random polyline (no cusps), a start pose anywhere near its start, a vehicle."""
    points, heading = [(0.0, 0.0)], draw(st.floats(-math.pi, math.pi))
    for _ in range(draw(st.integers(1, 10))):
        heading += draw(st.floats(-1.2, 1.2))
        length = draw(st.floats(0.4, 5.0))
        x, y = points[-1]
        points.append((x + length * math.cos(heading), y + length * math.sin(heading)))
    pose = {
        "x_m": draw(st.floats(-3.0, 3.0)),
        "y_m": draw(st.floats(-3.0, 3.0)),
        "yaw_rad": draw(st.floats(-math.pi, math.pi)),
    }
    vehicle = draw(st.sampled_from(["bicycle", "unicycle", "saturated"]))
    scenario = {
        "type": "kinematic",
        "path": {"type": "waypoints", "points": points},
        "initial_pose": pose,
        "time_limit_s": 20.0,
    }
    if VEHICLES[vehicle] is not None:
        scenario["vehicle"] = VEHICLES[vehicle]
    return scenario, vehicle
