"""How an episode ends: one rule in the episode loop, the same for every backend and controller."""

from __future__ import annotations

import json
import math
import re
import subprocess
import sys
from pathlib import Path as FilePath
from typing import ClassVar, Literal

import numpy as np
import pytest

from localmotion.backends.kinematic import KinematicBackend, KinematicScenario
from localmotion.backends.kinematic.backend import OffsetConfig, PoseConfig
from localmotion.backends.kinematic.shapes import StraightPath
from localmotion.control import Command, ControllerConfig, UnicycleConfig, VehicleSpec, VehicleState
from localmotion.geometry import Path, ProgressTracker
from localmotion.interfaces import Status
from localmotion.run import LOG_COLUMNS, EpisodeLog, episode_metrics, run_episode
from localmotion.run.log import TABLE_ROWS
from localmotion.testing import edge_failures

README = FilePath(__file__).resolve().parents[2] / "README.md"


class _Straight:
    """Drives straight ahead at a constant speed; may claim arrival after a given time."""

    class Config(ControllerConfig):
        type: Literal["straight_ahead"] = "straight_ahead"

    speed_mps: ClassVar[float] = 1.0

    def __init__(self, claim_after_s: float = math.inf) -> None:
        self.claim_after_s = claim_after_s

    def reset(self, path: Path, vehicle: VehicleSpec) -> None:
        """Nothing to remember."""

    def compute(self, state: VehicleState) -> Command:
        """Straight on; goal_reached once `claim_after_s` has passed."""
        return Command(self.speed_mps, 0.0, goal_reached=state.time_s >= self.claim_after_s)


def _straight(lateral_m: float = 0.0, **fields: object) -> KinematicScenario:
    settings: dict[str, object] = {"initial_speed_mps": 1.0, "time_limit_s": 30.0, **fields}
    return KinematicScenario(
        path=StraightPath(length_m=5.0),
        vehicle=UnicycleConfig(),
        initial_offset=OffsetConfig(lateral_m=lateral_m),
        **settings,
    )


PASS = {"goal": {"mode": "pass"}}


def test_a_controller_that_never_stops_misses_the_goal_it_only_drove_through() -> None:
    result = run_episode(KinematicBackend(), _straight(lateral_m=0.1), _Straight())
    assert result.status is Status.MISSED_GOAL
    cols = result.log.columns()
    # It reached the end line and had the recovery time, 20 s, to come back.
    crossed_s = cols["time_s"][np.argmax(cols["x_m"] >= 5.0)]
    assert result.metrics["duration_s"] == pytest.approx(crossed_s + 20.0, abs=0.021)
    assert cols["x_m"][-1] > 20.0
    ((when, why),) = result.log.events
    assert when == pytest.approx(result.metrics["duration_s"])
    assert why == "missed_goal: not back in the goal box 20 s after reaching the end line"


def test_a_drive_through_goal_is_reached_when_the_end_line_is_crossed() -> None:
    result = run_episode(KinematicBackend(), _straight(lateral_m=0.1, **PASS), _Straight())
    assert result.status is Status.GOAL
    x = result.log.columns()["x_m"]
    assert 5.0 <= x[-1] < 5.0 + 1.0 * 0.02 + 1e-9  # the first tick past the end line


def test_crossing_the_end_line_between_ticks_counts_even_when_no_tick_is_inside() -> None:
    # 1 m per tick and a 0.2 m box: the ticks land at x = 4.5 and 5.5, on either side of it.
    scenario = _straight(
        dt_s=1.0,
        initial_pose=PoseConfig(x_m=0.5, y_m=0.1, yaw_rad=0.0),
        goal_tolerance_m=0.2,
        **PASS,
    )
    result = run_episode(KinematicBackend(), scenario, _Straight())
    assert result.status is Status.GOAL
    assert result.log.columns()["x_m"][-1] == pytest.approx(5.5)


def test_passing_the_end_outside_the_box_is_a_missed_goal_not_a_drive_off() -> None:
    result = run_episode(KinematicBackend(), _straight(lateral_m=0.5, **PASS), _Straight())
    assert result.status is Status.MISSED_GOAL
    assert result.metrics["duration_s"] < 6.0  # ended at the end line, not at the time limit
    assert result.log.columns()["x_m"][-1] < 5.05


