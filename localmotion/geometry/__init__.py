"""Geometry layer: poses, validated polyline paths, their cusps, and raw polyline helpers."""

from localmotion.geometry.cusps import (
    PathSection,
    Progress,
    SectionTracker,
    cusp_arclengths,
    near_reversals,
    split_at_cusps,
)
from localmotion.geometry.path import (
    CircleHit,
    Path,
    PathArrays,
    PathError,
    ProgressTracker,
    Projection,
)
from localmotion.geometry.pose import Pose2D, PoseError, wrap_angle

__all__ = [
    "CircleHit",
    "Path",
    "PathArrays",
    "PathError",
    "PathSection",
    "Pose2D",
    "PoseError",
    "Progress",
    "ProgressTracker",
    "Projection",
    "SectionTracker",
    "cusp_arclengths",
    "near_reversals",
    "split_at_cusps",
    "wrap_angle",
]
