"""The compiled kinematic engine against the scalar episode loop: every built-in controller on
every built-in shape, on three vehicles (one saturating its steering and speed limits), on
paths that reverse at declared cusps, and in the conformance battery's situations at the edges
(facing away, behind the start, past the end, far off, a closed loop, standstill, a short path)
on both vehicle models, and outside a corner, gives the same status, metrics and per-tick log
(to 1e-12)."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import ClassVar, Literal

import numpy as np
import pytest
from episode_cases import BUILT_IN, VEHICLES, builtin_task, random_episode
from hypothesis import given, settings
from localmotion_plugins.pure_pursuit import pursue

import localmotion
from localmotion.backends.kinematic.builtin import (
    BUILTIN_SCENARIO_NAMES,
    REVERSING_SHAPES,
)
from localmotion.config.loading import load_run
from localmotion.control import CompiledLaw, PursuitConfig, PursuitController
from localmotion.geometry.arrays import point_ahead
from localmotion.plugins import controllers, make_backend, make_controller, register_plugin
from localmotion.plugins.manager import unregister_plugin
from localmotion.run import run_episode
from localmotion.run.batch import BATCHED, SCALAR, EpisodeTask, run_episodes, run_task
from localmotion.run.episode import EpisodeResult
from localmotion.testing import EDGE_VEHICLES, edge_cases

TIMING = ("compute_us", "mean_compute_us", "p95_compute_us")
TOLERANCE = 1e-12  # relative above 1, absolute below


def close(a: object, b: object) -> bool:
    """Equal to `TOLERANCE`, NaN equal to NaN; other values exactly equal."""
    if isinstance(a, float) and isinstance(b, float):
        if math.isnan(a) or math.isnan(b):
            return math.isnan(a) and math.isnan(b)
        return abs(a - b) <= TOLERANCE * max(1.0, abs(a))
    return a == b


def test_every_built_in_controller_declares_a_compiled_law() -> None:
    for name in BUILT_IN:
        assert controllers().get(name).compiled_law is not None, name
    assert controllers().get("heading_pursuit").compiled_law is None  # a third party's


def _assert_same(where: str, result: EpisodeResult, task: EpisodeTask) -> None:
    """`result` equals the scalar loop's episode of `task`: status, metrics, log and events."""
    scalar = run_episode(
        make_backend("kinematic"), task.scenario, make_controller(task.controller), task.seed
    )
    assert result.status == scalar.status, where
    assert list(result.metrics) == list(scalar.metrics), where  # the same metrics, in order
    differ = {
        k: (v, result.metrics[k])
        for k, v in scalar.metrics.items()
        if k not in TIMING and not close(v, result.metrics[k])
    }
    assert not differ, f"{where}: {differ}"
    ours, theirs = result.log.columns(), scalar.log.columns()
    for name, values in theirs.items():
        if name not in TIMING:
            np.testing.assert_allclose(
                ours[name], values, rtol=TOLERANCE, atol=TOLERANCE, err_msg=f"{where}: {name}"
            )
    assert result.log.events == scalar.log.events, where  # why it ended too, when it did


@pytest.mark.parametrize("controller", BUILT_IN)
def test_batched_equals_scalar_on_every_shape_and_vehicle(controller: str) -> None:
    cases = [
        (shape, vehicle, seed)
        for shape in BUILTIN_SCENARIO_NAMES
        for vehicle in VEHICLES
        for seed in (1,)  # seeded shapes (`random`) change with it
        if not (vehicle == "unicycle" and shape in REVERSING_SHAPES)
    ]
    tasks = [builtin_task(shape, vehicle, controller, seed) for shape, vehicle, seed in cases]
    statuses = set()
    for (shape, vehicle, seed), task, (result, engine) in zip(
        cases, tasks, run_episodes(tasks), strict=True
    ):
        where = f"{controller} on {shape} ({vehicle}, seed {seed})"
        assert engine == BATCHED, where
        _assert_same(where, result, task)
        statuses.add(result.status.value)
    assert "goal" in statuses


@pytest.mark.parametrize("controller", BUILT_IN)
def test_batched_equals_scalar_at_the_edges(controller: str) -> None:
    config = controllers().get(controller).config()
    cases = [
        (case, vehicle, scenario)
        for vehicle in EDGE_VEHICLES
        for case, scenario in edge_cases(1.0, vehicle).items()
    ]
    tasks = [EpisodeTask(scenario, config) for _, _, scenario in cases]
    for (case, vehicle, _), task, (result, engine) in zip(
        cases, tasks, run_episodes(tasks), strict=True
    ):
        where = f"{controller}: {case} ({vehicle.type})"
        assert engine == BATCHED, where
        _assert_same(where, result, task)


