"""The episode loop's own cost per tick, with a controller and a backend that cost nothing.

    python bench/loop_overhead.py [--repeats 7] [--json FILE] [--against REV] [--rounds N]

The lesson demo's episode is run once and every observation the backend returned and every
command the controller returned are kept. Then `run_episode` runs it again with stand-ins
that hand those back in order: the loop does all it does in a real episode (its own progress
search, the log, the end rules, the traffic guard, the metrics) around a `compute` and a
`step` that only read a list. The stand-ins' own cost, timed alone the same way (alternating
with the episodes), is taken off. Figures: µs per
tick, best of `repeats`, CPU time; the metrics (`episode_metrics`, included) are also timed
alone on the episode's log, per tick of it, and so is the loop's progress search (a
`SectionTracker` on the recorded poses). Last, the whole episode with the real controller
and backend, per tick: `pure_pursuit`, `pure_pursuit` in `CompiledTick`, and `pure_pursuit`
in scripted traffic (`bench_traffic.LESSON_TRAFFIC`: a lead vehicle that stops and drives
on, a light).
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable

import harness
from bench_traffic import LESSON_TRAFFIC

from localmotion.backends.kinematic import KinematicBackend, KinematicScenario
from localmotion.backends.kinematic.builtin import LESSON_SCENARIO
from localmotion.control import Command, VehicleSpec, VehicleState
from localmotion.geometry import Path, SectionTracker
from localmotion.interfaces import Observation, Status
from localmotion.plugins import controllers
from localmotion.run import episode_metrics, run_episode

PURSUIT = controllers().get("pure_pursuit")


class Recording(KinematicBackend):
    """The kinematic backend, keeping every observation it returns."""

    def __init__(self) -> None:
        super().__init__()
        self.observations: list[Observation] = []

    def reset(self, scenario: KinematicScenario, seed: int) -> Observation:  # type: ignore[override]
        self.observations = [super().reset(scenario, seed)]
        return self.observations[0]

    def step(self, command: Command) -> Observation:
        self.observations.append(super().step(command))
        return self.observations[-1]


class ReplayedBackend:
    """Hands back a recorded episode's observations, one per step."""

    def __init__(self, observations: list[Observation], vehicle: VehicleSpec, dt_s: float):
        self.observations, self.vehicle, self.dt_s = observations, vehicle, dt_s

    def reset(self, scenario: object, seed: int) -> Observation:
        self._next = iter(self.observations)
        return next(self._next)

    def step(self, command: Command) -> Observation:
        return next(self._next)

    def close(self) -> None:
        """Nothing to close."""


class ReplayedController:
    """Hands back a recorded episode's commands, one per tick (a built-in follower takes
    its progress from the loop)."""

    Config = PURSUIT.config

    def __init__(self, commands: list[Command]) -> None:
        self.commands = commands

    def reset(self, path: Path, vehicle: VehicleSpec) -> None:
        self._next = iter(self.commands)

    def compute(self, state: VehicleState) -> Command:
        return next(self._next)


def whole_episode(scenario: KinematicScenario, compiled: bool, ticks: int) -> Callable[[], int]:
    """The real episode, on the kinematic backend, with `pure_pursuit` (in `CompiledTick`)."""
    controller = PURSUIT.cls(PURSUIT.config())
    if compiled:
        from localmotion.run.tick import CompiledTick  # numba: imported only where timed

        controller = CompiledTick(controller)  # type: ignore[assignment]
        run_episode(KinematicBackend(), scenario, controller)  # the compiled law loaded

    def run() -> int:
        assert len(run_episode(KinematicBackend(), scenario, controller).log.rows) == ticks
        return ticks

    return run


def measure(args: argparse.Namespace) -> dict[str, float]:
    """The figures, µs per tick (and the episode's ticks)."""
    scenario = KinematicScenario.model_validate(LESSON_SCENARIO)
    recording = Recording()
    result = run_episode(recording, scenario, PURSUIT.cls(PURSUIT.config()))
    commands = [row[7:9] for row in result.log.rows]  # type: ignore[attr-defined]
    recorded = [Command(speed, kappa) for speed, kappa in commands]
    ticks = len(recorded)
    backend = ReplayedBackend(recording.observations, recording.vehicle, recording.dt_s)
    figures: dict[str, float] = {"ticks": ticks}
    controller = ReplayedController(recorded)

    def replayed() -> int:
        again = run_episode(backend, scenario, controller)
        assert again.status is result.status is Status.GOAL and len(again.log.rows) == ticks
        return ticks

    def stand_ins() -> int:
        backend.reset(scenario, 0)
        controller.reset(result.path, recording.vehicle)
        for obs in recording.observations[:ticks]:
            controller.compute(obs.state)
        for _ in range(ticks - 1):  # the last tick ends the episode before a step
            backend.step(recorded[0])
        return ticks

    episode_us = alone_us = math.inf
    for _ in range(args.repeats):  # alternated, so that a slow minute slows both
        episode_us = min(episode_us, harness.best_of(lambda: replayed, 1))
        alone_us = min(alone_us, harness.best_of(lambda: stand_ins, 1))
    figures["loop"] = episode_us - alone_us

    def metrics() -> int:
        episode_metrics(result.log, result.path, Status.GOAL)
        return ticks

    figures["of which metrics"] = harness.best_of(lambda: metrics, args.repeats)
    states = [obs.state for obs in recording.observations[:ticks]]
    poses = [(s.pose.x_m, s.pose.y_m, s.speed_mps) for s in states]

    def searches() -> int:  # the loop's own search (`update` in a tree before `progress`)
        tracker = SectionTracker(result.path)
        search = getattr(tracker, "progress", tracker.update)
        for x_m, y_m, speed_mps in poses:
            search(x_m, y_m, speed_mps)
        return ticks

    figures["of which progress search"] = harness.best_of(lambda: searches, args.repeats)
    for name, wrap in (("pure_pursuit", False), ("CompiledTick(pure_pursuit)", True)):
        figures[f"episode, {name}"] = harness.best_of(
            lambda wrap=wrap: whole_episode(scenario, wrap, ticks), args.repeats
        )
    busy = KinematicScenario.model_validate({**LESSON_SCENARIO, "traffic": LESSON_TRAFFIC})
    busy_ticks = len(run_episode(KinematicBackend(), busy, PURSUIT.cls(PURSUIT.config())).log.rows)
    figures["episode, pure_pursuit in scripted traffic"] = harness.best_of(
        lambda: whole_episode(busy, False, busy_ticks), args.repeats
    )
    return figures


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7)
    harness.main(parser, measure)