class _Standstill:
    """Stands still, commanding 0 m/s, from `from_s` on (1 m/s before)."""

    def __init__(self, from_s: float = 0.0) -> None:
        self.from_s = from_s

    def reset(self, path: Path, vehicle: VehicleSpec) -> None:
        """Nothing to remember."""

    def compute(self, state: VehicleState) -> Command:
        """1 m/s straight on until `from_s`, then 0."""
        return Command(1.0 if state.time_s < self.from_s else 0.0, 0.0)


def test_a_standstill_with_nothing_ahead_ends_stuck_within_the_set_time() -> None:
    scenario = _straight(initial_speed_mps=0.0, stuck_after_s=3.0)
    result = run_episode(KinematicBackend(), scenario, _Standstill(from_s=1.0))
    assert result.status is Status.STUCK
    # Moving on until 1 s (and braking for 0.25 s at 4 m/s²), then 3 s without progress.
    assert 3.9 <= result.metrics["duration_s"] <= 4.3
    assert result.metrics["status"] == "stuck"
    ((when, why),) = result.log.events
    assert when == result.metrics["duration_s"]
    assert why.startswith("stuck: less than 0.1 m of progress in 3 s at 0.")
    assert why.endswith("nothing holding the ego")


def test_a_standstill_held_by_an_obstacle_is_not_stuck() -> None:
    traffic = {"obstacles": [{"s_m": 2.0}]}
    scenario = _straight(initial_speed_mps=0.0, stuck_after_s=3.0, time_limit_s=10.0)
    scenario = scenario.model_copy(update={"traffic": type(scenario.traffic)(**traffic)})
    result = run_episode(KinematicBackend(), scenario, _Straight())
    assert result.status is Status.TIME_LIMIT
    assert result.log.columns()["x_m"][-1] < 2.0


def test_arrival_claimed_away_from_the_goal_is_a_missed_goal() -> None:
    result = run_episode(KinematicBackend(), _straight(), _Straight(claim_after_s=1.0))
    assert result.status is Status.MISSED_GOAL
    assert result.metrics["duration_s"] == pytest.approx(1.0)


def test_arrival_claimed_at_speed_inside_the_box_is_no_goal() -> None:
    result = run_episode(KinematicBackend(), _straight(), _Straight(claim_after_s=4.85))
    # Still claimed once the vehicle, never slowing, has left the box: a missed goal.
    assert result.status is Status.MISSED_GOAL
    assert result.log.columns()["x_m"][-1] > 5.2
    assert result.log.events[-1][1] == "missed_goal: arrival claimed outside the goal box"


def _readme_controller() -> type:
    block = re.search(
        r"```python\n# localmotion_heading/__init__.py\n(.*?)```", README.read_text(), re.S
    )
    assert block is not None, "README.md no longer shows the plugin example"
    namespace: dict[str, object] = {}
    code = compile(block.group(1), "README.md", "exec", dont_inherit=True)
    exec(code, namespace)  # the README is ours
    return namespace["HeadingPursuit"]  # type: ignore[return-value]


def test_the_readme_plugin_example_stops_at_the_goal() -> None:
    """Issue 11 item 9: the README's example never says it arrived; the loop ends it anyway."""
    cls = _readme_controller()
    controller = cls(cls.Config())  # type: ignore[attr-defined]
    result = run_episode(KinematicBackend(), KinematicScenario(path=StraightPath()), controller)
    assert result.status is Status.GOAL, result.error
    assert result.metrics["completion"] == pytest.approx(1.0)
    assert result.metrics["duration_s"] < 25.0  # 20 m at 1 m/s, not the 120 s time limit


def test_the_readme_plugin_example_passes_the_edge_battery() -> None:
    cls = _readme_controller()
    assert edge_failures(lambda: cls(cls.Config())) == []  # type: ignore[attr-defined]


class _Tracking:
    """Brakes to stop 0.1 m short of the path's end, never saying it arrived."""

    def reset(self, path: Path, vehicle: VehicleSpec) -> None:
        """Track `path`."""
        self.tracker = ProgressTracker(path)

    def compute(self, state: VehicleState) -> Command:
        """v = sqrt(2·a·d) towards the stop, a = 1 m/s²."""
        progress = self.tracker.update(state.pose.x_m, state.pose.y_m)
        left_m = max(self.tracker.path.length_m - 0.1 - progress.s_m, 0.0)
        return Command(min(1.0, math.sqrt(2.0 * left_m)), 0.0)


