"""Scripted traffic on the kinematic backend, and the traffic layer every controller gets."""

from __future__ import annotations

import math
from bisect import bisect_right
from typing import Any

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from localmotion.backends.kinematic import KinematicBackend
from localmotion.backends.kinematic.traffic import LeadVehicleConfig, profile_at
from localmotion.config import ConfigError, load_run
from localmotion.control.traffic import DriverConfig
from localmotion.geometry.arrays import last_at_or_before
from localmotion.interfaces import StopReason
from localmotion.plugins import controllers
from localmotion.run import EpisodeResult, run_episode

BUILTIN = (
    "pure_pursuit",
    "pure_pursuit_circle",
    "adaptive_pure_pursuit",
    "regulated_pure_pursuit",
    "stanley",
)
DRIVER = DriverConfig()
FRONT_M = 3.5  # the ego's front ahead of its rear axle [m]


def scenario(traffic: dict[str, Any], length_m: float = 300.0, **extra: Any) -> dict[str, Any]:
    return {
        "type": "kinematic",
        "path": {"type": "straight", "length_m": length_m},
        "vehicle": {
            "type": "bicycle",
            "max_speed_mps": 15.0,
            "max_accel_mps2": 2.5,
            "max_decel_mps2": 6.0,
        },
        "time_limit_s": 120.0,
        "dt_s": 0.05,
        "traffic": {"ego_front_m": FRONT_M, **traffic},
        **extra,
    }


def run(
    name: str, scenario_data: dict[str, Any], controller_cls: type | None = None
) -> EpisodeResult:
    loaded = load_run(
        {"scenario": scenario_data, "controller": {"type": name, "target_speed_mps": 12.0}}
    )
    cls = controller_cls or controllers().get(name).cls
    return run_episode(KinematicBackend(), loaded.scenario, cls(loaded.controller))


def columns(result: EpisodeResult) -> dict[str, np.ndarray]:
    return result.log.columns()


# A leader that brakes to a stop (3 m/s² at most), waits 7 s and drives off.
LEADER = {"start_s_m": 40.0, "speed_profile": [[0, 8], [10, 8], [13, 0], [20, 0], [25, 10]]}


@pytest.mark.parametrize("name", BUILTIN)
def test_follows_a_braking_leader_never_closer_than_the_minimum_gap(name: str) -> None:
    result = run(name, scenario({"leader": LEADER}))
    cols = columns(result)
    assert result.status.value == "goal", result.error
    assert result.metrics["collisions"] == 0
    # Measured: 2.50–2.53 m; IDM's standstill gap s0 is 2.5 m.
    assert result.metrics["min_gap_m"] >= DRIVER.min_gap_m - 0.01
    assert np.nanmin(cols["leader_gap_m"]) < 3.0  # it did queue up behind the stopped leader
    assert result.metrics["min_ttc_s"] > 1.5


@pytest.mark.parametrize("name", BUILTIN)
def test_stops_before_the_line_on_red_and_goes_on_green(name: str) -> None:
    light = {"s_m": 100.0, "red_s": 30.0, "green_s": 20.0, "amber_s": 3.0}
    result = run(name, scenario({"lights": [light]}))
    cols = columns(result)
    events = [event for _, event in result.log.events]
    assert result.status.value == "goal", result.error
    assert "red_light_violation" not in events
    away = cols["progress_m"] > 10.0  # not the start, where it stands before it drives off
    stopped = (cols["speed_mps"] < 0.05) & (cols["stop_reason"] == StopReason.RED_LIGHT.code)
    stopped &= away
    assert stopped.sum() * 0.05 > 10.0  # waited at the light
    front_m = cols["progress_m"][stopped] + FRONT_M
    assert np.all(front_m < 100.0)  # before the line…
    assert np.all(front_m > 100.0 - DRIVER.stop_line_margin_m - 0.3)  # …at the margin
    assert result.metrics["red_light_stops"] == 1
    assert result.metrics["time_to_goal_s"] > 30.0  # it did not leave before green


@pytest.mark.parametrize("name", BUILTIN)
def test_waits_before_an_obstacle_until_it_clears(name: str) -> None:
    result = run(name, scenario({"obstacles": [{"s_m": 150.0, "until_s": 40.0}]}))
    cols = columns(result)
    assert result.status.value == "goal", result.error
    assert result.metrics["collisions"] == 0
    waiting = cols["time_s"] < 40.0
    front_m = cols["progress_m"][waiting] + FRONT_M
    assert np.max(front_m) < 150.0 - DRIVER.min_gap_m + 0.1


# A leader s0 ahead of the standing ego that backs 2 m towards it, then drives off.
BACKING = {
    "start_s_m": 36.0,
    "speed_profile": [[0, 0], [2, 0], [3, -1], [4, -1], [5, 0], [12, 0], [16, 8]],
}
BACK_M = 1.0  # the ego's back behind its rear axle [m]


