"""The built-in controllers at the edges of their domain (issue 11, cases 1 and 4-8).

Each episode runs the real kinematic backend. Every check asks for the goal (or the documented
`missed_goal`), no steering chatter (`steer_rate_reversals_per_s` below the conformance bound)
and no command beyond the vehicle's limits.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from localmotion.backends.kinematic import KinematicBackend, KinematicScenario
from localmotion.backends.kinematic.backend import OffsetConfig, PoseConfig
from localmotion.backends.kinematic.shapes import CirclePath, StraightPath, WaypointsPath
from localmotion.control import BicycleConfig, UnicycleConfig, VehicleState
from localmotion.geometry import Path, Pose2D
from localmotion.plugins import controllers
from localmotion.run import EpisodeResult, run_episode
from localmotion.testing import MAX_REVERSALS_PER_S, limit_violations

BUILT_IN = (
    "adaptive_pure_pursuit",
    "pure_pursuit",
    "pure_pursuit_circle",
    "regulated_pure_pursuit",
    "stanley",
)
PURSUIT = ("adaptive_pure_pursuit", "pure_pursuit", "pure_pursuit_circle")
VEHICLES = (BicycleConfig(), UnicycleConfig())


def _controller(name: str, **fields: object):
    entry = controllers().get(name)
    return entry.cls(entry.config(**fields))


def _run(name: str, scenario: KinematicScenario, **fields: object) -> EpisodeResult:
    return run_episode(KinematicBackend(), scenario, _controller(name, **fields))


def _well_behaved(result: EpisodeResult, scenario: KinematicScenario) -> None:
    """No chatter and no command beyond the vehicle's limits."""
    assert result.metrics["steer_rate_reversals_per_s"] < MAX_REVERSALS_PER_S, result.metrics
    assert limit_violations(result, scenario.vehicle.spec()) == []


# --- 1. facing away from the path -------------------------------------------------------------

FACING_AWAY = [
    (name, vehicle, yaw)
    for name in (*PURSUIT, "regulated_pure_pursuit")
    for vehicle in VEHICLES
    for yaw in (math.pi, 3.14159, math.pi - 0.01, math.pi + 0.05, math.pi - 0.1)
    if name != "regulated_pure_pursuit" or vehicle.type == "bicycle"
]


@pytest.mark.parametrize(
    ("name", "vehicle", "yaw"),
    FACING_AWAY,
    ids=[f"{n}-{v.type}-{y:.5f}" for n, v, y in FACING_AWAY],
)
def test_facing_away_turns_round_and_reaches_the_goal(name: str, vehicle, yaw: float) -> None:
    # Before: κ = 2·y_r/ℓ² ≈ 0 with the lookahead point behind; it drove 44 m away in 120 s.
    scenario = KinematicScenario(
        path=StraightPath(), vehicle=vehicle, initial_offset=OffsetConfig(yaw_rad=yaw)
    )
    result = _run(name, scenario)
    assert result.status.value == "goal", result.error
    # Measured: 16-18 s, within 3.2 m of the path (a unicycle turns round on a 1 m radius).
    assert result.metrics["duration_s"] < 25.0
    assert result.metrics["max_cross_track_m"] < 3.5
    _well_behaved(result, scenario)


def test_a_point_straight_behind_turns_left_at_the_curvature_limit() -> None:
    vehicle = BicycleConfig()
    controller = _controller("pure_pursuit")
    controller.reset(Path([(0.0, 0.0), (20.0, 0.0)]), vehicle.spec())
    command = controller.compute(VehicleState(Pose2D(10.0, 0.0, math.pi), 1.0, 0.0))
    assert command.curvature_1pm == pytest.approx(vehicle.spec().max_curvature_1pm)


# --- 4. a missed approach is recovered: one loop round the turning circle, then the goal ----------

MISS_CASES = [(name, {}) for name in BUILT_IN] + [
    ("adaptive_pure_pursuit", {"max_steer_rad": 0.2}),
    ("stanley", {"max_steer_rad": 0.2}),
]


