"""Reversing: paths with cusps are driven section by section, forwards and in reverse."""

from __future__ import annotations

import math

import numpy as np
import pytest

from localmotion.backends.kinematic import KinematicBackend, KinematicScenario
from localmotion.backends.kinematic.backend import PoseConfig
from localmotion.backends.kinematic.shapes import ThreePointTurnPath, WaypointsPath
from localmotion.control import BicycleConfig, Command, UnicycleConfig, VehicleState
from localmotion.geometry import Pose2D, cusp_arclengths
from localmotion.plugins import controllers
from localmotion.run import run_episode

REVERSING_CONTROLLERS = ("pure_pursuit", "regulated_pure_pursuit", "stanley")
# Measured stop distances from each cusp: 0.15-0.16 m (pure_pursuit, stanley) and 0.20 m
# (regulated_pure_pursuit, which crawls into the 0.2 m tolerance): bounded by tolerance + 5 cm.
CUSP_STOP_BOUND_M = 0.25


def _controller(name: str, **fields: object):
    entry = controllers().get(name)
    return entry.cls(entry.config(**fields))


def _direction_changes(speed: np.ndarray) -> tuple[list[float], list[tuple[int, int]]]:
    """Signs of the successive driving phases, and (last tick, first tick) around each flip."""
    moving = np.flatnonzero(np.abs(speed) > 1e-9)
    signs = np.sign(speed[moving])
    flips = np.flatnonzero(np.diff(signs))
    phases = [float(signs[0]), *(float(signs[k + 1]) for k in flips)]
    return phases, [(int(moving[k]), int(moving[k + 1])) for k in flips]


@pytest.mark.parametrize(
    "vehicle",
    [BicycleConfig(max_reverse_speed_mps=1.0), UnicycleConfig(max_reverse_speed_mps=1.0)],
    ids=lambda v: v.type,
)
@pytest.mark.parametrize("name", REVERSING_CONTROLLERS)
def test_three_point_turn_is_driven_forwards_reverse_forwards(name: str, vehicle) -> None:
    scenario = KinematicScenario(path=ThreePointTurnPath(), vehicle=vehicle, time_limit_s=60.0)
    result = run_episode(KinematicBackend(), scenario, _controller(name))
    assert result.status.value == "goal", result.error
    cols = result.log.columns()
    phases, flips = _direction_changes(cols["speed_mps"])
    assert phases == [1.0, -1.0, 1.0]
    cusps = [np.array(result.path.point_at(s)) for s in cusp_arclengths(result.path)]
    for (last, first), cusp in zip(flips, cusps, strict=True):
        assert first > last + 1  # at a standstill for at least a tick before changing direction
        stop = np.array([cols["x_m"][last + 1], cols["y_m"][last + 1]])
        assert np.hypot(*(stop - cusp)) < CUSP_STOP_BOUND_M
    m = result.metrics
    assert m["completion"] > 0.98
    assert m["max_cross_track_m"] < 0.5
    # The log's heading error follows the direction of travel: no π jumps while reversing.
    assert np.max(np.abs(cols["heading_error_rad"])) < 1.0
    assert m["rms_heading_error_rad"] < 0.5


@pytest.mark.parametrize(
    "vehicle",
    [BicycleConfig(max_reverse_speed_mps=1.5), UnicycleConfig(max_reverse_speed_mps=1.5)],
    ids=lambda v: v.type,
)
@pytest.mark.parametrize("name", ["pure_pursuit", "stanley"])
def test_backing_up_from_an_offset_converges_without_turning_round(name: str, vehicle) -> None:
    # A 1 m stretch forwards, a cusp, then 15 m straight back along the x axis.
    path = WaypointsPath(
        points=[(-1.0, 0.0), (0.0, 0.0), (-15.0, 0.0)], reverse=[False, True, True]
    )
    scenario = KinematicScenario(
        path=path,
        vehicle=vehicle,
        initial_pose=PoseConfig(x_m=-1.0, y_m=0.3, yaw_rad=0.0),
        time_limit_s=40.0,
    )
    result = run_episode(KinematicBackend(), scenario, _controller(name, target_speed_mps=1.0))
    assert result.status.value == "goal", result.error
    cols = result.log.columns()
    backing = cols["x_m"] < -3.0
    assert np.all(cols["speed_mps"][backing] < 0.0)
    # It backs up facing +x all along: the largest yaw is where it stops on the cusp, having
    # pursued it from 0.3 m aside and 1 m before, along an arc arriving at 2·atan(0.3/1).
    assert np.max(np.abs(cols["yaw_rad"])) < 2.0 * math.atan(0.3 / 1.0) + 0.05
    converged = cols["x_m"] < -8.0
    assert np.max(np.abs(cols["cross_track_m"][converged])) < 0.02


@pytest.mark.parametrize("name", controllers().names())
def test_a_100_degree_corner_is_driven_forwards_to_the_goal(name: str) -> None:
    # A vertex turning by 100°: a sharp corner, not a cusp (default vehicle, default settings).
    scenario = KinematicScenario(path=WaypointsPath(points=[(0, 0), (10, 0), (8.26, 9.85)]))
    result = run_episode(KinematicBackend(), scenario, _controller(name))
    assert result.status.value == "goal", (result.status, result.error)
    assert np.min(result.log.columns()["cmd_speed_mps"]) >= 0.0


def test_reverse_at_cusps_off_drives_the_whole_path_forwards() -> None:
    scenario = KinematicScenario(
        path=ThreePointTurnPath(),
        vehicle=BicycleConfig(max_reverse_speed_mps=1.0),
        time_limit_s=30.0,
    )
    result = run_episode(
        KinematicBackend(), scenario, _controller("pure_pursuit", reverse_at_cusps=False)
    )
    assert np.min(result.log.columns()["cmd_speed_mps"]) >= 0.0


@pytest.mark.parametrize(
    "vehicle",
    [BicycleConfig(max_reverse_speed_mps=1.0), UnicycleConfig(max_reverse_speed_mps=1.0)],
    ids=lambda v: v.type,
)
def test_vehicle_models_integrate_reverse_speed(vehicle) -> None:
    state = VehicleState(Pose2D(0.0, 0.0, 0.5), -1.0, 0.0)
    kappa = 0.5
    after = vehicle.step(state, Command(-1.0, kappa), 0.1)
    assert after.speed_mps == pytest.approx(-1.0)
    assert after.pose.x_m == pytest.approx(-0.1 * math.cos(0.5))
    assert after.pose.y_m == pytest.approx(-0.1 * math.sin(0.5))
    # ω = v·κ: backing up with a left curvature turns the heading clockwise.
    assert after.yaw_rate_radps == pytest.approx(-1.0 * kappa)
    assert after.pose.yaw_rad == pytest.approx(0.5 - 0.1 * kappa)
    # Starting from rest, reversing is limited by the acceleration limit, not the braking one.
    start = vehicle.step(VehicleState(Pose2D(0.0, 0.0, 0.0), 0.0, 0.0), Command(-1.0, 0.0), 0.1)
    assert start.speed_mps == pytest.approx(-vehicle.max_accel_mps2 * 0.1)


def test_changing_direction_passes_through_standstill() -> None:
    model = BicycleConfig(max_reverse_speed_mps=1.0)
    creeping = VehicleState(Pose2D(0.0, 0.0, 0.0), 0.01, 0.0)
    assert model.step(creeping, Command(-1.0, 0.0), 0.02).speed_mps == 0.0
    backing = VehicleState(Pose2D(0.0, 0.0, 0.0), -0.01, 0.0)
    assert model.step(backing, Command(1.0, 0.0), 0.02).speed_mps == 0.0