def test_an_unbatchable_episode_runs_on_the_scalar_loop() -> None:
    third_party = builtin_task("s_curve", "bicycle", "heading_pursuit", 0)
    ours = builtin_task("s_curve", "bicycle", "pure_pursuit", 0)
    (first, first_engine), (second, second_engine) = run_episodes([third_party, ours])
    assert (first_engine, second_engine) == (SCALAR, BATCHED)
    assert first.status.value == "goal" and second.status.value == "goal"


def test_a_compiled_law_must_be_a_compiled_law() -> None:
    from localmotion.errors import PluginError
    from localmotion.plugins.registry import ControllerEntry

    class Odd:
        Config = controllers().get("pure_pursuit").config
        compiled_law = int

    with pytest.raises(PluginError, match="compiled_law must be CompiledLaw or None"):
        ControllerEntry.of(Odd)


@pytest.mark.parametrize(
    "settings",
    [
        {"curvature_lookahead_m": 0.8},
        {"curvature_regulation": False, "approach_distance_m": 3.0},
        {"approach_distance_m": 0.0, "max_accel_mps2": math.inf, "max_decel_mps2": math.inf},
        {"max_accel_mps2": 0.4, "max_decel_mps2": 0.5},
        {"rotate_to_heading": False, "min_radius_m": 3.0},
    ],
    ids=[
        "fixed-curvature-lookahead",
        "no-curvature-regulation",
        "no-limits",
        "tight-limits",
        "no-rotation",
    ],
)
def test_regulated_pursuit_settings_batched_equal_scalar(settings: dict[str, object]) -> None:
    tasks, cases = [], []
    for shape in ("hairpin", "s_curve", "figure_eight"):
        for vehicle in ("bicycle", "unicycle"):
            task = builtin_task(shape, vehicle, "regulated_pure_pursuit", 2)
            config = task.controller.model_copy(update=settings)
            tasks.append(EpisodeTask(task.scenario, config, task.seed))
            cases.append(f"regulated_pure_pursuit {settings} on {shape} ({vehicle})")
    for where, task, (result, engine) in zip(cases, tasks, run_episodes(tasks), strict=True):
        assert engine == BATCHED, where
        _assert_same(where, result, task)


@settings(max_examples=12)
@given(random_episode())
def test_batched_equals_scalar_on_random_paths_and_poses(episode: tuple[dict, str]) -> None:
    """Paths, starts and vehicles nobody chose, every built-in controller."""
    scenario, vehicle = episode
    tasks = [
        EpisodeTask(config.scenario, config.controller, 0)
        for config in (
            load_run({"scenario": scenario, "controller": {"type": name}}) for name in BUILT_IN
        )
    ]
    for name, task, (result, engine) in zip(BUILT_IN, tasks, run_episodes(tasks), strict=True):
        where = f"{name} on {scenario['path']} from {scenario['initial_pose']} ({vehicle})"
        assert engine == BATCHED, where  # turns of at most 1.2 rad make no cusp
        _assert_same(where, result, task)


def test_batched_equals_scalar_outside_a_corner() -> None:
    """Started outside a right-angle corner, where the corner is the closest point (on both of
    its segments at once) for the first ticks: the heading error is measured against the same
    segment in every engine."""
    scenario = {
        "type": "kinematic",
        "path": {"type": "waypoints", "points": [[0.0, 0.0], [6.0, 0.0], [6.0, 6.0]]},
        "initial_pose": {"x_m": 7.0, "y_m": -1.5, "yaw_rad": math.pi / 2},
    }
    configs = [load_run({"scenario": scenario, "controller": {"type": n}}) for n in BUILT_IN]
    tasks = [EpisodeTask(config.scenario, config.controller) for config in configs]
    for name, task, (result, engine) in zip(BUILT_IN, tasks, run_episodes(tasks), strict=True):
        assert engine == BATCHED, name
        corner = (result.log.columns()["closest_x_m"] == 6.0) & (
            result.log.columns()["closest_y_m"] == 0.0
        )
        assert corner[:5].all(), f"{name}: the corner is not the closest point at the start"
        _assert_same(f"{name} outside a corner", result, task)


