"""The `highway` backend: registered controllers drive the ego vehicle of highway-env."""

from localmotion.backends.highway.backend import HighwayBackend
from localmotion.backends.highway.config import (
    HighwayEnvConfig,
    HighwayScenario,
    HighwayVehicleConfig,
    IntersectionEnvConfig,
    LaneKeepingEnvConfig,
    RacetrackEnvConfig,
    RoundaboutEnvConfig,
    supported_env_ids,
)

__all__ = [
    "HighwayBackend",
    "HighwayEnvConfig",
    "HighwayScenario",
    "HighwayVehicleConfig",
    "IntersectionEnvConfig",
    "LaneKeepingEnvConfig",
    "RacetrackEnvConfig",
    "RoundaboutEnvConfig",
    "supported_env_ids",
]
