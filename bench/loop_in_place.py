"""Where a tick of the lesson demo's `run_episode` goes, timed in place.

    python bench/loop_in_place.py [--repeats 7] [--no-gc]

`loop_overhead.py` gives the loop's overhead as the episode minus the same controller ticks and
backend steps replayed alone. This script times them inside the episode instead: the
controller's `compute` and the backend's `step` and `reset` are each timed around their calls
(subclasses adding the timing), and so is `episode_metrics`. What remains of the episode's
time is the loop's own code: its log row and progress query, the end rules, the traffic
guard, the clock. It also replays the episode's own states through a fresh controller, to
compare `compute` in place with `compute` alone. Figures are µs per tick, from the fastest of
`repeats` episodes (wall clock, `time.perf_counter_ns`). With `--no-gc` the garbage collector
is off throughout.
"""

from __future__ import annotations

import argparse
import gc
import json
import time

from bench_tracking import logged_states

from localmotion.backends.kinematic import KinematicBackend, KinematicScenario
from localmotion.backends.kinematic.builtin import LESSON_SCENARIO
from localmotion.control import Command, VehicleState
from localmotion.interfaces import Observation
from localmotion.plugins import controllers
from localmotion.run import episode, run_episode

clock = time.perf_counter_ns
SPENT_NS = {"compute": 0, "step": 0, "reset": 0, "metrics": 0}
PURSUIT = controllers().get("pure_pursuit")


class TimedBackend(KinematicBackend):
    """The kinematic backend, its `step` and `reset` timed."""

    def step(self, command: Command) -> Observation:
        start = clock()
        obs = super().step(command)
        SPENT_NS["step"] += clock() - start
        return obs

    def reset(self, scenario: KinematicScenario, seed: int) -> Observation:  # type: ignore[override]
        start = clock()
        obs = super().reset(scenario, seed)
        SPENT_NS["reset"] += clock() - start
        return obs


class TimedPursuit(PURSUIT.cls):  # type: ignore[misc, valid-type]
    """`pure_pursuit`, its `compute` timed."""

    def compute(self, state: VehicleState) -> Command:
        start = clock()
        command = super().compute(state)
        SPENT_NS["compute"] += clock() - start
        return command


METRICS = episode.episode_metrics


def timed_metrics(*args: object) -> object:
    """`episode_metrics`, timed."""
    start = clock()
    metrics = METRICS(*args)
    SPENT_NS["metrics"] += clock() - start
    return metrics


def in_place(scenario: KinematicScenario) -> tuple[dict[str, float], object]:
    """One timed episode: µs per tick of each part and of the loop's own code; its result."""
    for name in SPENT_NS:
        SPENT_NS[name] = 0
    start = clock()
    result = run_episode(TimedBackend(), scenario, TimedPursuit(PURSUIT.config()))
    total_ns = clock() - start
    ticks = len(result.log.columns()["time_s"])
    parts = {name: spent / ticks / 1e3 for name, spent in SPENT_NS.items()}
    parts["loop's own code"] = total_ns / ticks / 1e3 - sum(parts.values())
    parts["episode"] = total_ns / ticks / 1e3
    return parts, result


def replayed_us(result: object) -> float:
    """µs per tick of a fresh controller replaying the episode's states alone."""
    states = logged_states(result.log)  # type: ignore[attr-defined]
    controller = PURSUIT.cls(PURSUIT.config())
    controller.reset(result.path, KinematicBackend().vehicle)  # type: ignore[attr-defined]
    start = clock()
    for state in states:
        controller.compute(state)
    return (clock() - start) / len(states) / 1e3


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--no-gc", action="store_true", help="the garbage collector off")
    args = parser.parse_args()
    if args.no_gc:
        gc.disable()
    episode.episode_metrics = timed_metrics  # type: ignore[assignment]
    scenario = KinematicScenario.model_validate(LESSON_SCENARIO)
    runs = [in_place(scenario) for _ in range(args.repeats)]
    parts, result = min(runs, key=lambda run: run[0]["episode"])
    parts["compute replayed alone"] = min(replayed_us(result) for _ in range(args.repeats))
    print(json.dumps({name: round(value, 2) for name, value in parts.items()}))


if __name__ == "__main__":
    main()
