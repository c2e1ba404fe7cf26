"""Control layer: the controller interface, commands, pursuit machinery and vehicle models."""

from localmotion.control.controller import Controller, ControllerConfig
from localmotion.control.law import CompiledLaw, LawParameters
from localmotion.control.pursuit import (
    FollowerConfig,
    PathFollower,
    PursuitConfig,
    PursuitController,
    Steering,
    pursuit_curvature,
)
from localmotion.control.types import Command, Diagnostics, VehicleSpec, VehicleState
from localmotion.control.vehicle import BicycleConfig, UnicycleConfig, VehicleConfig

__all__ = [
    "BicycleConfig",
    "Command",
    "CompiledLaw",
    "Controller",
    "ControllerConfig",
    "Diagnostics",
    "FollowerConfig",
    "LawParameters",
    "PathFollower",
    "PursuitConfig",
    "PursuitController",
    "Steering",
    "UnicycleConfig",
    "VehicleConfig",
    "VehicleSpec",
    "VehicleState",
    "pursuit_curvature",
]
