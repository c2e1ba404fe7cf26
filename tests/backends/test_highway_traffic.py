"""The highway backend in traffic, with the real highway-env: a reference path without kinks or
gaps at lane joins; surroundings read from the road so the law brakes, follows and yields."""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("highway_env", reason="needs the highway extra: pip install -e '.[highway]'")

from localmotion.backends.highway import HighwayBackend, HighwayScenario
from localmotion.backends.highway.config import HIGHWAY_ENV_LENGTH_M
from localmotion.backends.highway.traffic import (
    Conflict,
    Foe,
    body_conflict,
    body_corners,
    conflict_of,
    conflict_zones,
    junction_entries_m,
    junction_exits_m,
    must_give_way,
    shared_run,
)
from localmotion.control import Command
from localmotion.interfaces import Status, StopReason
from localmotion.plugins import controllers
from localmotion.run import run_episode

MAX_TURN_RAD = 0.05  # no vertex of a 0.25 m-spaced path turns more (a 9 m bend turns 0.028)
PATH_SPACING_M = 0.25


@pytest.mark.parametrize(
    "env",
    [
        {"id": "racetrack-v1"},
        {"id": "lane-keeping-v0"},
        {"id": "roundabout-v1", "exit": "north"},
        {"id": "roundabout-v1", "exit": "west"},
        {"id": "intersection-v2", "destination": "o1"},
        {"id": "intersection-v2", "destination": "o3"},
    ],
)
def test_the_reference_path_has_no_kink_and_no_gap_at_lane_joins(env: dict) -> None:
    backend = HighwayBackend()
    scenario = HighwayScenario.model_validate({"env": env, "path_spacing_m": PATH_SPACING_M})
    points = backend.reset(scenario, seed=0).path.points
    steps = np.diff(points, axis=0)
    headings = np.arctan2(steps[:, 1], steps[:, 0])
    turns = np.angle(np.exp(1j * np.diff(headings)))
    assert np.max(np.abs(turns)) < MAX_TURN_RAD
    assert np.max(np.hypot(*steps.T)) < 1.05 * PATH_SPACING_M
    network = backend.env.unwrapped.road.network
    for point in points[::4]:  # on the road all along, blends included
        lane = network.get_lane(network.get_closest_lane_index(point))
        assert lane.on_lane(point), point
    backend.close()


def test_the_queue_in_the_ego_lane_is_leader_ahead_and_follower_behind() -> None:
    from highway_env.vehicle.kinematics import Vehicle

    backend = HighwayBackend()
    scenario = HighwayScenario.model_validate({"env": {"id": "highway-v0"}})
    backend.reset(scenario, seed=0)
    road = backend.env.unwrapped.road
    ego = backend.env.unwrapped.vehicle
    lane = road.network.get_lane(ego.lane_index)
    along_m = lane.local_coordinates(ego.position)[0]

    def car(offset_m: float, speed_mps: float) -> Vehicle:
        position = lane.position(along_m + offset_m, 0.0)
        return Vehicle(road, position, lane.heading_at(along_m + offset_m), speed_mps)

    # Nothing but two cars in the ego's lane: 20 m ahead (centre to centre), 12 m behind.
    road.vehicles = [ego, car(20.0, 4.0), car(-12.0, 3.0), car(-25.0, 3.0)]
    around = backend.step(Command(ego.speed, 0.0)).surroundings
    length_m = Vehicle.LENGTH  # highway-env's vehicles are all 5 m long
    travelled_m = lane.local_coordinates(ego.position)[0] - along_m
    assert around.leader is not None and around.follower is not None
    assert around.leader.gap_m == pytest.approx(20.0 - travelled_m - length_m, abs=0.6)
    assert around.follower.gap_m == pytest.approx(12.0 + travelled_m - length_m, abs=0.6)
    assert around.follower.speed_mps == pytest.approx(3.0, abs=0.5)
    backend.close()


# --- crossing traffic, on plain numbers ------------------------------------------------------


