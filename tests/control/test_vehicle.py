"""Vehicle models: command mappings and actuator limits."""

from __future__ import annotations

import dataclasses
import math
import pickle

import pytest
from episode_cases import BUILT_IN
from hypothesis import given
from hypothesis import strategies as st

from localmotion.control import BicycleConfig, Command, UnicycleConfig, VehicleState
from localmotion.control.types import NO_DIAGNOSTICS
from localmotion.control.vehicle import AT_REST_MPS, SERIES_BELOW_RAD, cos_sin, cos_sinc
from localmotion.geometry import Path, Pose2D, PoseError
from localmotion.plugins import controllers

START = VehicleState(Pose2D(0.0, 0.0, 0.0), 1.0, 0.0)


def test_unicycle_turns_at_v_kappa_within_the_yaw_rate_limit() -> None:
    free = UnicycleConfig().step(START, Command(1.0, 0.5), 0.1)
    assert free.yaw_rate_radps == pytest.approx(0.5)
    limited = UnicycleConfig(max_yaw_rate_radps=0.2).step(START, Command(1.0, 0.5), 0.1)
    assert limited.yaw_rate_radps == pytest.approx(0.2)
    assert limited.pose.yaw_rad == pytest.approx(0.02)


def test_bicycle_steers_atan_l_kappa_and_saturates() -> None:
    model = BicycleConfig(wheelbase_m=2.0, max_steer_rad=0.3)
    small = model.step(START, Command(1.0, 0.1), 0.01)
    assert small.steer_rad == pytest.approx(math.atan(0.2))
    assert small.yaw_rate_radps == pytest.approx(0.1)
    large = model.step(START, Command(1.0, 5.0), 0.01)
    assert large.steer_rad == pytest.approx(0.3)
    assert model.spec().max_curvature_1pm == pytest.approx(math.tan(0.3) / 2.0)


def test_curvature_limit_applies_before_the_mapping() -> None:
    state = UnicycleConfig(max_curvature_1pm=0.4).step(START, Command(1.0, -2.0), 0.1)
    assert state.yaw_rate_radps == pytest.approx(-0.4)


def test_steering_rate_limit() -> None:
    model = BicycleConfig(wheelbase_m=1.0, max_steer_rate_radps=0.5)
    state = model.step(START, Command(1.0, 1.0), 0.1)
    assert state.steer_rad == pytest.approx(0.05)


def test_acceleration_braking_and_no_reverse_by_default() -> None:
    model = BicycleConfig(max_accel_mps2=1.0, max_decel_mps2=3.0, max_speed_mps=2.0)
    assert model.step(START, Command(5.0, 0.0), 0.1).speed_mps == pytest.approx(1.1)
    assert model.step(START, Command(0.0, 0.0), 0.1).speed_mps == pytest.approx(0.7)
    stopped = VehicleState(Pose2D(0.0, 0.0, 0.0), 0.0, 0.0)
    assert model.step(stopped, Command(-1.0, 0.0), 0.1).speed_mps == 0.0
    reversing = BicycleConfig(max_reverse_speed_mps=0.5)
    backwards = reversing.step(stopped, Command(-1.0, 0.0), 1.0)
    assert backwards.speed_mps == pytest.approx(-0.5)
    assert backwards.pose.x_m == pytest.approx(-0.5)


def test_a_change_of_direction_takes_a_stop_unless_already_at_rest() -> None:
    reversing = BicycleConfig(max_reverse_speed_mps=1.0, max_decel_mps2=3.0)
    forwards = VehicleState(Pose2D(0.0, 0.0, 0.0), 0.2, 0.0)
    assert reversing.step(forwards, Command(-1.0, 0.0), 0.1).speed_mps == 0.0  # 0.2 → −0.1
    creeping = VehicleState(Pose2D(0.0, 0.0, 0.0), 0.5 * AT_REST_MPS, 0.0)
    assert reversing.step(creeping, Command(-1.0, 0.0), 0.1).speed_mps == pytest.approx(-0.2995)


def test_standstill_is_safe() -> None:
    stopped = VehicleState(Pose2D(0.0, 0.0, 0.0), 0.0, 0.0)
    for model in (UnicycleConfig(), BicycleConfig()):
        state = model.step(stopped, Command(0.0, 1e6), 0.02)
        assert state.pose == Pose2D(0.0, 0.0, 0.0)
        assert math.isfinite(state.steer_rad)


def test_steering_never_passes_its_limit_by_an_ulp() -> None:
    # -0.4536631959167952 + (max - -0.4536631959167952) rounds to one ulp above max.
    model = BicycleConfig(max_steer_rate_radps=100.0)
    near = VehicleState(Pose2D(0.0, 0.0, 0.0), 1.0, 0.0, steer_rad=-0.4536631959167952)
    assert model.step(near, Command(1.0, 1e3), 0.02).steer_rad == model.max_steer_rad
    # 0.4560342718892494 + 0.009478274870593493 lies 0.009478274870593495 from where it started.
    rate = 0.009478274870593493 / 0.02
    model = BicycleConfig(max_steer_rate_radps=rate)
    start = VehicleState(Pose2D(0.0, 0.0, 0.0), 1.0, 0.0, steer_rad=0.4560342718892494)
    steered = model.step(start, Command(1.0, 1e3), 0.02)
    assert 0.0 < steered.steer_rad - start.steer_rad <= rate * 0.02


