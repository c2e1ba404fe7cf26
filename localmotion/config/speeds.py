"""The speed a controller drives a scenario at: its own where it is set, else the road's.

A scenario may declare a cruise speed (`ScenarioConfig.cruise_speed_mps`: a SUMO route's or a
highway-env lane's speed limit). A controller whose speed field (the `speed_field` its plugin
declares) is not set drives such a scenario at that speed; one with its speed set keeps it.
`localmotion run`, `bench` and `tune` all apply this one rule.
"""

from __future__ import annotations

from pydantic import ValidationError

from localmotion.control.controller import ControllerConfig
from localmotion.errors import ConfigError
from localmotion.plugins import controllers

# What a road's cruise speed leaves to each lane (the road backends slow to a lane's limit).
LANE_LIMITS = "a lane with a lower limit keeps its own"


def unset_speed_field(controller: ControllerConfig) -> str | None:
    """The controller's speed field if its config leaves it unset (a road's speed may set
    it), else None (its speed is set, or its plugin declares no speed field)."""
    field = controllers().get(controller.type).speed_field
    return field if field is not None and field not in controller.model_fields_set else None


def at_cruise_speed(
    controller: ControllerConfig, field: str, cruise_mps: float, where: str = "controller"
) -> ControllerConfig:
    """`controller` with `field` set to `cruise_mps` [m/s]; a one-line `ConfigError` (prefixed
    by `where`) if that does not validate."""
    data = {**controller.model_dump(exclude_unset=True), field: cruise_mps}
    try:
        return type(controller).model_validate(data)
    except ValidationError as exc:
        problem = exc.errors()[0]["msg"]
        raise ConfigError(
            f"{where} at the scenario's cruise speed ({field}={cruise_mps:g}): {problem}; "
            f"set {field}"
        ) from None


def road_speed(
    controller: ControllerConfig, cruise_mps: float | None
) -> tuple[ControllerConfig, str | None]:
    """The controller as it drives a scenario whose cruise speed is `cruise_mps` [m/s] (None:
    the scenario declares none), and a note saying which speed that is (None without one)."""
    if cruise_mps is None:
        return controller, None
    kind = controller.type
    field = controllers().get(kind).speed_field
    if field is None:
        return controller, (
            f"{kind} declares no speed field (`speed_field`), so it drives at its own speed, "
            f"not the road's {cruise_mps:.4g} m/s"
        )
    if field in controller.model_fields_set:
        speed = getattr(controller, field)
        return controller, f"{kind} drives at its set {field} = {speed:.4g} m/s"
    return at_cruise_speed(controller, field, cruise_mps), (
        f"{kind} drives at the road's speed, {field} = {cruise_mps:.4g} m/s (its speed is not "
        f"set; {LANE_LIMITS})"
    )