def _foe_crossing(start_x_m: float, speed_mps: float) -> Foe:
    """A foe driving along +y through x = start_x_m, from 20 m below the ego's line y = 0."""
    ys = np.arange(-20.0, 21.0)
    points = np.column_stack([np.full(ys.size, start_x_m), ys])
    return Foe(points, ys + 20.0, math.pi / 2, speed_mps, 5.0)


def test_a_crossing_foe_shares_a_stretch_around_the_crossing() -> None:
    ego_s = np.arange(0.0, 60.0)
    ego_points = np.column_stack([ego_s, np.zeros_like(ego_s)])
    conflict = conflict_of(_foe_crossing(30.0, 10.0), ego_points, ego_s, 2.5)
    assert conflict is not None and not conflict.now
    assert conflict.from_m == pytest.approx(27.5) and conflict.to_m == pytest.approx(32.5)
    # its front reaches 2.5 m before the line at 17.5 - 2.5 m, its back leaves 2.5 m after
    assert conflict.foe_in_s == pytest.approx((17.5 - 2.5) / 10.0, abs=0.11)
    assert conflict.foe_out_s == pytest.approx((22.5 + 2.5) / 10.0, abs=0.11)
    assert must_give_way(1.0, 2.0, conflict, gap_s=1.5)  # both there at once
    assert not must_give_way(5.0, 6.0, conflict, gap_s=1.5)  # it has long passed
    waiting = conflict_of(_foe_crossing(30.0, 0.0), ego_points, ego_s, 2.5)
    assert waiting is not None and math.isinf(waiting.foe_in_s)  # a waiting foe comes never
    assert conflict_of(_foe_crossing(80.0, 10.0), ego_points, ego_s, 2.5) is None


def test_a_body_at_an_angle_stands_in_the_way_with_its_corner() -> None:
    ego_s = np.arange(0.0, 60.0)
    ego_points = np.column_stack([ego_s, np.zeros_like(ego_s)])
    # A 5 m x 2 m car centred 3.6 m beside the line, turned 45° towards it: its centre line
    # is outside the 2.5 m corridor, its front corner 1.1 m from the line, at x ≈ 30.
    corners = body_corners(np.array([28.9, -3.6]), math.pi / 4, 5.0, 2.0)
    conflict = body_conflict(corners, ego_points, ego_s, 2.0)
    assert conflict is not None and conflict.now and math.isinf(conflict.foe_out_s)
    assert conflict.from_m == pytest.approx(30.0, abs=1.0)
    parallel = body_corners(np.array([30.0, -4.0]), 0.0, 5.0, 2.0)  # in the next lane
    assert body_conflict(parallel, ego_points, ego_s, 2.0) is None


def test_stretches_too_close_to_wait_between_form_one_zone() -> None:
    def stretch(from_m: float, to_m: float) -> Conflict:
        return Conflict(from_m, to_m, 1.0, 2.0, False)

    a, b, c = stretch(20.0, 25.0), stretch(28.0, 33.0), stretch(45.0, 50.0)
    # 3 m between a and b is less than the ego's 5 m and the line's margin: one zone
    assert conflict_zones([c, b, a], room_m=6.0) == [[a, b], [c]]
    assert conflict_zones([c, b, a], room_m=2.0) == [[a], [b], [c]]
    assert conflict_zones([], room_m=6.0) == []


def test_the_junction_entry_is_where_the_ego_road_branches_and_its_exit_the_next_node() -> None:
    backend = HighwayBackend()
    scenario = HighwayScenario.model_validate({"env": {"id": "intersection-v2"}})
    path = backend.reset(scenario, seed=0).path
    network = backend.env.unwrapped.road.network
    entry = network.get_lane(("ir0", "il1", 0)).position(0.0, 0.0)  # the junction's south side
    (entry_m,) = junction_entries_m(network, path)
    assert path.project(*entry).s_m == pytest.approx(entry_m)
    assert math.dist(path.point_at(entry_m), entry) < 0.5
    exit_ = network.get_lane(("il1", "o1", 0)).position(0.0, 0.0)  # where the left turn ends
    (exit_m,) = junction_exits_m(network, path, np.array([entry_m]))
    assert math.dist(path.point_at(exit_m), exit_) < 0.5
    assert exit_m - entry_m > 0.5 * math.pi * 9.0  # at least a quarter of the turn's 13 m radius
    backend.close()


