"""Per-tick controller cost against path size, next to two baselines run in the same process.

    python bench/bench_tracking.py [--ticks 900] [--repeats 5] [--rounds 1]

The states are those of one closed-loop run of the lesson's demo (pure_pursuit, kinematic
bicycle); every method is replayed over the same states on the lesson path and on the same shape
resampled to 5,000, 50,000 and 500,000 points, and so are the built-in controllers wrapped in
`CompiledTick` (their law in compiled code). Figures are the best of `repeats` runs, in µs per
tick (with `rounds`, the best over that many whole tables, measured one after the other).
Baselines: the lesson's approach (every segment searched every tick) and the point-walking
search of simple tracking scripts (see `baselines.py`).
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable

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
    which every tree `tick_probe.py` is run in has)."""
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
    """Best wall time, µs per tick, of the runs that `prepare` sets up (untimed) `repeats` times.

    A run returns the number of ticks it timed.
    """
    best = float("inf")
    for _ in range(repeats):
        run = prepare()
        start = time.perf_counter()
        ticks = run()
        best = min(best, (time.perf_counter() - start) / ticks * 1e6)
    return best


def controller_run(
    name: str, path: Path, states: list[VehicleState], compiled: bool = False
) -> Callable[[], int]:
    """A fresh controller that has acquired the path (whole-path search) on the first state;
    with `compiled`, wrapped in `CompiledTick`."""
    entry = controllers().get(name)
    controller = entry.cls(entry.config())
    if compiled:  # imported here: tick_probe.py runs this in trees that have no compiled tick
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


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ticks", type=int, default=900, help="ticks replayed per method")
    parser.add_argument("--repeats", type=int, default=5, help="best of this many runs")
    parser.add_argument(
        "--lesson-max-points",
        type=int,
        default=50_000,
        help="largest path the (slow) lesson baseline is timed on",
    )
    parser.add_argument(
        "--rounds", type=int, default=1, help="whole tables measured; each cell's best is kept"
    )
    args = parser.parse_args()
    states = demo_states(args.ticks)
    base = Path(lesson_path())
    paths = {size: base if size == len(base) else base.resampled(size) for size in SIZES}
    rows: dict[int, dict[str, float]] = {size: {} for size in SIZES}
    for round_ in range(args.rounds):  # a burst of load then spoils one round's cells only
        for size, path in paths.items():
            lesson = round_ == 0 and size <= args.lesson_max_points
            for method, us in measure(path, states, args.repeats, lesson).items():
                rows[size][method] = min(rows[size].get(method, float("inf")), us)
    methods = [*controllers().names(), "point_walking", "lesson_full_search"]
    print(f"per-tick cost [µs], {len(states) - 1} ticks of the lesson demo, best of {args.repeats}")
    print_table(rows, methods)
    print("\nin CompiledTick [µs]")
    print_table(rows, [f"{name}{TICK}" for name in COMPILED])
    for tick in ("", TICK):
        print_ratios(rows, tick)


def print_table(rows: dict[int, dict[str, float]], methods: list[str]) -> None:
    """One row of `methods`' figures per path size."""
    print(f"{'points':>8} " + " ".join(f"{m.replace(TICK, ''):>22}" for m in methods))
    for size, row in rows.items():
        print(f"{size:>8} " + " ".join(f"{row.get(m, float('nan')):>22.2f}" for m in methods))


def print_ratios(rows: dict[int, dict[str, float]], tick: str) -> None:
    """pure_pursuit against the baselines and across sizes; circle and adaptive against it."""
    pp = {size: row[f"pure_pursuit{tick}"] for size, row in rows.items()}
    print(f"\nratios for pure_pursuit{tick}:")
    lesson_ratio = rows[500]["lesson_full_search"] / pp[500]
    print(f"  lesson_full_search / pure_pursuit at 500 points: {lesson_ratio:.0f}x")
    for size in SIZES:
        walking = pp[size] / rows[size]["point_walking"]
        print(f"  pure_pursuit / point_walking at {size:>7} points: {walking:.3f}")
    for size in SIZES[1:]:
        print(f"  pure_pursuit at {size:>7} / at 500 points: {pp[size] / pp[500]:.3f}")
    for name in ("pure_pursuit_circle", "adaptive_pure_pursuit"):
        worst = max(rows[size][f"{name}{tick}"] / pp[size] for size in SIZES)
        print(f"  {name} / pure_pursuit, worst size: {worst:.2f}x")


if __name__ == "__main__":
    main()