def _goal_cases() -> list[tuple[str, dict, dict]]:
    """(name, scenario, controller): the short final legs after a right angle for every
    built-in on both vehicles, a lookahead longer than the path, a corner too tight for the
    steering (re-approached; missed once `goal.recovery_s` is too short), drive-through goals,
    a stuck timer shorter than the start takes, a follower whose tolerance is wider than the
    goal's claiming arrival away from the end (on a short path) and beside it, and a cruise
    speed too slow to count as heading back from beyond the end."""
    cases = []
    for name in BUILT_IN:
        for vehicle in ("bicycle", "unicycle"):
            for leg_m in (0.5, 1.0):
                points = [[0.0, 0.0], [10.0, 0.0], [10.0, leg_m]]
                scenario = {"path": {"type": "waypoints", "points": points}}
                scenario["vehicle"] = {"type": vehicle}
                cases.append((f"{name} {vehicle} {leg_m} m leg", scenario, {"type": name}))
    corner = {"path": {"type": "waypoints", "points": [[0.0, 0.0], [5.0, 0.0], [5.0, 0.5]]}}
    corner["vehicle"] = {"type": "bicycle", "max_steer_rad": 0.2}
    adaptive = {"type": "adaptive_pure_pursuit"}
    long_aim = {"type": "pure_pursuit", "lookahead_m": 30.0, "max_lookahead_m": 30.0}
    short = {"type": "straight", "length_m": 1.5}
    wide = {"type": "pure_pursuit", "goal_tolerance_m": 2.0}
    crawl = {"type": "pure_pursuit", "target_speed_mps": 1e-4}
    beside, past = {"x_m": 1.4, "y_m": 0.5}, {"x_m": 2.5, "y_m": 0.0}
    return [
        *cases,
        ("lookahead 30 m", {"path": {"type": "sinusoid"}}, long_aim),
        ("tight corner", corner, adaptive),
        ("tight corner, 2 s to recover", {**corner, "goal": {"recovery_s": 2.0}}, adaptive),
        ("tight corner, pass", {**corner, "goal": {"mode": "pass"}}, adaptive),
        ("sinusoid, pass", {"path": {"type": "sinusoid"}, "goal": {"mode": "pass"}}, long_aim),
        ("stuck at the start", {"path": {"type": "sinusoid"}, "stuck_after_s": 0.3}, adaptive),
        ("arrival claimed away", {"path": short}, wide),
        ("arrival claimed beside the end", {"path": short, "initial_pose": beside}, wide),
        ("stopped past the end", {"path": short, "initial_pose": past}, crawl),
    ]


def test_the_goal_rules_batched_equal_scalar() -> None:
    """Arrival at a standstill, the recovery round the turning circle and its time limit,
    drive-through goals and the stuck timer: the compiled loop's endings are the scalar's."""
    cases = _goal_cases()
    configs = [
        load_run({"scenario": {"type": "kinematic", **scenario}, "controller": controller})
        for _, scenario, controller in cases
    ]
    tasks = [EpisodeTask(config.scenario, config.controller) for config in configs]
    statuses = set()
    for (where, _, _), task, (result, engine) in zip(
        cases, tasks, run_episodes(tasks), strict=True
    ):
        assert engine == BATCHED, where
        _assert_same(where, result, task)
        statuses.add(result.status.value)
    assert statuses == {"goal", "missed_goal", "stuck"}


def steer_carrot(path, lp, state, proj, dt_s, memory, notes) -> tuple[float, float, float, float]:
    """A third party's compiled law: the pursuit of the point a fixed arclength ahead (its
    curvature held near the end, as `PursuitController.steer` holds it: `pursue`)."""
    seg, s_vertex, _vertex, geo = path
    x, y, _yaw, _v, _steer_rad, _yaw_rate, c, s, _direction = state
    lookahead_m, max_curvature_1pm, tolerance_m = lp[0], lp[1], lp[2]
    tx, ty = point_ahead(seg, s_vertex, geo, proj[2] + lookahead_m, int(proj[3]))
    curvature = pursue(geo, x, y, c, s, (tx, ty), max_curvature_1pm, tolerance_m, memory)
    return curvature, tx, ty, lookahead_m


class FixedCarrot(PursuitController):
    """A third party's pursuit on a lookahead that does not change with speed."""

    class Config(PursuitConfig):
        type: Literal["fixed_carrot"] = "fixed_carrot"

    def scheduled_lookahead(self, speed_mps: float) -> float:
        return self.config.lookahead_m

    compiled_law: ClassVar[CompiledLaw] = CompiledLaw(
        ("lookahead_m", "max_curvature_1pm", "goal_tolerance_m"),
        lambda config, vehicle: {
            "lookahead_m": config.lookahead_m,
            "max_curvature_1pm": vehicle.max_curvature_1pm,
            "goal_tolerance_m": config.goal_tolerance_m,
        },
        steer_carrot,
    )


