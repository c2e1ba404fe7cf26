"""Building the gymnasium environment of a highway scenario (imported lazily: highway-env and
gymnasium load when an environment is made, never at import time)."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from localmotion.errors import import_extra

if TYPE_CHECKING:
    from localmotion.backends.highway.config import HighwayScenario


def import_gymnasium() -> Any:
    """gymnasium with highway-env's environments registered, or a `MissingExtraError`."""
    gymnasium = import_extra("gymnasium", "the highway backend", "highway")
    import_extra("highway_env", "the highway backend", "highway")  # registers the environments
    return gymnasium


def make_env(scenario: HighwayScenario) -> Any:
    """The gymnasium environment of `scenario`, configured for the backend to drive."""
    gymnasium = import_gymnasium()
    config = {
        **scenario.env.env_overrides(),
        "action": action_config(scenario),
        "offscreen_rendering": True,
        "duration": scenario.time_limit_s + 1.0,  # the backend ends episodes, not the env
    }
    if scenario.env_observation == "none":
        config["observation"] = {"type": "AttributesObservation", "attributes": []}
    if scenario.env.frequency_hz is not None:
        config["simulation_frequency"] = scenario.env.frequency_hz
    # No render_mode argument: lane-keeping's constructor does not take one.
    return gymnasium.make(scenario.env.id, config=config, disable_env_checker=True)


# Behaviour parameters of highway-env's traffic class that an environment may set on the class
# itself: intersection's reset sets IDMVehicle's jam distance and comfortable accelerations.
TRAFFIC_CLASS_PARAMETERS = ("DISTANCE_WANTED", "TIME_WANTED", "COMFORT_ACC_MAX", "COMFORT_ACC_MIN")
# Each traffic class's own values of those parameters when localmotion first met it.
_PRISTINE_PARAMETERS: dict[type, dict[str, Any]] = {}


def keep_traffic_class(scenario: HighwayScenario) -> Callable[[], None]:
    """Give the traffic class of `scenario`'s environment its own parameters back, now and
    when the returned function is called (after the environment closes): highway-env's
    intersection writes them on IDMVehicle at every reset, which would change the traffic of
    every environment made after it in the same process. "Its own" are the values the class
    had when localmotion first met it; call this before the environment is made."""
    gymnasium = import_gymnasium()
    from highway_env import utils

    env_class = gymnasium.spec(scenario.env.id).entry_point
    default_config = utils.class_from_path(env_class.replace(":", ".")).default_config()
    cls = utils.class_from_path(default_config["other_vehicles_type"])
    own = vars(cls)
    pristine = _PRISTINE_PARAMETERS.setdefault(
        cls, {name: own[name] for name in TRAFFIC_CLASS_PARAMETERS if name in own}
    )

    def restore() -> None:
        for name in TRAFFIC_CLASS_PARAMETERS:
            if name in pristine:
                setattr(cls, name, pristine[name])
            elif name in vars(cls):
                delattr(cls, name)

    restore()
    return restore


def action_config(scenario: HighwayScenario) -> dict[str, Any]:
    """highway-env `action` config: continuous steering and acceleration of its kinematic
    vehicle (not the dynamic one), with the scenario's limits (reversing down to
    `vehicle.max_reverse_speed_mps`)."""
    limits = scenario.vehicle
    return {
        "type": "ContinuousAction",
        # roundabout's reward code fails on a 2-D action, so it gets a 1-D one; its steps go
        # through the road (`stepping: road`), which takes acceleration and steering directly.
        "longitudinal": scenario.env.longitudinal_action,
        "lateral": True,
        "dynamical": False,
        "clip": True,
        "acceleration_range": [-limits.max_decel_mps2, limits.max_accel_mps2],
        "steering_range": [-limits.max_steer_rad, limits.max_steer_rad],
        "speed_range": [-limits.max_reverse_speed_mps, limits.max_speed_mps],
    }


def start_speed_limit_mps(scenario: HighwayScenario, seed: int = 0) -> float | None:
    """The speed limit highway-env gives the lane the ego starts in (episode `seed`), at most
    the scenario's top speed [m/s]; None if the lane has none."""
    restore = keep_traffic_class(scenario)
    env = make_env(scenario)
    try:
        env.reset(seed=seed)
        limit = getattr(env.unwrapped.vehicle.lane, "speed_limit", None)
    finally:
        env.close()
        restore()
    if limit is None or not math.isfinite(limit) or limit <= 0:
        return None
    return min(float(limit), scenario.vehicle.max_speed_mps)
