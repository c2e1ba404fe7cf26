"""Interfaces layer: what plugins and configs need to know of backends (below the plugin layer)."""

from localmotion.interfaces.backend import Backend, Observation, ScenarioConfig, Status

__all__ = ["Backend", "Observation", "ScenarioConfig", "Status"]
