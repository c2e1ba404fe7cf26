"""Conformance checks a controller plugin must pass; plugin authors run them in their own tests.

    from localmotion.testing import check_controller
    def test_my_controller():
        check_controller("my_controller")

Each check drives the real kinematic backend; failures are collected and raised together.
"""

from __future__ import annotations

import math
from collections.abc import Callable

from pydantic import ValidationError

from localmotion.backends.kinematic import KinematicBackend, KinematicScenario
from localmotion.backends.kinematic.backend import OffsetConfig
from localmotion.backends.kinematic.shapes import CirclePath, StraightPath
from localmotion.control import Command, Controller, ControllerConfig, VehicleState
from localmotion.geometry import Path, Pose2D
from localmotion.interfaces import Status
from localmotion.plugins.registry import controllers
from localmotion.run.episode import run_episode


class ConformanceError(AssertionError):
    """A controller failed one or more conformance checks."""


def _default_config(name: str) -> ControllerConfig:
    config = controllers().get(name).config
    return config()  # type: ignore[call-arg]


def _make(name: str) -> Controller:
    return controllers().get(name).cls(_default_config(name))


def _finite(command: Command) -> bool:
    return math.isfinite(command.speed_mps) and math.isfinite(command.curvature_1pm)


def _check_config(name: str) -> None:
    config_cls = controllers().get(name).config
    config = _default_config(name)
    if config.type != name:
        raise ConformanceError(f"default config has type {config.type!r}, expected {name!r}")
    try:
        config_cls.model_validate({"type": name, "no_such_field_xyz": 1})
    except ValidationError:
        pass
    else:
        raise ConformanceError("Config accepts unknown keys; set extra='forbid'")
    round_trip = config_cls.model_validate(config.model_dump())
    if round_trip != config:
        raise ConformanceError("Config does not survive model_dump -> model_validate")


def _offset_straight() -> KinematicScenario:
    return KinematicScenario(path=StraightPath(), initial_offset=OffsetConfig(lateral_m=0.3))


def _check_turns_towards_path(name: str) -> None:
    backend = KinematicBackend()
    for side in (1.0, -1.0):
        controller = _make(name)
        path = Path([(0.0, side), (20.0, side)])
        controller.reset(path, backend.vehicle)
        command = controller.compute(VehicleState(Pose2D(0.0, 0.0, 0.0), 1.0, 0.0))
        if not _finite(command) or command.curvature_1pm * side <= 0:
            raise ConformanceError(
                f"with the path {'left' if side > 0 else 'right'} of the vehicle the curvature is "
                f"{command.curvature_1pm}; it must turn towards the path"
            )


def _check_standstill_and_determinism(name: str) -> None:
    backend = KinematicBackend()
    path = Path([(0.0, 0.0), (5.0, 0.0), (8.0, 2.0), (10.0, 5.0)])
    state = VehicleState(Pose2D(1.0, -1.0, 0.0), 0.0, 0.0)
    first = _make(name)
    first.reset(path, backend.vehicle)
    a = first.compute(state)
    if not _finite(a):
        raise ConformanceError(f"at standstill the command is not finite: {a}")
    first.reset(Path([(0.0, 0.0), (1.0, 5.0)]), backend.vehicle)  # another path, then back
    first.compute(state)
    first.reset(path, backend.vehicle)
    if first.compute(state) != a:
        raise ConformanceError("reset() does not forget earlier progress (commands differ)")


def _check_closed_loop(name: str) -> None:
    for scenario in (_offset_straight(), KinematicScenario(path=CirclePath(radius_m=4.0))):
        result = run_episode(KinematicBackend(), scenario, _make(name))
        shape = scenario.path.type
        if result.status is not Status.GOAL:
            raise ConformanceError(
                f"on the {shape} shape the episode ended with {result.status.value!r} "
                f"({result.error or 'no error'}), not 'goal'"
            )
        if not math.isfinite(float(result.metrics["rms_cross_track_m"])):
            raise ConformanceError(f"on the {shape} shape the cross-track error is not finite")


CHECKS: tuple[Callable[[str], None], ...] = (
    _check_config,
    _check_turns_towards_path,
    _check_standstill_and_determinism,
    _check_closed_loop,
)


def check_controller(name: str) -> None:
    """Run every conformance check on the registered controller `name`; raise on failures."""
    failures = []
    for check in CHECKS:
        try:
            check(name)
        except Exception as exc:
            failures.append(f"{check.__name__.lstrip('_')}: {type(exc).__name__}: {exc}")
    if failures:
        raise ConformanceError(f"controller '{name}' failed:\n  " + "\n  ".join(failures))
