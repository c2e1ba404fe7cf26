"""Per-tick controller cost against path size, next to two baselines run in the same process.

    python bench/bench_tracking.py [--ticks 900] [--repeats 5] [--sizes N ...] [--json FILE]
        [--against REV]

The states are those of one closed-loop run of the lesson's demo (pure_pursuit, kinematic
bicycle); every method is replayed over the same states on the lesson path and on the same shape
resampled to 5,000, 50,000 and 500,000 points, and so are the built-in controllers wrapped in
`CompiledTick` (their law in compiled code). Figures are the best of `repeats` runs, in µs per
tick, wall clock (with `--rounds`, the best over that many whole tables).
Baselines: the lesson's approach (every segment searched every tick) and the point-walking
search of simple tracking scripts (see `baselines.py`).
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable

import harness
import numpy as np
from baselines import PointWalkingPursuit, lesson_path, lesson_tick

from localmotion.backends.kinematic import KinematicBackend, KinematicScenario
from localmotion.backends.kinematic.builtin import LESSON_SCENARIO
from localmotion.control import VehicleState
from localmotion.geometry import Path, Pose2D
from localmotion.plugins import controllers
from localmotion.run import run_episode
from localmotion.run.log import EpisodeLog

SIZES = (500, 5_000, 50_000, 500_000)
LOOKAHEAD_M = 2.0  # the lesson's L_d at 1.5 m/s
LESSON_TICK_BUDGET = 60  # ticks of the (slow) lesson baseline timed per size
COMPILED = ("pure_pursuit", "pure_pursuit_circle", "adaptive_pure_pursuit")
COMPILED += ("regulated_pure_pursuit", "stanley")  # timed in `CompiledTick` too
TICK = " (compiled tick)"


def demo_states(ticks: int) -> list[VehicleState]:
    """The states of the lesson's demo run, tick by tick, in Python floats as the episode loop
    hands them to a controller (numpy scalars would make every tick's arithmetic ~1.5x
    slower)."""
    scenario = KinematicScenario.model_validate(LESSON_SCENARIO)
    entry = controllers().get("pure_pursuit")
    log = run_episode(KinematicBackend(), scenario, entry.cls(entry.config())).log
    cols = {name: values.tolist() for name, values in log.columns().items()}
    count = min(ticks, len(cols["time_s"]))
    return [
        VehicleState(
            Pose2D(cols["x_m"][k], cols["y_m"][k], cols["yaw_rad"][k]), 1.5, cols["time_s"][k]
        )
        for k in range(count)
    ]


def logged_states(log: EpisodeLog) -> list[VehicleState]:
    """The states an episode's log records, tick by tick, in Python floats (from its columns,
    which every revision `--against` measures has)."""
    cols = {name: values.tolist() for name, values in log.columns().items()}
    return [
        VehicleState(
            Pose2D(cols["x_m"][k], cols["y_m"][k], cols["yaw_rad"][k]),
            cols["speed_mps"][k],
            cols["time_s"][k],
            cols["steer_rad"][k],
            cols["yaw_rate_radps"][k],
        )
        for k in range(len(cols["time_s"]))
    ]


def best_us_per_tick(prepare: Callable[[], Callable[[], int]], repeats: int) -> float:
    """`harness.best_of`, wall clock."""
    return harness.best_of(prepare, repeats, time.perf_counter)


def controller_run(
    name: str, path: Path, states: list[VehicleState], compiled: bool = False
) -> Callable[[], int]:
    """A fresh controller that has acquired the path (whole-path search) on the first state;
    with `compiled`, wrapped in `CompiledTick`."""
    entry = controllers().get(name)
    controller = entry.cls(entry.config())
    if compiled:  # imported here: numba only where timed
        from localmotion.run.tick import CompiledTick

        controller = CompiledTick(controller)
    controller.reset(path, KinematicBackend().vehicle)
    controller.compute(states[0])

    def run() -> int:
        for state in states[1:]:
            controller.compute(state)
        return len(states) - 1

    return run


def point_walking_run(points: np.ndarray, states: list[VehicleState]) -> Callable[[], int]:
    """A fresh point-walking tracker that has found its first nearest waypoint."""
    tracker = PointWalkingPursuit(points, LOOKAHEAD_M)
    tracker.tick(states[0].pose.x_m, states[0].pose.y_m, states[0].pose.yaw_rad)

    def run() -> int:
        for state in states[1:]:
            tracker.tick(state.pose.x_m, state.pose.y_m, state.pose.yaw_rad)
        return len(states) - 1

    return run


def lesson_run(points: np.ndarray, states: list[VehicleState]) -> Callable[[], int]:
    """The lesson's tick on an evenly spaced sample of the states (it is too slow for all)."""
    sample = states[:: max(1, len(states) // LESSON_TICK_BUDGET)][:LESSON_TICK_BUDGET]

    def run() -> int:
        for state in sample:
            lesson_tick(points, state.pose.x_m, state.pose.y_m, state.pose.yaw_rad, LOOKAHEAD_M)
        return len(sample)

    return run


def measure(path: Path, states: list[VehicleState], repeats: int, lesson: bool) -> dict[str, float]:
    """µs per tick of every registered controller, the built-in ones' `CompiledTick` and the
    baselines on `path`."""
    row = {
        name: best_us_per_tick(lambda n=name: controller_run(n, path, states), repeats)
        for name in controllers().names()
    }
    for name in COMPILED:
        row[f"{name}{TICK}"] = best_us_per_tick(
            lambda n=name: controller_run(n, path, states, compiled=True), repeats
        )
    row["point_walking"] = best_us_per_tick(lambda: point_walking_run(path.points, states), repeats)
    if lesson:
        row["lesson_full_search"] = best_us_per_tick(lambda: lesson_run(path.points, states), 1)
    return row


def figures(args: argparse.Namespace) -> dict[str, float]:
    """µs per tick of every method at every path size, named 'METHOD @POINTS'."""
    states = demo_states(args.ticks)
    base = Path(lesson_path())
    paths = {size: base if size == len(base) else base.resampled(size) for size in args.sizes}
    found: dict[str, float] = {}
    for size, path in paths.items():
        lesson = size <= args.lesson_max_points
        for method, us in measure(path, states, args.repeats, lesson).items():
            found[f"{method} @{size}"] = us
    return found


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ticks", type=int, default=900, help="ticks replayed per method")
    parser.add_argument("--repeats", type=int, default=5, help="best of this many runs")
    parser.add_argument(
        "--sizes", type=int, nargs="+", default=SIZES, help="path sizes [points] to time on"
    )
    parser.add_argument(
        "--lesson-max-points",
        type=int,
        default=50_000,
        help="largest path the (slow) lesson baseline is timed on",
    )
    harness.main(parser, figures)