def test_shared_run_is_the_first_run_of_close_points() -> None:
    assert shared_run(np.array([5.0, 2.0, 1.0, 3.0, 1.0]), 2.5) == (1, 2)
    assert shared_run(np.array([1.0, 1.0]), 2.5) == (0, 1)
    assert shared_run(np.array([3.0, 4.0]), 2.5) is None


# --- episodes in highway-env's traffic ------------------------------------------------------

BUILT_IN = sorted(
    e.name for e in controllers() if e.cls.__module__.startswith("localmotion_plugins.")
)
SPEED_MPS = {"highway-v0": 25.0, "roundabout-v1": 8.0, "intersection-v2": 8.0}
TUNING = {"lookahead_m": 3.0, "lookahead_gain_s": 0.0, "max_lookahead_m": 3.0}


def _episode(
    env_id: str,
    name: str,
    seed: int,
    time_limit_s: float = 60.0,
    tuned: bool = True,
    env_fields: dict[str, object] | None = None,
    **driver: object,
):
    entry = controllers().get(name)
    values = {**(TUNING if tuned else {}), "target_speed_mps": SPEED_MPS[env_id]}
    config = entry.config.model_validate(
        {"type": name, **{k: v for k, v in values.items() if k in entry.config.model_fields}}
    )
    env: dict[str, object] = {"id": env_id, **(env_fields or {})}
    if env_id == "highway-v0":
        env["path_length_m"] = 500.0
    scenario = HighwayScenario.model_validate(
        {
            "env": env,
            "time_limit_s": time_limit_s,
            "driver": driver,
        }
    )
    return run_episode(HighwayBackend(), scenario, entry.cls(config), seed)


# Collisions in ten seeds (0–9) with the traffic layer, measured with
# `localmotion bench examples/highway-traffic.yaml` (figures in bench/README.md): 0/10 on
# highway-v0 and roundabout-v1 with every built-in controller, against 0/10 and 1/10 for
# highway-env's own IDMVehicle put in as the ego on the same environments and seeds
# (bench/highway_traffic.py). The bound is the aim of at most 1/10. (intersection-v2 is in the
# benchmark only: its episodes cost 5–20 s of CPU each.)
TARGET_COLLISIONS = 1
COLLISION_BOUND = {"highway-v0": TARGET_COLLISIONS, "roundabout-v1": TARGET_COLLISIONS}
SEEDS = range(10)
# The other controllers run three seeds; the benchmark runs all of them on all ten.
FEW_SEEDS = range(3)


def _check(env_id: str, name: str, seeds: range, bound: int) -> None:
    results = [_episode(env_id, name, seed) for seed in seeds]
    collided = [r for r in results if r.status is Status.COLLISION]
    assert len(collided) <= bound, [r.status.value for r in results]
    for result in results:  # every other episode completes its route
        assert result.status in (Status.GOAL, Status.COLLISION), (result.status, result.error)
        assert {"min_gap_m", "min_ttc_s", "hard_brakes", "collisions"} <= set(result.metrics)
    assert any(math.isfinite(r.metrics["min_gap_m"]) for r in results)  # leaders were seen


@pytest.mark.parametrize("env_id", list(COLLISION_BOUND))
def test_pure_pursuit_in_traffic_over_ten_seeds(env_id: str) -> None:
    _check(env_id, "pure_pursuit", SEEDS, COLLISION_BOUND[env_id])


