"""What a backend can show of its world, for plots and recordings (both optional).

A backend that knows the road implements `scenery()` (the lanes and junction areas around the
reference path, fixed for the episode and still available after `close`); one with other road
users implements `vehicles()` (everyone's footprint now, the ego flagged). Plots and recordings
draw what a backend offers and fall back to the reference path and the logged trajectory.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple, Protocol, runtime_checkable

import numpy as np


class Lane(NamedTuple):
    """One lane: its centre line (N x 2, world frame [m]) and its width [m]."""

    centre: np.ndarray
    width_m: float


@dataclass(frozen=True)
class Scenery:
    """The fixed part of a backend's world near the reference path."""

    lanes: tuple[Lane, ...] = ()
    areas: tuple[np.ndarray, ...] = ()  # filled polygons (M x 2), e.g. junctions [m]
    source: str = ""  # where it comes from, for legends ("SUMO network", "highway-env road")


class VehicleBox(NamedTuple):
    """A vehicle's footprint: the centre of its rectangle, heading and size."""

    x_m: float
    y_m: float
    yaw_rad: float
    length_m: float
    width_m: float
    ego: bool = False


@runtime_checkable
class HasScenery(Protocol):
    """A backend that can describe the road around the reference path."""

    def scenery(self) -> Scenery:
        """The lanes and areas near the reference path of the last episode."""
        ...


@runtime_checkable
class HasVehicles(Protocol):
    """A backend with other road users whose footprints it can report."""

    def vehicles(self) -> tuple[VehicleBox, ...]:
        """Every vehicle of the simulation now, the ego with `ego=True`."""
        ...
