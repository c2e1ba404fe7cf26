"""Per-tick CPU cost of the checkout containing the current folder, printed as one JSON object.

    cd <checkout> && python <this checkout>/bench/tick_probe.py --sizes 500 5000 --repeats 3

Run by `bench_tick_trees.py` once in each tree it compares, so every tree is timed by the same
code: only public APIs that every compared tree has are used. Figures are the best of
`repeats` runs of `time.process_time`, in µs per tick: each controller replaying the lesson
demo's states on the lesson shape at each size, the point-walking baseline (with
`--point-walking`), and the episode loop's own overhead (`run_episode` of the lesson demo
minus the same controller ticks and backend steps replayed alone).
"""

from __future__ import annotations

import argparse
import json
import time
from collections.abc import Callable
from functools import partial
from pathlib import Path as FilePath

from baselines import lesson_path
from bench_tracking import controller_run, demo_states, logged_states, point_walking_run

import localmotion
from localmotion.backends.kinematic import KinematicBackend, KinematicScenario
from localmotion.backends.kinematic.builtin import LESSON_SCENARIO
from localmotion.control import Command, VehicleState
from localmotion.geometry import Path
from localmotion.interfaces import Observation
from localmotion.plugins import controllers
from localmotion.run import run_episode


def best_cpu_s(run: Callable[[], object], repeats: int) -> float:
    """Best CPU time of `repeats` calls of `run` [s]."""
    best = float("inf")
    for _ in range(repeats):
        start = time.process_time()
        run()
        best = min(best, time.process_time() - start)
    return best


class _Recorder(KinematicBackend):
    """The kinematic backend, keeping every command it is given."""

    def __init__(self) -> None:
        super().__init__()
        self.commands: list[Command] = []

    def step(self, command: Command) -> Observation:
        self.commands.append(command)
        return super().step(command)


def loop_overhead_us(controller_name: str, repeats: int) -> float:
    """µs per tick the lesson demo's `run_episode` spends outside `compute` and `step`."""
    scenario = KinematicScenario.model_validate(LESSON_SCENARIO)
    entry = controllers().get(controller_name)
    recorder = _Recorder()
    result = run_episode(recorder, scenario, entry.cls(entry.config()))
    states = logged_states(result.log)

    def episode() -> None:
        run_episode(KinematicBackend(), scenario, entry.cls(entry.config()))

    def ticks() -> None:
        controller = entry.cls(entry.config())
        controller.reset(result.path, recorder.vehicle)
        for state in states:
            controller.compute(state)

    def steps() -> None:
        backend = KinematicBackend()
        backend.reset(scenario, 0)
        for command in recorder.commands:
            backend.step(command)

    parts = best_cpu_s(episode, repeats) - best_cpu_s(ticks, repeats) - best_cpu_s(steps, repeats)
    return parts / len(states) * 1e6


def per_tick_us(
    path: Path, states: list[VehicleState], args: argparse.Namespace, repeats: int
) -> dict[str, float]:
    """µs per tick of each controller (and the point-walking baseline) on `path`."""
    methods = {name: partial(controller_run, name, path, states) for name in args.controllers}
    if args.point_walking:
        methods["point_walking"] = partial(point_walking_run, path.points, states)
    figures = {}
    for name, prepare in methods.items():
        runs = [prepare() for _ in range(repeats)]  # set up (path acquired) untimed
        figures[name] = min(best_cpu_s(run, 1) for run in runs) / (len(states) - 1) * 1e6
    return figures


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[500, 5_000, 50_000, 500_000])
    parser.add_argument("--controllers", nargs="+", default=["pure_pursuit"])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--point-walking", action="store_true", help="time the baseline too")
    args = parser.parse_args()
    states = demo_states(900)
    base = Path(lesson_path())
    table: dict[str, dict[int, float]] = {}
    for size in args.sizes:
        path = base if size == len(base) else base.resampled(size)
        for name, us in per_tick_us(path, states, args, args.repeats).items():
            table.setdefault(name, {})[size] = us
    overhead = loop_overhead_us("pure_pursuit", args.repeats)
    checkout = str(FilePath(localmotion.__file__).resolve().parents[1])
    print(json.dumps({"checkout": checkout, "per_tick_us": table, "loop_overhead_us": overhead}))


if __name__ == "__main__":
    main()