@pytest.mark.parametrize("env_id", list(COLLISION_BOUND))
@pytest.mark.parametrize("name", [n for n in BUILT_IN if n != "pure_pursuit"])
def test_every_builtin_controller_in_traffic(name: str, env_id: str) -> None:
    _check(env_id, name, FEW_SEEDS, COLLISION_BOUND[env_id])


def test_stanley_with_only_its_speed_set_takes_the_roundabout_to_its_exit() -> None:
    # Stanley steers from the front axle a wheelbase ahead of the pose: from highway-env's
    # centre (the backend's earlier default) it aimed 2.5 m too far ahead and left the road at
    # 9 % of the route in 10 of 10 seeds; from the rear axle (the default) 10 of 10 goals.
    config = controllers().get("stanley").config.model_validate({"target_speed_mps": 8.0})
    scenario = HighwayScenario.model_validate({"env": {"id": "roundabout-v1"}})
    for seed in FEW_SEEDS:
        result = run_episode(
            HighwayBackend(), scenario, controllers().get("stanley").cls(config), seed
        )
        assert result.status is Status.GOAL, (seed, result.status, result.metrics["completion"])


# intersection-v2 (measured the same way, bench/README.md): pure_pursuit 0/10 collisions and
# 2/10 goals (the other episodes end at the time limit, waiting at the junction's entry or
# behind wrecks of the traffic); the IDMVehicle ego 7/10 collisions and no goal in 60 s
# (6/10 in an earlier run). Every other built-in controller: at most 1/10. Those figures had
# the environment spawning 15 times a second and the centre as the reference point; with
# traffic spawned at its own rate and the rear axle (now the defaults), pure_pursuit: 1/10
# collisions (seed 0: a leader backing at 5.2 m/s, 62 m into the exit lane, with a car 3.5 m
# behind the ego) and 4/10 goals. With the path ending where highway-env counts a vehicle
# arrived (25 m into the exit road) and only its speed set: 0/10 and 6/10 goals; with the
# junction kept clear, every built-in controller 0/10 and 6/10 goals (the other four seeds
# blocked for good by highway-env's own wrecks or gridlock). The bound is the aim of at most
# 1/10. (Ten intersection episodes cost minutes of CPU.)
COLLISION_BOUND_INTERSECTION = TARGET_COLLISIONS


@pytest.mark.slow  # minutes of CPU; the benchmark file gives the figures of every controller
def test_pure_pursuit_at_the_intersection_over_ten_seeds() -> None:
    results = [_episode("intersection-v2", "pure_pursuit", seed) for seed in SEEDS]
    statuses = [r.status for r in results]
    assert statuses.count(Status.COLLISION) <= COLLISION_BOUND_INTERSECTION, statuses
    assert Status.GOAL in statuses


# Two intersection-v2 seeds where pure_pursuit collided before the ego waited outside the
# junction and backed away from leaders backing into it (about 40 s of CPU together).


def test_at_the_intersection_the_ego_waits_outside_the_junction() -> None:
    # Seed 3: the ego used to stop inside the junction, giving way to one lane while in the
    # way of another, and was hit there at 9.9 s. Now it waits before the junction's entry.
    result = _episode("intersection-v2", "pure_pursuit", 3, time_limit_s=15.0)
    assert result.status is Status.TIME_LIMIT, result.status
    cols = result.log.columns()
    standing = cols["speed_mps"] < 0.1
    assert standing.any()
    # The ego drives towards -y; its lane ends at the junction's entry, y = 11 m (highway-env's
    # right-turn radius, 9 m, plus half a lane). Its front (a wheelbase, 5 m, ahead of the
    # pose, the rear axle) waits before that.
    front_y_m = cols["y_m"] + HIGHWAY_ENV_LENGTH_M * np.sin(cols["yaw_rad"])
    assert np.all(front_y_m[standing] > 11.0)


