"""Every vehicle model a scenario can name, selected by its `type` (default: the bicycle)."""

from __future__ import annotations

from localmotion.control.dynamics import (
    KinematicSingleTrackConfig,
    SingleTrackConfig,
    SingleTrackDriftConfig,
)
from localmotion.control.unions import tagged_union
from localmotion.control.vehicle import BicycleConfig, UnicycleConfig

VehicleConfig = tagged_union(
    UnicycleConfig,
    BicycleConfig,
    KinematicSingleTrackConfig,
    SingleTrackConfig,
    SingleTrackDriftConfig,
    default="bicycle",
)