def test_stopping_inside_the_box_is_the_goal_without_crossing_the_end() -> None:
    scenario = _straight(lateral_m=0.15, initial_speed_mps=0.0)
    result = run_episode(KinematicBackend(), scenario, _Tracking())
    assert result.status is Status.GOAL
    cols = result.log.columns()
    assert abs(cols["speed_mps"][-1]) <= 0.05
    assert 4.85 < cols["x_m"][-1] < 4.91  # stopped 0.1 m short, inside the 0.2 m box


def test_steering_reversals_count_direction_changes_above_the_dead_band() -> None:
    t = np.arange(101) * 0.02  # 2 s
    path = Path([(0.0, 0.0), (1.0, 0.0)])

    def reversals(steer: np.ndarray, kind: str = "bicycle") -> float:
        log = EpisodeLog(vehicle_kind=kind)
        for k, time_s in enumerate(t):
            row = dict.fromkeys(LOG_COLUMNS[:TABLE_ROWS], 0.0)
            row["time_s"], row["steer_rad"], row["cmd_curvature_1pm"] = (
                time_s,
                steer[k],
                2 * steer[k],
            )
            log.rows.append(tuple(row.values()))
        return float(episode_metrics(log, path, Status.GOAL)["steer_rate_reversals_per_s"])

    # A 3-tick zigzag: rate +, -, +, ... 0.35 rad/s; it reverses every tick.
    zigzag = 0.007 * (np.arange(101) % 2)
    assert reversals(zigzag) == pytest.approx(99 / 2.0)
    # Noise below the dead-band (1e-4 rad per tick = 0.005 rad/s) is not chatter.
    assert reversals(1e-4 * (np.arange(101) % 2)) == 0.0
    # A slow sine (0.5 Hz): two reversals in 2 s.
    assert reversals(0.2 * np.sin(math.pi * t + 0.1)) == pytest.approx(1.0)
    # A unicycle has no steering angle: its commanded curvature is counted instead.
    flat = np.zeros(101)
    assert reversals(flat, "unicycle") == 0.0
    log_kind = {"bicycle": reversals(zigzag, "bicycle"), "unicycle": reversals(zigzag, "unicycle")}
    assert log_kind["unicycle"] == log_kind["bicycle"]


def test_a_unicycle_has_no_steering_rate() -> None:
    result = run_episode(KinematicBackend(), _straight(lateral_m=0.1), _Tracking())
    assert math.isnan(result.metrics["rms_steer_rate_radps"])  # undefined, not 0
    assert result.metrics["rms_curvature_rate_1pms"] >= 0.0


SUMO_STANDSTILL = """
import json
from pathlib import Path
from localmotion.backends.sumo import SumoBackend, SumoScenario
from localmotion.control import Command
from localmotion.run import run_episode

class Standstill:
    def reset(self, path, vehicle):
        pass

    def compute(self, state):
        return Command(0.0, 0.0)

ring = Path({ring!r})
scenario = SumoScenario(net_file=ring / "ring.net.xml", route_edges=["e0", "e1", "e2", "e3"],
                        time_limit_s=60, stuck_after_s=5)
result = run_episode(SumoBackend(), scenario, Standstill())
print(json.dumps([result.status.value, result.metrics["duration_s"], result.log.events]))
"""


def test_a_standstill_on_a_sumo_road_with_nothing_ahead_ends_stuck() -> None:
    # Before: the ego stood until SUMO teleported it away (`removed`), nothing said why.
    pytest.importorskip("libsumo")
    ring = FilePath(__file__).resolve().parents[2] / "sumo_scenarios" / "ring"
    script = SUMO_STANDSTILL.format(ring=str(ring))
    done = subprocess.run(  # libsumo: one simulation per process
        [sys.executable, "-c", script], capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 0, done.stderr
    status, duration_s, events = json.loads(done.stdout.strip().splitlines()[-1])
    assert status == "stuck"
    assert 5.0 <= duration_s <= 5.5
    assert events[-1][1].startswith("stuck: less than 0.1 m of progress in 5 s")