class _FixedCarrotPlugin:
    @localmotion.hookimpl
    def localmotion_register_controllers(self, register: Callable[[type], None]) -> None:
        register(FixedCarrot)


def test_a_third_party_compiled_law_gives_the_scalar_loops_results() -> None:
    register_plugin(_FixedCarrotPlugin(), name="fixed-carrot")
    try:
        cases = [(shape, vehicle) for shape in ("s_curve", "hairpin") for vehicle in VEHICLES]
        tasks = [builtin_task(shape, vehicle, "fixed_carrot", 3) for shape, vehicle in cases]
        for (shape, vehicle), task, (result, engine) in zip(
            cases, tasks, run_episodes(tasks), strict=True
        ):
            where = f"fixed_carrot on {shape} ({vehicle})"
            assert engine == BATCHED, where
            _assert_same(where, result, task)
    finally:
        unregister_plugin("fixed-carrot")


def _reversing_cases() -> list[tuple[str, dict]]:
    """(name, scenario): paths that declare where travel reverses, on both vehicle models."""
    park = {  # forwards, then backing up to the left: the goal is reached in reverse
        "type": "waypoints",
        "points": [[0.0, 0.0], [4.0, 0.0], [8.0, 0.0], [6.0, 1.0], [4.0, 2.0], [2.0, 2.5]],
        "reverse": [False, False, True, True, True, False],
    }
    there_and_back = {  # the cusp read from the geometry where it turns back on itself
        "type": "waypoints",
        "points": [[0.0, 0.0], [3.0, 0.0], [6.0, 0.0], [3.0, 0.4], [0.0, 1.0]],
        "detect_reversals_rad": 2.7,
    }
    cases = []
    for vehicle in ("bicycle", "unicycle"):
        reversing = {"type": vehicle, "max_reverse_speed_mps": 1.0}
        for name, path, goal in (
            ("parking, goal in reverse", park, {}),
            ("there and back", there_and_back, {}),
            ("three-point turn, pass", {"type": "three_point_turn"}, {"mode": "pass"}),
        ):
            scenario = {"type": "kinematic", "path": path, "vehicle": reversing, "goal": goal}
            cases.append((f"{name} ({vehicle})", scenario))
    return cases


@pytest.mark.parametrize("controller", BUILT_IN)
def test_batched_equals_scalar_on_reversing_paths(controller: str) -> None:
    """Declared cusps (a `reverse` column, reversals read from the geometry, the three-point
    turn), the last section reversed, drive-through goals: the compiled loop tracks the
    sections as the scalar loop and its follower do (a follower that does not reverse at
    cusps stays on the scalar loop)."""
    cases = _reversing_cases()
    configs = [
        load_run({"scenario": scenario, "controller": {"type": controller}})
        for _, scenario in cases
    ]
    tasks = [EpisodeTask(config.scenario, config.controller) for config in configs]
    forwards = tasks[0].controller.model_copy(update={"reverse_at_cusps": False})
    tasks.append(EpisodeTask(tasks[0].scenario, forwards))
    cases.append(("parking, no reversing", {}))
    # Hard stops at the cusp and at the goal in reverse: the braking floor binds reversing.
    hard = tasks[0].controller.model_copy(update={"goal_decel_mps2": 6.0})
    vehicle = tasks[0].scenario.vehicle.model_copy(update={"max_decel_mps2": 6.0})
    tasks.append(EpisodeTask(tasks[0].scenario.model_copy(update={"vehicle": vehicle}), hard))
    cases.append(("parking, hard stops", {}))
    results = run_episodes(tasks)
    for (where, _), task, (result, engine) in zip(cases, tasks, results, strict=True):
        where = f"{controller}: {where}"
        assert engine == (BATCHED if task.controller.reverse_at_cusps else SCALAR), where
        _assert_same(where, result, task)
    reversed_goal = results[0][0].log.columns()["cmd_speed_mps"]
    assert results[0][0].status.value == "goal" and (reversed_goal < 0.0).any(), controller


FRONT_M = 3.5  # the ego's front ahead of its pose, in the traffic cases [m]


def _traffic_case(traffic: dict, **scenario: object) -> dict:
    """A scenario on a straight road at 8 m/s, braking at up to 4 m/s², in `traffic`."""
    return {
        "type": "kinematic",
        "path": {"type": "straight", "length_m": 70.0},
        "vehicle": {"type": "bicycle", "max_speed_mps": 12.0, "max_decel_mps2": 4.0},
        "initial_speed_mps": 8.0,
        "time_limit_s": 16.0,
        "dt_s": 0.05,
        "traffic": {"ego_front_m": FRONT_M, **traffic},
        **scenario,
    }


