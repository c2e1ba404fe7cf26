"""The dynamic vehicle models' cost against the kinematic bicycle's, side by side in one process.

    python bench/bench_dynamics.py [--repeats 7] [--suite-repeats 3] [--rounds N] [--against REV]

Three models drive one closed-loop episode each — pure_pursuit (L_d = 10 m) on a 100 m circle
at 20 m/s for 30 s (1,500 ticks of 20 ms): `bicycle` (the kinematic bicycle with the BMW 320i's
wheelbase and limits, the baseline), CommonRoad's `kinematic_single_track` and `single_track`
(the BMW). Figures, CPU time, best of `repeats`:

1. *compiled*: µs per tick of the compiled loop alone (`kernel.run_episode` on the episode's
   arrays as `run.compiled` lays them out, its code loaded first), and × bicycle; the
   sub-steps a tick (`single_track`'s exact lateral step: `substep_s`'s alone, where the
   library has it; RK4's: those `dynamics.substeps` takes between the logged speeds of
   successive ticks);
2. *scalar step*: µs per call of the model's `step` alone, replayed over its own episode's
   (state, command) pairs; *scalar tick*: a whole scalar `run_episode` per tick;
3. *suite*: wall and CPU seconds of the default suite's kinematic part (its four shapes ×
   the built-in controllers × seeds 0–2, start perturbed, 60 episodes) through
   `run_benchmark` in this process with the engines `localmotion bench` chooses (records and
   traces written; numba's code loaded by a first, untimed run), as given and with every
   vehicle replaced by the BMW's bicycle or by its `single_track`, the three in turn
   `suite-repeats` times (each one's fastest); each one's ticks and CPU µs a tick, the CPU
   µs a tick of the compiled loop alone over its episodes (likewise in turn), and the
   sub-steps a tick of the `single_track` suite;
4. the integration error at the default sub-step: the single-track pose after the episode's commands
   against the same commands integrated with 64 sub-steps a period [m]; and the largest
   position [m] and side-slip [rad] gaps over an open-loop slalom (κ = 0.02·sin(2πt / 2.5 s),
   the speed command 5 m/s up from t = 2 s, 5 s) from 25, 2 and 1 m/s, likewise.
"""

from __future__ import annotations

import argparse
import itertools
import math
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import harness
import numpy as np
from bench_suite import through_benchmark

from localmotion.backends.kinematic.builtin import builtin_scenario
from localmotion.config import load_run
from localmotion.control import Command, SingleTrackConfig, VehicleState, dynamics
from localmotion.control.dynamics import SINGLE_TRACK, plant, substeps
from localmotion.geometry import Pose2D
from localmotion.plugins import make_backend, make_controller
from localmotion.run import batch, compiled, kernel, run_episode
from localmotion.run.tasks import EpisodeTask
from localmotion.sweep import BenchmarkPlan, InlineExecutor, resolve_benchmark
from localmotion.sweep.engines import BatchedExecutor
from localmotion.sweep.spec import DEFAULT_SCENARIOS, default_suite

BMW_BICYCLE = {  # the kinematic bicycle with the BMW 320i's wheelbase and limits
    "type": "bicycle",
    "wheelbase_m": 2.5789128,
    "max_steer_rad": 1.066,
    "max_steer_rate_radps": 0.4,
    "max_speed_mps": 30.0,
    "max_accel_mps2": 3.0,
    "max_decel_mps2": 6.0,
}
MODELS: dict[str, dict[str, Any]] = {
    "bicycle": BMW_BICYCLE,
    "kinematic_single_track": {"type": "kinematic_single_track", "parameters": "bmw_320i"},
    "single_track": {"type": "single_track", "parameters": "bmw_320i"},
}
SUITE_VEHICLES: dict[str, dict[str, Any] | None] = {
    "as given": None,
    "bicycle": BMW_BICYCLE,
    "single_track": MODELS["single_track"],
}


def _circle(vehicle: dict[str, Any]) -> EpisodeTask:
    run = load_run(
        {
            "scenario": {
                "type": "kinematic",
                "path": {"type": "circle", "radius_m": 100.0},
                "vehicle": vehicle,
                "initial_speed_mps": 20.0,
                "time_limit_s": 30.0,
            },
            "controller": {
                "type": "pure_pursuit",
                "target_speed_mps": 20.0,
                "lookahead_m": 10.0,
                "lookahead_gain_s": 0.0,
                "max_lookahead_m": 10.0,
            },
        }
    )
    return EpisodeTask(run.scenario, run.controller, 0)


def _pairs(task: EpisodeTask) -> list[tuple[VehicleState, Command]]:
    """The (state, command) of every tick of the task's scalar episode (slip 0: not logged)."""
    cols = batch.run_task(task).log.columns()
    names = ("x_m", "y_m", "yaw_rad", "speed_mps", "time_s", "steer_rad", "yaw_rate_radps")
    commands = (cols["cmd_speed_mps"], cols["cmd_curvature_1pm"])
    rows = zip(*(cols[n] for n in names), *commands, strict=True)
    return [
        (VehicleState(Pose2D(x, y, yaw), v, t, steer, rate), Command(cv, ck))
        for x, y, yaw, v, t, steer, rate, cv, ck in rows
    ]