def backing_run(name: str, follower_front_m: float | None) -> EpisodeResult:
    """The ego s0 behind the `BACKING` leader, a car standing behind it (or none)."""
    traffic: dict[str, Any] = {"leader": BACKING, "ego_back_m": BACK_M}
    if follower_front_m is not None:
        traffic["follower"] = {"start_s_m": follower_front_m}
    data = scenario(traffic, initial_pose={"x_m": 30.0, "y_m": 0.0})
    data["vehicle"]["max_reverse_speed_mps"] = 3.0
    return run(name, data)


@pytest.mark.parametrize("name", BUILTIN)
def test_backs_away_from_a_backing_leader_only_into_the_room_behind(name: str) -> None:
    blind = backing_run(name, None)
    blind_back_m = float(np.min(columns(blind)["progress_m"])) - BACK_M
    # Measured: it backs 1.96 m, its back to 27.04 m.
    assert blind.status.value == "goal" and blind_back_m < 27.5
    # With a car 4 m behind it backs too, slower, keeping s0 to it (measured: 2.82 m).
    roomy = backing_run(name, 25.0)
    assert roomy.status.value == "goal" and roomy.metrics["collisions"] == 0, roomy.error
    assert np.min(columns(roomy)["speed_mps"]) < -0.5
    assert roomy.metrics["min_gap_behind_m"] >= DRIVER.min_gap_m
    # A car 1.5 m behind it (less than s0): it does not back at all, where blind it hit it.
    boxed = backing_run(name, 27.5)
    assert boxed.status.value == "goal" and boxed.metrics["collisions"] == 0, boxed.error
    assert boxed.metrics["min_gap_behind_m"] == pytest.approx(1.5)
    assert np.min(columns(boxed)["speed_mps"]) >= 0.0


def test_an_obstacle_that_stays_ends_the_episode_stopped_before_it() -> None:
    result = run("pure_pursuit", scenario({"obstacles": [{"s_m": 150.0}]}))
    cols = columns(result)
    assert result.status.value == "time_limit"
    assert result.metrics["collisions"] == 0
    assert cols["speed_mps"][-1] < 0.01
    assert 0.0 < cols["stop_distance_m"][-1] < DRIVER.min_gap_m + 0.1


def test_a_controller_that_handles_traffic_itself_is_not_bounded() -> None:
    # The same pure pursuit, declaring it answers for traffic, drives into the obstacle: the
    # backend reports the collision, and the bound above is what kept the others safe.
    base = controllers().get("pure_pursuit").cls

    class Reckless(base):  # type: ignore[misc, valid-type]
        handles_traffic = True

        def compute(self, state: Any, surroundings: Any) -> Any:
            return super().compute(state)

    result = run("pure_pursuit", scenario({"obstacles": [{"s_m": 150.0}]}), Reckless)
    assert result.status.value == "collision"
    assert result.metrics["collisions"] == 1
    assert np.all(np.isnan(columns(result)["speed_bound_mps"]))


def test_a_controller_can_read_the_surroundings_and_is_still_bounded() -> None:
    base = controllers().get("pure_pursuit").cls
    seen: list[float] = []

    class Reader(base):  # type: ignore[misc, valid-type]
        reads_surroundings = True

        def compute(self, state: Any, surroundings: Any) -> Any:
            if surroundings.leader is not None:
                seen.append(surroundings.leader.gap_m)
            return super().compute(state)

    result = run("pure_pursuit", scenario({"leader": LEADER}), Reader)
    assert result.status.value == "goal"
    assert len(seen) > 100 and min(seen) >= DRIVER.min_gap_m - 0.01
    np.testing.assert_allclose(seen, columns(result)["leader_gap_m"][: len(seen)])


def test_no_traffic_leaves_the_commands_alone() -> None:
    result = run("pure_pursuit", scenario({}, length_m=60.0))
    cols = columns(result)
    assert result.status.value == "goal"
    assert np.all(np.isnan(cols["speed_bound_mps"]))
    assert np.isnan(result.metrics["min_gap_m"]) and result.metrics["hard_brakes"] == 0


def test_a_follower_alone_is_logged_and_bounds_nothing() -> None:
    start = {"initial_pose": {"x_m": 3.0, "y_m": 0.0}}
    alone = run("pure_pursuit", scenario({}, length_m=60.0, **start))
    behind = {"follower": {"start_s_m": 0.0}}  # standing 3 m behind the ego's back
    followed = run("pure_pursuit", scenario(behind, length_m=60.0, **start))
    cols = columns(followed)
    assert followed.status.value == "goal"
    assert np.all(np.isnan(cols["speed_bound_mps"]))
    assert np.array_equal(cols["speed_mps"], columns(alone)["speed_mps"])
    # It stands at the start; the gap behind grows as the ego drives off.
    assert followed.metrics["min_gap_behind_m"] == 3.0 and cols["follower_gap_m"][-1] > 50.0