def test_speed_change_never_passes_its_limit_by_an_ulp() -> None:
    # 4.177494390647248 + 0.04 lies more than 0.04 from where it started.
    model = UnicycleConfig(max_accel_mps2=2.0, max_speed_mps=10.0)
    start = VehicleState(Pose2D(0.0, 0.0, 0.0), 4.177494390647248, 0.0)
    faster = model.step(start, Command(10.0, 0.0), 0.02)
    assert 0.0 < faster.speed_mps - start.speed_mps <= 2.0 * 0.02


def test_bicycle_yaw_rate_stays_within_speed_times_its_curvature_limit() -> None:
    model = BicycleConfig()
    kappa_max = model.spec().max_curvature_1pm
    for speed in (0.3, 1.0, 4.999, 5.0):
        state = VehicleState(Pose2D(0.0, 0.0, 0.0), speed, 0.0, steer_rad=model.max_steer_rad)
        for kappa in (-1e9, -kappa_max, kappa_max, 1e9):
            turned = model.step(state, Command(speed, kappa), 0.02)
            assert abs(turned.yaw_rate_radps) <= speed * kappa_max


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_states_and_commands_are_rejected(bad) -> None:
    with pytest.raises(PoseError, match=r"Pose2D: y_m=.* is not finite"):
        Pose2D(0.0, bad, 0.0)
    with pytest.raises(PoseError, match=r"VehicleState: speed_mps=.* is not finite"):
        VehicleState(Pose2D(0.0, 0.0, 0.0), bad, 0.0)
    with pytest.raises(ValueError, match="controller must command finite values"):
        Command(1.0, bad)


@pytest.mark.parametrize("name", sorted(BUILT_IN))
def test_a_controllers_command_pickles_for_a_process_pool(name: str) -> None:
    entry = controllers().get(name)
    controller = entry.cls(entry.config())
    controller.reset(Path([(0.0, 0.0), (5.0, 0.0), (10.0, 2.0)]), BicycleConfig().spec())
    for command in (controller.compute(START), Command(1.0, 0.5)):
        again = pickle.loads(pickle.dumps(command))
        fields, extra = again.diagnostics[:7], dict(again.diagnostics.extra)
        assert again.speed_mps == command.speed_mps and again.goal_reached == command.goal_reached
        assert repr((fields, extra)) == repr(
            (command.diagnostics[:7], dict(command.diagnostics.extra))
        )


def test_tick_values_hold_their_fields_and_stay_frozen_dataclasses() -> None:
    pose = Pose2D(1.0, -2.0, 0.5)
    state = VehicleState(pose=pose, speed_mps=1.5, time_s=2.0, slip_rad=0.1)
    command = Command(0.7, -0.2, goal_reached=True)
    assert (pose.x_m, pose.y_m, pose.yaw_rad) == (1.0, -2.0, 0.5)
    assert dataclasses.astuple(state) == ((1.0, -2.0, 0.5), 1.5, 2.0, 0.0, 0.0, 0.1)
    assert (command.speed_mps, command.curvature_1pm, command.goal_reached) == (0.7, -0.2, True)
    assert command.diagnostics is NO_DIAGNOSTICS
    later = dataclasses.replace(state, time_s=2.5)
    again = VehicleState(pose, 1.5, 2.5, 0.0, 0.0, 0.1)
    assert later == again and hash(later) == hash(again) and later != state
    for value, name in ((pose, "x_m"), (state, "time_s"), (command, "speed_mps")):
        with pytest.raises(dataclasses.FrozenInstanceError):
            setattr(value, name, 0.0)


@given(st.floats(-SERIES_BELOW_RAD, SERIES_BELOW_RAD))
def test_the_series_cosine_and_sine_are_the_librarys_to_an_ulp(angle_rad: float) -> None:
    """`cos_sin` sums series up to SERIES_BELOW_RAD; they are the library's within an ulp, and
    `cos_sinc` of a negative square the hyperbolic functions likewise."""
    cos, sin = cos_sin(angle_rad)
    assert abs(cos - math.cos(angle_rad)) <= math.ulp(1.0)
    assert abs(sin - math.sin(angle_rad)) <= math.ulp(math.sin(angle_rad))
    cosh, sinhc = cos_sinc(-angle_rad * angle_rad)
    assert abs(cosh - math.cosh(angle_rad)) <= math.ulp(cosh)
    if angle_rad != 0.0:
        assert abs(sinhc * angle_rad - math.sinh(angle_rad)) <= 2 * math.ulp(math.sinh(angle_rad))
