"""The conformance check catches bad controllers over the speed range, and passes good ones."""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from typing import ClassVar, Literal

import pytest
from pydantic import Field

from localmotion import Command, ControllerConfig, hookimpl
from localmotion.control import VehicleSpec, VehicleState
from localmotion.geometry import Path, ProgressTracker
from localmotion.plugins import register_plugin
from localmotion.plugins.manager import unregister_plugin
from localmotion.testing import ConformanceError, check_controller, speed_failures


class _Chaser:
    """Pure pursuit of the point 1.5 m + 0.5 s·|v| ahead at a constant speed: never brakes."""

    speed_field: ClassVar[str] = "speed_mps"
    reverses: ClassVar[bool] = False

    class Config(ControllerConfig):
        type: Literal["never_stops"] = "never_stops"
        speed_mps: float = Field(1.5, gt=0, description="Speed [m/s].")

    def __init__(self, config: Config) -> None:
        self.config = config

    def reset(self, path: Path, vehicle: VehicleSpec) -> None:
        """Track `path`."""
        self.tracker = ProgressTracker(path)
        self.limit_1pm = vehicle.max_curvature_1pm

    def curvature(self, state: VehicleState) -> float:
        """κ = 2·y_r/ℓ² towards the aim point, within the vehicle's limit [1/m]."""
        progress = self.tracker.update(state.pose.x_m, state.pose.y_m)
        ahead_m = 1.5 + 0.5 * abs(state.speed_mps)
        x_r, y_r = state.pose.to_body(*self.tracker.path.point_at(progress.s_m + ahead_m))
        kappa = 2.0 * y_r / max(x_r * x_r + y_r * y_r, 1e-9)
        return max(-self.limit_1pm, min(self.limit_1pm, kappa))

    def compute(self, state: VehicleState) -> Command:
        """Full speed, whatever is left of the path."""
        return Command(self.config.speed_mps, self.curvature(state))


class _NanAboveThree(_Chaser):
    """Brakes for the end like a good controller, but its curvature is NaN above 3 m/s."""

    class Config(ControllerConfig):
        type: Literal["nan_above_3"] = "nan_above_3"
        speed_mps: float = Field(1.5, gt=0, description="Speed [m/s].")

    def compute(self, state: VehicleState) -> Command:
        """v = min(v_cruise, √(2·a·d)), a = 1 m/s²; κ NaN above 3 m/s."""
        progress = self.tracker.update(state.pose.x_m, state.pose.y_m)
        left_m = max(self.tracker.path.length_m - progress.s_m, 0.0)
        speed = min(self.config.speed_mps, math.sqrt(2.0 * left_m))
        kappa = math.nan if abs(state.speed_mps) > 3.0 else self.curvature(state)
        return Command(speed, kappa)


def _plugin(cls: type) -> object:
    class Plugin:
        @hookimpl
        def localmotion_register_controllers(self, register: Callable[[type], None]) -> None:
            register(cls)

    return Plugin()


@pytest.fixture
def third_party() -> Iterator[None]:
    register_plugin(_plugin(_Chaser), "test-never-stops")
    register_plugin(_plugin(_NanAboveThree), "test-nan-above-3")
    yield
    unregister_plugin("test-never-stops")
    unregister_plugin("test-nan-above-3")


def test_a_controller_that_never_stops_fails_naming_each_case(third_party: None) -> None:
    with pytest.raises(ConformanceError) as raised:
        check_controller("never_stops")
    message = str(raised.value)
    assert "controller 'never_stops' failed" in message
    cases = ("default speed 1.5 m/s", "3x default speed 4.5 m/s", "road speed 20 m/s on a car")
    for case in cases:
        assert f"{case}, 0.5 m off a straight: ended with 'missed_goal'" in message
    assert "not back in the goal box 20 s after reaching the end line" in message


def test_a_controller_with_nan_above_3_mps_fails_at_3x_and_at_road_speed(
    third_party: None,
) -> None:
    failures = speed_failures("nan_above_3")
    assert failures, "NaN curvature at 4.5 and 20 m/s must fail"
    assert not [f for f in failures if f.startswith("default speed")]  # 1.5 m/s: fine
    nan = "ended with 'error' (controller 'nan_above_3' compute: raised ValueError: Command("
    assert any(f.startswith("3x default speed 4.5 m/s") and nan in f for f in failures)
    assert any(f.startswith("road speed 20 m/s on a car") and nan in f for f in failures)
    assert all("curvature_1pm=nan" in f for f in failures)
    with pytest.raises(ConformanceError, match="check_speeds: ConformanceError: 3x default"):
        check_controller("nan_above_3")


def test_the_tutorial_plugin_passes() -> None:
    # examples/localmotion-heading, installed (`pip install -e examples/localmotion-heading`).
    check_controller("heading_pursuit")