def _compiled_episode(task: EpisodeTask) -> Callable[[], int]:
    """The task's episode in the compiled loop alone, its code loaded (compiled on a first
    run): a call runs it and returns its ticks."""
    chosen = batch.engine_of(0, task, {})
    assert chosen is not None, "an episode for the compiled loop"
    prepared, law = chosen
    arguments, vehicle = compiled.kernel_arguments(prepared, law)
    loop = kernel.loop_for(law, *vehicle).run_episode
    loop(*arguments)
    return lambda: int(loop(*arguments)[0])


def _compiled_tick_us(task: EpisodeTask, repeats: int) -> float:
    """µs per tick of the compiled loop alone on the task's episode."""
    episode = _compiled_episode(task)
    return harness.best_of(lambda: episode, repeats)


def _suite_loops_us(plans: dict[str, BenchmarkPlan], repeats: int) -> dict[str, tuple[float, int]]:
    """CPU µs a tick of the compiled loop alone over each plan's episodes (the plans in turn,
    `repeats` times, each one's fastest) and the ticks they run."""
    episodes = {
        name: [_compiled_episode(task) for task in _tasks(plan)] for name, plan in plans.items()
    }
    fastest = dict.fromkeys(plans, (math.inf, 0))
    for _ in range(repeats):
        for name, runs in episodes.items():
            start_s = time.process_time()
            ticks = sum(run() for run in runs)
            tick_us = (time.process_time() - start_s) / ticks * 1e6
            fastest[name] = (min(fastest[name][0], tick_us), ticks)
    return fastest


def _substeps_a_tick(episodes: list[tuple[Any, np.ndarray]], dt_s: float) -> float:
    """Sub-steps a tick between successive logged speeds of `episodes` ((vehicle, speeds)
    pairs): `substep_s`'s for `single_track`'s exact step (a library with
    `dynamics.linear_lateral`), else RK4's by `dynamics.substeps`."""
    count = ticks = 0
    exact = hasattr(dynamics, "linear_lateral")  # an older revision's: RK4 throughout
    for vehicle, speeds in episodes:
        model = plant(vehicle)
        steps = (vehicle.substep_s, model.stiff_rate_mps)
        for v0, v1 in itertools.pairwise(speeds):
            if exact and model.kind == SINGLE_TRACK:
                count += math.ceil(dt_s / steps[0] - 1e-9)
            else:
                accel = (v1 - v0) / dt_s
                count += substeps(model.params, model.kind, steps, (v0, v1), accel, dt_s)
        ticks += len(speeds) - 1
    return count / ticks


def _suite(vehicle: dict[str, Any] | None) -> BenchmarkPlan:
    """The default suite's kinematic part, on `vehicle` (None: the scenarios' own)."""
    scenarios = []
    for shape in DEFAULT_SCENARIOS:
        scenario = builtin_scenario(shape)
        assert scenario is not None
        scenarios.append({"name": shape, **scenario, **({"vehicle": vehicle} if vehicle else {})})
    return resolve_benchmark({**default_suite(), "scenarios": scenarios}, Path(), "suite")


def _suites_s(plans: dict[str, BenchmarkPlan], repeats: int) -> dict[str, tuple[float, float]]:
    """Wall and CPU seconds (this process's, which runs every episode) of each plan through
    `run_benchmark` with the engines `localmotion bench` chooses (records written): the plans
    in turn, `repeats` times, each one's fastest."""
    for plan in plans.values():
        through_benchmark(plan, BatchedExecutor(InlineExecutor()))  # compiled code loaded
    fastest = dict.fromkeys(plans, (math.inf, math.inf))
    for _ in range(repeats):
        for name, plan in plans.items():
            start_s = time.process_time()
            run = through_benchmark(plan, BatchedExecutor(InlineExecutor()))
            cpu_s = time.process_time() - start_s
            fastest[name] = (min(fastest[name][0], run.wall_s), min(fastest[name][1], cpu_s))
    return fastest


def _tasks(plan: BenchmarkPlan) -> list[EpisodeTask]:
    """The plan's episodes as tasks."""
    tasks = []
    for spec in plan.episodes:
        run = load_run({"scenario": spec.scenario, "controller": spec.controller})
        tasks.append(EpisodeTask(run.scenario, run.controller, spec.seed))
    return tasks


def _suite_logs(plan: BenchmarkPlan) -> list[tuple[Any, float, dict[str, np.ndarray]]]:
    """(vehicle, period [s], log columns) of each of the plan's episodes."""
    logs = []
    for task in _tasks(plan):
        [(result, _)] = batch.run_episodes([task])
        logs.append((task.scenario.vehicle, task.scenario.dt_s, result.log.columns()))
    return logs


def _error_m(task: EpisodeTask) -> float:
    """Pose gap after the episode's commands: default sub-steps against 64 a period."""
    pairs, dt_s = _pairs(task), task.scenario.dt_s
    coarse = task.scenario.vehicle
    fine = coarse.model_copy(update={"substep_s": dt_s / 64})
    a = b = pairs[0][0]
    for _, command in pairs:
        a = coarse.step(a, command, dt_s)
        b = fine.step(b, command, dt_s)
    return math.hypot(a.pose.x_m - b.pose.x_m, a.pose.y_m - b.pose.y_m)