def test_lead_vehicle_profile_is_integrated_exactly() -> None:
    lead = LeadVehicleConfig(start_s_m=10.0, speed_profile=((0, 2), (2, 4), (4, 0)))

    def at(time_s: float) -> tuple[float, float]:
        return profile_at(*lead.breaks, time_s)

    assert at(2.0)[0] == pytest.approx(10.0 + 6.0)
    assert at(5.0)[0] == pytest.approx(10.0 + 6.0 + 4.0)
    assert at(1.0)[1] == pytest.approx(3.0) and at(9.0)[1] == 0.0
    assert at(0.0)[0] == 10.0 and at(1.0)[0] == pytest.approx(12.5)
    assert at(3.0)[0] == pytest.approx(16.0 + 3.0)  # inside a braking segment
    times_s = np.linspace(0.0, 6.0, 601)  # the position is the integral of the speed
    positions, speeds = np.array([at(t) for t in times_s]).T
    integral_m = 10.0 + np.concatenate(
        ([0.0], np.cumsum(np.diff(times_s) * 0.5 * (speeds[1:] + speeds[:-1])))
    )
    assert np.allclose(positions, integral_m, atol=1e-9)


@pytest.mark.parametrize(
    ("traffic", "message"),
    [
        ({"leader": {"start_s_m": 5, "speed_profile": [[1, 2]]}}, "first time must be 0"),
        ({"leader": {"start_s_m": 5, "speed_profile": [[0, 2], [0, 3]]}}, "increase strictly"),
        ({"leader": {"start_s_m": 5, "speed_profile": [[0, math.inf]]}}, "speeds must be finite"),
        ({"follower": {"start_s_m": -1}}, "greater than or equal to 0"),
        ({"lights": [{"s_m": 10, "red_s": 0}]}, "greater than 0"),
        ({"obstacles": [{"s_m": 10, "until": 3}]}, "unknown key"),
    ],
)
def test_traffic_config_is_validated(traffic: dict[str, Any], message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        load_run({"scenario": scenario(traffic), "controller": {"type": "pure_pursuit"}})


# A three-point turn (the built-in shape: cusps at 6.57 m and 7.62 m of 13.14 m) on a bicycle
# that may reverse, and traffic 4.4 m into the section after the second cusp. Tracked on the whole
# path at once, the ego was placed back on the first section there and four of the five
# controllers drove through it to the goal, with no collision reported.
AFTER_CUSPS = {
    "obstacle": ({"obstacles": [{"s_m": 12.0}]}, DRIVER.min_gap_m),
    "red light": ({"lights": [{"s_m": 12.0, "red_s": 1000.0}]}, DRIVER.stop_line_margin_m),
    "standing leader": (
        {"leader": {"start_s_m": 12.0, "speed_profile": [[0, 0]]}},
        DRIVER.min_gap_m,
    ),
}
TURN_FRONT_M = 0.4  # the small bicycle's front ahead of its rear axle [m]


@pytest.mark.parametrize("kind", list(AFTER_CUSPS))
@pytest.mark.parametrize("name", BUILTIN)
def test_traffic_after_a_three_point_turns_second_cusp_is_stopped_for(name: str, kind: str) -> None:
    traffic, gap_m = AFTER_CUSPS[kind]
    data = {
        "type": "kinematic",
        "path": {"type": "three_point_turn"},
        "vehicle": {"type": "bicycle", "max_reverse_speed_mps": 1.0},
        "time_limit_s": 30.0,
        "traffic": {"ego_front_m": TURN_FRONT_M, **traffic},
    }
    loaded = load_run({"scenario": data, "controller": {"type": name}})
    result = run_episode(
        KinematicBackend(), loaded.scenario, controllers().get(name).cls(loaded.controller)
    )
    cols = columns(result)
    front_m = cols["progress_m"] + TURN_FRONT_M
    assert result.status.value == "time_limit", (result.status, result.error)
    assert result.metrics["collisions"] == 0 and not {e for _, e in result.log.events}
    assert cols["progress_m"][-1] > 7.62 + 0.1  # past the second cusp
    assert np.max(front_m) < 12.0 - gap_m + 0.1  # stopped before it
    assert cols["speed_mps"][-1] == pytest.approx(0.0, abs=0.01)


@given(
    st.lists(st.floats(0.0, 100.0), min_size=1, max_size=12, unique=True).map(sorted),
    st.floats(-10.0, 110.0),
)
def test_the_compiled_profiles_search_is_bisects(times: list[float], time_s: float) -> None:
    """`last_at_or_before`, the search the compiled loop runs for the profiles'
    `bisect_right` (`localmotion.run.compiled_traffic`), is `bisect_right - 1`, on the breaks
    themselves too."""
    for t in (time_s, *times):
        assert last_at_or_before(times, t) == bisect_right(times, t) - 1
