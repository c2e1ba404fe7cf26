"""Control layer: the controller interface, commands, pursuit machinery and vehicle models."""

from localmotion.control.actuators import ActuatorConfig
from localmotion.control.controller import Controller, ControllerConfig, reads_progress
from localmotion.control.dynamics import (
    CarParameters,
    KinematicSingleTrackConfig,
    SingleTrackConfig,
)
from localmotion.control.law import CompiledLaw, LawParameters
from localmotion.control.models import VehicleConfig
from localmotion.control.pursuit import (
    FollowerConfig,
    PathFollower,
    PursuitConfig,
    PursuitController,
    Steering,
    pursuit_curvature,
)
from localmotion.control.sensing import SensingConfig
from localmotion.control.types import Command, Diagnostics, VehicleSpec, VehicleState
from localmotion.control.vehicle import BicycleConfig, UnicycleConfig

__all__ = [
    "ActuatorConfig",
    "BicycleConfig",
    "CarParameters",
    "Command",
    "CompiledLaw",
    "Controller",
    "ControllerConfig",
    "Diagnostics",
    "FollowerConfig",
    "KinematicSingleTrackConfig",
    "LawParameters",
    "PathFollower",
    "PursuitConfig",
    "PursuitController",
    "SensingConfig",
    "SingleTrackConfig",
    "Steering",
    "UnicycleConfig",
    "VehicleConfig",
    "VehicleSpec",
    "VehicleState",
    "pursuit_curvature",
    "reads_progress",
]
