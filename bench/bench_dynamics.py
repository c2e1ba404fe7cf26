"""The single-track model's cost per tick against the kinematic bicycle's, in one process.

    python bench/bench_dynamics.py [--repeats 7]

Two measurements, both on the scalar loop:

1. the vehicle model's `step` alone, replayed over the 1,500 (state, command) pairs of one
   closed-loop episode (pure_pursuit on a 100 m circle at 20 m/s; each model replays the
   states of its own episode), µs per call, best of `repeats`;
2. whole episodes through `run_episode` (that scenario, every model), ms per episode and µs
   per tick, best of `repeats`.

Also the RK4 error at the default sub-step: the single-track model's pose after the episode's
commands against the same commands integrated with 64 sub-steps a period.
"""

from __future__ import annotations

import argparse
import math
import time
from typing import Any

from localmotion.config import load_run
from localmotion.control import Command, VehicleState
from localmotion.geometry import Pose2D
from localmotion.plugins import make_backend, make_controller
from localmotion.run import run_episode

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


def _run(vehicle: dict[str, Any]) -> Any:
    return load_run(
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


def _pairs(run: Any) -> list[tuple[VehicleState, Command]]:
    log = run_episode(make_backend("kinematic"), run.scenario, make_controller(run.controller)).log
    cols = log.columns()
    slips = [0.0] * len(cols["time_s"])  # the log keeps no slip: replay from slip 0
    return [
        (
            VehicleState(Pose2D(x, y, yaw), v, t, steer, rate, slip),
            Command(cv, ck),
        )
        for x, y, yaw, v, t, steer, rate, slip, cv, ck in zip(
            cols["x_m"],
            cols["y_m"],
            cols["yaw_rad"],
            cols["speed_mps"],
            cols["time_s"],
            cols["steer_rad"],
            cols["yaw_rate_radps"],
            slips,
            cols["cmd_speed_mps"],
            cols["cmd_curvature_1pm"],
            strict=True,
        )
    ]


def _best(fn: Any, repeats: int) -> float:
    best = math.inf
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - start)
    return best


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--repeats", type=int, default=7)
    repeats = parser.parse_args().repeats
    runs = {name: _run(v) for name, v in MODELS.items()}
    step_us, tick_us = {}, {}
    for name, run in runs.items():
        pairs = [(float(s.pose.x_m), s, c) for s, c in ((s, c) for s, c in _pairs(run))]
        model, dt = run.scenario.vehicle, run.scenario.dt_s

        def replay(model: Any = model, pairs: Any = pairs, dt: float = dt) -> None:
            for _, state, command in pairs:
                model.step(state, command, dt)

        step_us[name] = _best(replay, repeats) / len(pairs) * 1e6

        def episode(run: Any = run) -> None:
            run_episode(make_backend("kinematic"), run.scenario, make_controller(run.controller))

        ticks = len(pairs)
        tick_us[name] = _best(episode, repeats) / ticks * 1e6
    base_step, base_tick = step_us["bicycle"], tick_us["bicycle"]
    print("| model | step [µs] | × bicycle | episode tick [µs] | × bicycle |")
    print("|---|---:|---:|---:|---:|")
    for name in MODELS:
        print(
            f"| {name} | {step_us[name]:.1f} | {step_us[name] / base_step:.2f} | "
            f"{tick_us[name]:.1f} | {tick_us[name] / base_tick:.2f} |"
        )
    print(f"\nRK4 error at the default sub-step: {_rk4_error_m(runs['single_track']):.2e} m")


def _rk4_error_m(run: Any) -> float:
    """Pose gap after the episode's commands: default sub-steps against 64 a period."""
    pairs = _pairs(run)
    coarse = run.scenario.vehicle
    fine = coarse.model_copy(update={"substep_s": run.scenario.dt_s / 64})
    a = b = pairs[0][0]
    for _, command in pairs:
        a = coarse.step(a, command, run.scenario.dt_s)
        b = fine.step(b, command, run.scenario.dt_s)
    return math.hypot(a.pose.x_m - b.pose.x_m, a.pose.y_m - b.pose.y_m)


if __name__ == "__main__":
    main()