def _red_at(before_m: float) -> dict:
    """The ego at 8 m/s, its light turning red when its front is `before_m` before the line:
    stopping 1 m before it from 9 m takes the braking limit, 4 m/s² (the ego, a tick of
    0.4 m later, clears the line from 9 m and stops from 9.05 m)."""
    line_m = FRONT_M + 8.0 * 2.0 + before_m
    light = {"s_m": line_m, "red_s": 5.0, "green_s": 2.0, "amber_s": 0.0, "offset_s": 5.0}
    return _traffic_case({"lights": [light]})


TRAFFIC_CASES = {
    "a leader braking to a stop, then driving on": _traffic_case(
        {
            "leader": {
                "start_s_m": 12.0,
                "speed_profile": [[0, 8.0], [2, 8.0], [4, 0.0], [7, 0.0], [8, 8.0]],
            }
        },
        stuck_after_s=2.0,  # held behind it for longer: not stuck
    ),
    "red at the braking limit: cleared": _red_at(9.0),
    "red within the braking limit: stopped for": _red_at(9.05),
    "an amber light, then red, and an obstacle leaving": _traffic_case(
        {
            "lights": [
                {"s_m": 30.0, "red_s": 3.0, "green_s": 4.0, "amber_s": 2.0, "offset_s": 7.0}
            ],
            "obstacles": [{"s_m": 45.0, "until_s": 9.0}],
        }
    ),
    "a leader backing towards the ego, a vehicle behind": _traffic_case(
        {
            "ego_back_m": 1.0,
            "leader": {
                "start_s_m": 20.0,
                "speed_profile": [[0, 0.0], [1, -2.0], [3, -2.0], [4, 0.0], [6, 0.0], [7, 6.0]],
            },
            "follower": {"start_s_m": 2.0, "speed_profile": [[0, 0.0], [2, 0.5], [3, 0.0]]},
        },
        initial_pose={"x_m": 10.0, "y_m": 0.0},
        initial_speed_mps=0.0,
        vehicle={"type": "bicycle", "max_speed_mps": 12.0, "max_reverse_speed_mps": 2.0},
        stuck_after_s=2.0,
    ),
    "a leader backing into an ego that cannot reverse": _traffic_case(
        {"leader": {"start_s_m": 12.0, "speed_profile": [[0, 0.0], [1, -3.0]]}},
        initial_speed_mps=0.0,
        vehicle={"type": "bicycle", "max_reverse_speed_mps": 0.0},
    ),
    "a collision with a standing obstacle": _traffic_case(
        {"obstacles": [{"s_m": 8.0}]}, initial_speed_mps=12.0
    ),
    "a three-point turn, traffic after its second cusp": {
        "type": "kinematic",
        "path": {"type": "three_point_turn"},
        "vehicle": {"type": "bicycle", "max_reverse_speed_mps": 1.0},
        "time_limit_s": 30.0,
        "traffic": {
            "ego_front_m": 0.3,
            "ego_back_m": 0.1,
            "lights": [{"s_m": 9.5, "red_s": 14.0, "green_s": 30.0, "offset_s": 0.0}],
            "obstacles": [{"s_m": 11.0, "until_s": 20.0}],
        },
    },
}
TRAFFIC_EVENTS = ("collision", "red_light_violation")


@pytest.mark.parametrize("controller", BUILT_IN)
def test_batched_equals_scalar_in_scripted_traffic(controller: str) -> None:
    """Every traffic rule is in the compiled loop: the leader, the vehicle behind, the lights
    and their decisions at the braking limit, obstacles, collisions, on a cusp path too."""
    tasks = [
        EpisodeTask(
            load_run({"scenario": scenario, "controller": {"type": controller}}).scenario,
            controllers().get(controller).config(target_speed_mps=8.0),
        )
        for scenario in TRAFFIC_CASES.values()
    ]
    statuses, red_stops = [], []
    for case, task, (result, engine) in zip(TRAFFIC_CASES, tasks, run_episodes(tasks), strict=True):
        where = f"{controller}: {case}"
        assert engine == BATCHED, where
        _assert_same(where, result, task)
        scalar = run_task(task)
        events = [e for e in scalar.log.events if e[1] in TRAFFIC_EVENTS]
        assert result.log.events == events, where
        statuses.append(result.status.value)
        red_stops.append(result.metrics["red_light_stops"])
    assert statuses[-3:-1] == ["collision", "collision"] and "goal" in statuses
    assert red_stops[1:3] == [0, 1]  # the braking limit lies between the two lights
