"""Arrival means stopped: the cases where goals were missed near the path's end reach them."""

from __future__ import annotations

import pytest
from episode_cases import BUILT_IN

from localmotion.config.loading import load_run
from localmotion.plugins import backends, controllers
from localmotion.run import run_episode


def _run(scenario: dict, controller: dict):
    config = load_run({"scenario": scenario, "controller": controller})
    entry = controllers().get(config.controller.type)
    backend = backends().get(config.scenario.type).cls()
    return run_episode(backend, config.scenario, entry.cls(config.controller))


def _assert_stopped_at_the_goal(result) -> None:
    assert result.status.value == "goal", (result.status, result.log.events)
    cols = result.log.columns()
    end_x, end_y = result.path.end_xy
    assert abs(cols["speed_mps"][-1]) <= 0.05
    assert ((cols["x_m"][-1] - end_x) ** 2 + (cols["y_m"][-1] - end_y) ** 2) ** 0.5 <= 0.2 * 2**0.5


@pytest.mark.parametrize("vehicle", ["bicycle", "unicycle"])
@pytest.mark.parametrize("leg_m", [0.5, 1.0])
@pytest.mark.parametrize("name", BUILT_IN)
def test_a_short_final_leg_after_a_right_angle_is_reached(
    name: str, leg_m: float, vehicle: str
) -> None:
    # Before: the pursuits stopped 0.31-0.32 m from the end of the 0.5 m leg (missed_goal);
    # stanley on the unicycle missed both legs.
    scenario = {
        "type": "kinematic",
        "path": {"type": "waypoints", "points": [[0, 0], [10, 0], [10, leg_m]]},
        "vehicle": {"type": vehicle},
    }
    _assert_stopped_at_the_goal(_run(scenario, {"type": name}))


def test_a_lookahead_longer_than_the_path_is_left_still_arrives() -> None:
    # Before: lookahead_m 30 on the 25.9 m sinusoid stopped 7.9 m from the end (missed_goal).
    controller = {"type": "pure_pursuit", "lookahead_m": 30.0, "max_lookahead_m": 30.0}
    _assert_stopped_at_the_goal(
        _run({"type": "kinematic", "path": {"type": "sinusoid"}}, controller)
    )


def test_a_corner_too_tight_for_the_steering_is_re_approached() -> None:
    # Before: adaptive_pure_pursuit with max_steer_rad 0.2 stopped 0.5 m short, never retried.
    scenario = {
        "type": "kinematic",
        "path": {"type": "waypoints", "points": [[0, 0], [5, 0], [5, 0.5]]},
        "vehicle": {"type": "bicycle", "max_steer_rad": 0.2},
    }
    _assert_stopped_at_the_goal(_run(scenario, {"type": "adaptive_pure_pursuit"}))