def test_at_the_intersection_the_ego_keeps_the_junction_clear_of_a_queue_that_stands() -> None:
    # Seed 3, only the speed set: two cars crash 25 m into the exit road at 13 s and the queue
    # behind them stands on the ego's left turn. regulated_pure_pursuit (and stanley) drove in
    # behind it and stood inside the junction, where a car backing out of the crossing road's
    # exit at up to 13 m/s (highway-env's traffic reverses when an oncoming car on the next lane
    # comes near) hit it at 43.6 s. Now it waits at the entry while the queue would leave it no
    # room beyond the junction's exit.
    result = _episode("intersection-v2", "regulated_pure_pursuit", 3, 45.0, tuned=False)
    assert result.status is Status.TIME_LIMIT, result.status
    cols = result.log.columns()
    # The pose is the rear axle, the front bumper a wheelbase (5 m) ahead; the ego drives
    # towards -y, and the junction's entry is at y = 11 m (see the test above).
    front_y_m = cols["y_m"] + HIGHWAY_ENV_LENGTH_M * np.sin(cols["yaw_rad"])
    assert np.all(front_y_m > 11.0)  # it never entered the junction


def test_at_the_intersection_a_queue_that_moves_on_leaves_room_in_time() -> None:
    # Seed 4: a rule that held the ego at the entry until the leader, one time gap on, had
    # left room beyond the exit kept it standing there for 12 s, where a car backing out of
    # the exit road beside its lane hit it at 22.9 s. The queue, moving, clears the exit by
    # the time the ego gets there: the ego drives on and arrives.
    result = _episode("intersection-v2", "pure_pursuit", 4, 30.0, tuned=False)
    assert result.status is Status.GOAL, (result.status, result.metrics["completion"])


def test_at_the_intersection_the_ego_backs_away_from_a_leader_backing_into_it() -> None:
    # Seed 2, the whole exit lane: a car in the exit lane brakes into reverse (highway-env's
    # exit-lane vehicles see the oncoming lane as the road ahead) and used to back into the
    # ego at 30 s.
    result = _episode("intersection-v2", "pure_pursuit", 2, env_fields={"exit_distance_m": None})
    assert result.status is Status.GOAL, result.status
    cols = result.log.columns()
    assert np.min(cols["speed_mps"]) < -0.5  # it backed off
    assert np.nanmin(cols["leader_speed_mps"]) < -0.5  # from a leader coming towards it


def test_the_blind_ego_collides_where_the_one_that_sees_does_not() -> None:
    blind = _episode("roundabout-v1", "pure_pursuit", 0, report_surroundings=False)
    seeing = _episode("roundabout-v1", "pure_pursuit", 0)
    assert blind.status is Status.COLLISION
    assert seeing.status is Status.GOAL
    reasons = seeing.log.columns()["stop_reason"]
    assert np.any(reasons == StopReason.YIELD.code)  # it gave way at the entry


def test_at_the_intersection_the_ego_arrives_before_the_exit_lanes_reversing_traffic() -> None:
    # Seed 0, only the speed set: when the path ran the whole exit lane, regulated_pure_pursuit
    # was hit there at 35.4 s, 52 m past the junction, backing at its 5 m/s limit: the car
    # ahead in the exit lane met an oncoming car (highway-env's exit-lane vehicles take the
    # oncoming lane for their road ahead) and braked into reverse, up to 14.1 m/s. The path
    # now ends where highway-env counts a vehicle arrived, 25 m into the exit road.
    result = _episode("intersection-v2", "regulated_pure_pursuit", 0, tuned=False)
    assert result.status is Status.GOAL, (result.status, result.metrics["completion"])
    assert result.metrics["collisions"] == 0


def test_the_traffic_benchmark_drives_each_scenario_at_its_declared_speed() -> None:
    from pathlib import Path

    from localmotion.sweep.spec import load_benchmark

    plan = load_benchmark(Path(__file__).parents[2] / "examples" / "highway-traffic.yaml")
    assert set(plan.controllers) == set(BUILT_IN)  # each with only its speed set, by the file
    speeds = plan.target_speeds()
    for scenario in plan.scenarios:
        assert {speeds[scenario, c] for c in plan.controllers} == {SPEED_MPS[scenario]}