@pytest.mark.parametrize(
    ("name", "vehicle_fields"), MISS_CASES, ids=[f"{n}-{f}" for n, f in MISS_CASES]
)
def test_a_hook_at_the_end_too_tight_to_follow_is_reached_after_one_loop_at_most(
    name: str, vehicle_fields: dict
) -> None:
    # A 0.5 m hook to the left at the end of a 5 m straight: too tight for the bicycle.
    # Before: stanley passed 0.22 m from the end and drove 82 m on; adaptive_pure_pursuit with
    # max_steer_rad = 0.2 circled the end 7.7 times; then both stopped 0.5 m short
    # (missed_goal). Measured now: the goal, after one loop of 6.6-6.8 rad within 3.4 m of it
    # (turning radius R = 1.63 m), 12.4 s; with the default steering, no loop, 4.5-5.0 s.
    vehicle = BicycleConfig(**vehicle_fields)
    scenario = KinematicScenario(
        path=WaypointsPath(points=[(0.0, 0.0), (5.0, 0.0), (5.0, 0.5)]),
        vehicle=vehicle,
        time_limit_s=60.0,
    )
    result = _run(name, scenario)
    assert result.status.value == "goal", result.error
    cols = result.log.columns()
    to_goal = np.hypot(cols["x_m"] - 5.0, cols["y_m"] - 0.5)
    near = int(np.argmax(to_goal < 1.0))
    radius_m = 1.0 / vehicle.spec().max_curvature_1pm
    assert to_goal[near:].max() < 2.0 * radius_m + 0.2  # within the loop's diameter
    turned = np.sum(np.abs(np.diff(np.unwrap(cols["yaw_rad"][near:]))))
    assert turned < 2.5 * math.pi  # one loop at most
    assert result.metrics["duration_s"] < 15.0
    _well_behaved(result, scenario)


# --- 5. the goal is reached at a speed the vehicle can stop from --------------------------------


@pytest.mark.parametrize("vehicle", VEHICLES, ids=lambda v: v.type)
@pytest.mark.parametrize("name", BUILT_IN)
def test_stops_on_the_goal_without_braking_beyond_the_vehicle(name: str, vehicle) -> None:
    # Before: the goal was declared at 0.2 m while still at 0.63 m/s, with a last command of
    # 0 m/s: a 32 m/s² stop.
    scenario = KinematicScenario(path=StraightPath(length_m=10.0), vehicle=vehicle)
    result = _run(name, scenario)
    assert result.status.value == "goal", result.error
    cols = result.log.columns()
    assert abs(cols["speed_mps"][-1]) <= 0.05
    end_distance = math.hypot(cols["x_m"][-1] - 10.0, cols["y_m"][-1])
    assert end_distance < 0.2
    _well_behaved(result, scenario)
    # The braking is what the controller plans, inside the vehicle's 4 m/s², until the last
    # crawl: goal_decel_mps2 (1 m/s²), or regulated_pure_pursuit's approach ramp, which its
    # max_decel_mps2 (2.5 m/s²) bounds. Sampled at 50 Hz, √(2·a·d) brakes up to 11 % harder
    # than a just before 0.1 m/s (measured).
    config = controllers().get(name).config()
    planned = getattr(config, "max_decel_mps2", config.goal_decel_mps2)
    braking = -np.diff(cols["cmd_speed_mps"]) / np.diff(cols["time_s"])
    assert braking[cols["speed_mps"][1:] > 0.1].max() < 1.2 * planned


def test_braking_is_planned_within_the_vehicle_limit_when_goal_decel_asks_more() -> None:
    vehicle = BicycleConfig(max_decel_mps2=0.5)
    scenario = KinematicScenario(path=StraightPath(length_m=10.0), vehicle=vehicle)
    result = _run("pure_pursuit", scenario, goal_decel_mps2=3.0)
    assert result.status.value == "goal", result.error
    assert limit_violations(result, vehicle.spec()) == []


# --- 6. regulated_pure_pursuit approaches on the distance to the goal ---------------------------


