"""regulated_pure_pursuit: slows in tight bends and near the goal; tracks tighter than pursuit."""

from __future__ import annotations

import math

import numpy as np
import pytest

from localmotion.backends.kinematic import KinematicBackend, KinematicScenario
from localmotion.backends.kinematic.backend import OffsetConfig
from localmotion.backends.kinematic.shapes import HairpinPath, SCurvePath, StraightPath
from localmotion.control import BicycleConfig, UnicycleConfig, VehicleState
from localmotion.geometry import Path, Pose2D
from localmotion.plugins import controllers
from localmotion.run import run_episode

TOP_SPEED_MPS = 3.0
# Shared with pure_pursuit: the default lookahead schedule, the same top speed and goal braking.
COMMON = {"target_speed_mps": TOP_SPEED_MPS, "goal_decel_mps2": 5.0}
# Regulation radius well above the bends' (2.5 m and 4 m), a long linear approach ramp.
REGULATION = {"min_radius_m": 10.0, "approach_distance_m": 4.0}
# Measured max cross-track [m]: hairpin 0.30 (pure_pursuit 0.49), S-curve 0.27 (0.33).
MAX_CROSS_TRACK_RATIO = {"hairpin": 0.75, "s_curve": 0.9}


def _controller(name: str, **fields: object):
    entry = controllers().get(name)
    return entry.cls(entry.config(**fields))


def _bend(shape: HairpinPath | SCurvePath) -> tuple[float, float]:
    """Arclength interval of the (first) bend [m]."""
    turn = math.pi if isinstance(shape, HairpinPath) else shape.angle_rad
    return shape.straight_m, shape.straight_m + shape.radius_m * turn


@pytest.fixture(scope="module", params=[HairpinPath(), SCurvePath()], ids=lambda s: s.type)
def runs(request: pytest.FixtureRequest):
    shape = request.param
    scenario = KinematicScenario(path=shape, vehicle=BicycleConfig(), time_limit_s=60.0)
    regulated = run_episode(
        KinematicBackend(), scenario, _controller("regulated_pure_pursuit", **COMMON, **REGULATION)
    )
    plain = run_episode(KinematicBackend(), scenario, _controller("pure_pursuit", **COMMON))
    return shape, regulated, plain


def test_slows_in_the_tight_bend(runs) -> None:
    shape, regulated, _ = runs
    assert regulated.status.value == "goal", regulated.error
    cols = regulated.log.columns()
    s, v = cols["progress_m"], cols["speed_mps"]
    start, end = _bend(shape)
    assert v[s < start].max() > 0.98 * TOP_SPEED_MPS  # at top speed on the straight
    middle = (s > start + 0.25 * (end - start)) & (s < end - 0.25 * (end - start))
    assert v[middle].max() < 0.6 * TOP_SPEED_MPS
    assert v[middle].min() >= 0.25 - 1e-9  # never below min_regulated_speed_mps


def test_slows_approaching_the_goal_along_the_ramp(runs) -> None:
    _, regulated, _ = runs
    cols = regulated.log.columns()
    remaining = regulated.path.length_m - cols["progress_m"]
    end_x, end_y = regulated.path.end_xy
    to_goal = np.hypot(end_x - cols["x_m"], end_y - cols["y_m"])  # Nav2 scales on this
    speed = cols["cmd_speed_mps"]
    driving = (remaining < REGULATION["approach_distance_m"]) & (speed > 0)
    ramp = np.maximum(TOP_SPEED_MPS * to_goal / REGULATION["approach_distance_m"], 0.05)
    assert driving.sum() > 50
    assert np.all(speed[driving] <= ramp[driving] + 1e-9)
    assert np.all(speed[driving] >= 0.05 - 1e-9)  # never below min_approach_speed_mps
    assert np.all(np.diff(speed[driving]) <= 1e-9)  # slowing all the way in


def test_tracks_tighter_than_pure_pursuit_at_the_same_top_speed(runs) -> None:
    shape, regulated, plain = runs
    assert plain.status.value == "goal"
    assert np.max(plain.log.columns()["speed_mps"]) == pytest.approx(TOP_SPEED_MPS)
    ratio = regulated.metrics["max_cross_track_m"] / plain.metrics["max_cross_track_m"]
    assert ratio < MAX_CROSS_TRACK_RATIO[shape.type]


def test_acceleration_and_deceleration_limits_bound_the_command() -> None:
    scenario = KinematicScenario(
        path=HairpinPath(), vehicle=BicycleConfig(max_accel_mps2=10.0, max_decel_mps2=10.0)
    )
    limits = {"max_accel_mps2": 1.0, "max_decel_mps2": 1.5}
    result = run_episode(
        KinematicBackend(),
        scenario,
        _controller("regulated_pure_pursuit", **COMMON, **REGULATION, **limits),
    )
    cols = result.log.columns()
    dt = np.diff(cols["time_s"])
    change = np.diff(cols["speed_mps"]) / dt
    assert change.max() < 1.0 + 1e-6  # the vehicle could do 10 m/s²; the controller asks 1
    driving = cols["cmd_speed_mps"][1:] > 0  # the stop at the goal is not rate-limited
    assert change[driving].min() > -1.5 - 1e-6


def test_fixed_curvature_lookahead_regulates_on_its_own_point() -> None:
    # Straight for 2 m, then a sharp left: at 3 m/s the carrot (3.2 m ahead) is round the
    # corner, the fixed 1 m curvature point is still on the straight.
    path = Path([(0.0, 0.0), (2.0, 0.0), (2.0, 3.0)])
    state = VehicleState(Pose2D(0.0, 0.0, 0.0), TOP_SPEED_MPS, 0.0)
    speeds = {}
    for fixed in (None, 1.0):
        controller = _controller(
            "regulated_pure_pursuit", **COMMON, **REGULATION, curvature_lookahead_m=fixed
        )
        controller.reset(path, BicycleConfig().spec())
        speeds[fixed] = controller.compute(state).diagnostics.extra["curvature_speed_mps"]
    assert speeds[None] < 0.5 * TOP_SPEED_MPS
    assert speeds[1.0] == pytest.approx(TOP_SPEED_MPS)


def test_a_differential_drive_robot_turns_on_the_spot_first() -> None:
    def run(vehicle, rotate: bool):
        scenario = KinematicScenario(
            path=StraightPath(length_m=10.0),
            vehicle=vehicle,
            initial_offset=OffsetConfig(yaw_rad=2.5),
            time_limit_s=30.0,
        )
        controller = _controller("regulated_pure_pursuit", rotate_to_heading=rotate)
        result = run_episode(KinematicBackend(), scenario, controller)
        assert result.status.value == "goal", result.error
        cols = result.log.columns()
        aligned = int(np.argmax(np.abs(cols["heading_error_rad"]) < 0.785))
        moved = math.hypot(
            cols["x_m"][aligned] - cols["x_m"][0], cols["y_m"][aligned] - cols["y_m"][0]
        )
        return moved, result.metrics["max_cross_track_m"]

    moved, cross_track = run(UnicycleConfig(), rotate=True)
    assert moved < 0.1  # turned round within 10 cm (measured 4 cm)
    moved_off, cross_track_off = run(UnicycleConfig(), rotate=False)
    assert moved_off > 1.0 and cross_track < 0.5 * cross_track_off
    # A car-like vehicle cannot turn on the spot: the option does not apply to it.
    assert run(BicycleConfig(), rotate=True) == run(BicycleConfig(), rotate=False)
