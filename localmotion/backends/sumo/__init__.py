"""The `sumo` backend: drive the ego of a SUMO simulation with any controller (extra `sumo`).

Importing this package does not import SUMO; starting an episode does.
"""

from localmotion.backends.sumo.backend import SumoBackend
from localmotion.backends.sumo.errors import SumoInputError, SumoStartError
from localmotion.backends.sumo.network import Reference, build_reference, load_net
from localmotion.backends.sumo.scenario import (
    EgoConfig,
    SumoDriverConfig,
    SumoOptions,
    SumoScenario,
)

__all__ = [
    "EgoConfig",
    "Reference",
    "SumoBackend",
    "SumoDriverConfig",
    "SumoInputError",
    "SumoOptions",
    "SumoScenario",
    "SumoStartError",
    "build_reference",
    "load_net",
]
