"""Interfaces layer: what plugins and configs need to know of backends (below the plugin layer)."""

from localmotion.interfaces.backend import Backend, Observation, ScenarioConfig, Status
from localmotion.interfaces.traffic import (
    NO_SURROUNDINGS,
    Follower,
    Leader,
    SpeedLimit,
    StopPoint,
    StopReason,
    Surroundings,
    TrafficController,
)

__all__ = [
    "NO_SURROUNDINGS",
    "Backend",
    "Follower",
    "Leader",
    "Observation",
    "ScenarioConfig",
    "SpeedLimit",
    "Status",
    "StopPoint",
    "StopReason",
    "Surroundings",
    "TrafficController",
]