def _slalom_gaps(speed_mps: float, dt_s: float = 0.02) -> tuple[float, float]:
    """Largest position [m] and side-slip [rad] gaps over the slalom from `speed_mps`: the
    single-track model at its default sub-steps against 64 a period."""
    coarse = SingleTrackConfig()
    fine = coarse.model_copy(update={"substep_s": dt_s / 64})
    a = b = VehicleState(Pose2D(0.0, 0.0, 0.0), speed_mps, 0.0)
    position_m = slip_rad = 0.0
    for k in range(int(5.0 / dt_s)):
        t = k * dt_s
        faster = 5.0 if t >= 2.0 else 0.0
        command = Command(speed_mps + faster, 0.02 * math.sin(2.0 * math.pi * t / 2.5))
        a, b = coarse.step(a, command, dt_s), fine.step(b, command, dt_s)
        gap_m = math.hypot(a.pose.x_m - b.pose.x_m, a.pose.y_m - b.pose.y_m)
        position_m, slip_rad = max(position_m, gap_m), max(slip_rad, abs(a.slip_rad - b.slip_rad))
    return position_m, slip_rad


def _suite_figures(repeats: int) -> harness.Figures:
    """The suite's figures (item 3 of the module's docstring but the sub-steps)."""
    plans = {name: _suite(vehicle) for name, vehicle in SUITE_VEHICLES.items()}
    loops = _suite_loops_us(plans, repeats)
    figures: harness.Figures = {}
    for name, (tick_us, _) in loops.items():
        figures[f"suite, {name}, compiled loop alone [CPU µs/tick]"] = tick_us
    for name, (wall_s, cpu_s) in _suites_s(plans, repeats).items():
        ticks = loops[name][1]
        figures[f"suite, {name} [s]"], figures[f"suite, {name} [CPU s]"] = wall_s, cpu_s
        figures[f"suite, {name} ticks"] = ticks
        figures[f"suite, {name} [CPU µs/tick]"] = cpu_s / ticks * 1e6
    for name in ("as given", "bicycle"):
        for unit in ("s", "CPU s", "CPU µs/tick"):
            figures[f"suite, single_track × {name} [{unit}]"] = (
                figures[f"suite, single_track [{unit}]"] / figures[f"suite, {name} [{unit}]"]
            )
        alone = "suite, {}, compiled loop alone [CPU µs/tick]"
        figures[f"suite, single_track × {name}, compiled loop alone"] = (
            figures[alone.format("single_track")] / figures[alone.format(name)]
        )
    return figures


def measure(args: argparse.Namespace) -> harness.Figures:
    """Every figure of the module's docstring."""
    figures: harness.Figures = {}
    for name, vehicle in MODELS.items():
        task = _circle(vehicle)
        figures[f"compiled {name} [µs/tick]"] = _compiled_tick_us(task, args.repeats)
        pairs, model, dt_s = _pairs(task), task.scenario.vehicle, task.scenario.dt_s

        def replay(pairs: Any = pairs, model: Any = model, dt_s: float = dt_s) -> int:
            for state, command in pairs:
                model.step(state, command, dt_s)
            return len(pairs)

        figures[f"scalar step {name} [µs]"] = harness.best_of(lambda r=replay: r, args.repeats)

        def episode(task: EpisodeTask = task, ticks: int = len(pairs)) -> int:
            backend, controller = make_backend("kinematic"), make_controller(task.controller)
            run_episode(backend, task.scenario, controller)
            return ticks

        figures[f"scalar tick {name} [µs]"] = harness.best_of(lambda e=episode: e, args.repeats)
        if name == "single_track":
            speeds = batch.run_task(task).log.columns()["speed_mps"]
            figures["single_track sub-steps a tick"] = _substeps_a_tick([(model, speeds)], dt_s)
    for name in MODELS:
        for kind in ("compiled", "scalar tick"):
            unit = "µs/tick" if kind == "compiled" else "µs"
            base = figures[f"{kind} bicycle [{unit}]"]
            figures[f"{kind} {name} × bicycle"] = figures[f"{kind} {name} [{unit}]"] / base
    figures.update(_suite_figures(args.suite_repeats))
    logs = _suite_logs(_suite(MODELS["single_track"]))
    figures["suite, single_track sub-steps a tick"] = _substeps_a_tick(
        [(vehicle, log["speed_mps"]) for vehicle, _, log in logs], logs[0][1]
    )
    figures["error at the default sub-step [m]"] = _error_m(_circle(MODELS["single_track"]))
    for speed_mps in (25.0, 2.0, 1.0):
        position_m, slip_rad = _slalom_gaps(speed_mps)
        figures[f"slalom from {speed_mps:g} m/s, position [m]"] = position_m
        figures[f"slalom from {speed_mps:g} m/s, slip [rad]"] = slip_rad
    return figures


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--suite-repeats", type=int, default=3)
    harness.main(parser, measure)