@pytest.mark.parametrize("name", BUILT_IN)
def test_started_past_the_end_facing_it_drives_back_to_the_goal(name: str) -> None:
    # Before: regulated_pure_pursuit scaled its approach on the arclength left (0 here) and
    # crawled at 0.05 m/s to the time limit; pure_pursuit arrived in 3.8 s.
    scenario = KinematicScenario(
        path=StraightPath(),
        initial_pose=PoseConfig(x_m=25.0, y_m=0.0, yaw_rad=math.pi),
        time_limit_s=30.0,
    )
    result = _run(name, scenario)
    assert result.status.value == "goal", result.error
    assert result.metrics["duration_s"] < 8.0
    assert np.max(result.log.columns()["speed_mps"]) > 1.0
    _well_behaved(result, scenario)


def test_regulated_approach_does_not_stack_on_the_stopping_cap() -> None:
    # 0.5 m from the goal on the straight, at 1.5 m/s: the approach term is v_c·d/d_a = 0.75 m/s
    # (with the 1 m default d_a); the stopping cap √(2·1·0.5) = 1 m/s. Stacked, they gave 0.5.
    controller = _controller("regulated_pure_pursuit")
    controller.reset(Path([(0.0, 0.0), (20.0, 0.0)]), BicycleConfig().spec())
    controller.compute(VehicleState(Pose2D(19.5, 0.0, 0.0), 1.5, 0.0))
    command = controller.compute(VehicleState(Pose2D(19.5, 0.0, 0.0), 1.5, 1.0))
    assert command.diagnostics.extra["approach_speed_mps"] == pytest.approx(0.75)
    assert command.speed_mps == pytest.approx(0.75)


# --- 7. a closed path is driven for the whole lap -----------------------------------------------


@pytest.mark.parametrize("vehicle", VEHICLES, ids=lambda v: v.type)
@pytest.mark.parametrize("name", BUILT_IN)
def test_a_circle_started_just_behind_its_start_is_driven_all_the_way_round(
    name: str, vehicle
) -> None:
    # Before: from (-0.6, 0, 0) the goal came after 0.40 m of the 31.4 m lap.
    scenario = KinematicScenario(
        path=CirclePath(),
        vehicle=vehicle,
        initial_pose=PoseConfig(x_m=-0.6, y_m=0.0, yaw_rad=0.0),
        time_limit_s=60.0,
    )
    result = _run(name, scenario)
    assert result.status.value == "goal", result.error
    lap_m = result.path.length_m
    assert result.metrics["distance_m"] > lap_m
    assert result.metrics["completion"] > 0.99
    _well_behaved(result, scenario)


# --- 8. the adaptive lookahead does not shrink as the cross-track error grows --------------------


def test_adaptive_lookahead_does_not_shrink_with_the_cross_track_error() -> None:
    path = Path([(0.0, 0.0), (40.0, 0.0)])
    lookahead = []
    for offset in (0.0, 0.5, 2.0, 6.0, 20.0):
        controller = _controller("adaptive_pure_pursuit")
        controller.reset(path, BicycleConfig().spec())
        state = VehicleState(Pose2D(5.0, offset, 0.0), 1.5, 0.0)
        lookahead.append(controller.compute(state).diagnostics.lookahead_m)
    assert np.all(np.diff(lookahead) >= 0.0), lookahead


@pytest.mark.parametrize("vehicle", VEHICLES, ids=lambda v: v.type)
def test_adaptive_far_off_and_facing_away_does_no_worse_than_pure_pursuit(vehicle) -> None:
    # Before: RMS cross-track 19.2 m against pure_pursuit's 8.5 m, 6 m off and facing away.
    scenario = KinematicScenario(
        path=StraightPath(length_m=30.0),
        vehicle=vehicle,
        initial_offset=OffsetConfig(lateral_m=6.0, yaw_rad=math.pi),
        time_limit_s=60.0,
    )
    adaptive, plain = _run("adaptive_pure_pursuit", scenario), _run("pure_pursuit", scenario)
    assert adaptive.status.value == plain.status.value == "goal"
    assert adaptive.metrics["rms_cross_track_m"] <= 1.01 * plain.metrics["rms_cross_track_m"]
    _well_behaved(adaptive, scenario)
