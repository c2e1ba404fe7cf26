"""highway-env's own IDMVehicle as the ego on the scenarios of examples/highway-traffic.yaml.

    python bench/highway_traffic.py [--seeds 10] [--scenarios highway-v0,intersection-v2]
                                    [--jobs 1]

The controllers' side of the comparison is the benchmark file itself (`localmotion bench
examples/highway-traffic.yaml`); this is the peer it is set against: highway-env's `IDMVehicle`
put in as the ego (its own IDM and lane changes, the scenario's `road_speed_mps` as its target
speed, the same destination, environment config and seeds), ended by the same rules: a
collision, the reference path's end, or the time limit. Prints a Markdown table: collisions
and goals out of the seeds, the median time to the goal.
"""

from __future__ import annotations

import argparse
import math
import statistics
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

from localmotion.backends.highway import HighwayBackend, HighwayScenario
from localmotion.backends.highway.backend import ends_policy_step
from localmotion.backends.highway.config import ROUNDABOUT_EXIT_NODES
from localmotion.geometry import ProgressTracker
from localmotion.sweep.spec import load_benchmark

BENCH_FILE = Path(__file__).resolve().parents[1] / "examples" / "highway-traffic.yaml"


def traffic_scenarios() -> dict[str, HighwayScenario]:
    """The scenarios of `BENCH_FILE`, by label."""
    return {s.label: s.config for s in load_benchmark(BENCH_FILE).episodes.scenarios}


def _destination(scenario: HighwayScenario) -> str | None:
    """The node the scenario's reference path leads to, where it has one."""
    env = scenario.env
    if hasattr(env, "destination"):
        return env.destination
    return ROUNDABOUT_EXIT_NODES[env.exit] if hasattr(env, "exit") else None


def run_idm(label: str, seed: int) -> dict[str, Any]:
    """One episode of scenario `label` with highway-env's `IDMVehicle` as the ego."""
    from highway_env.vehicle.behavior import IDMVehicle

    scenario = traffic_scenarios()[label]
    backend = HighwayBackend()
    path = backend.reset(scenario, seed).path
    env = backend.env.unwrapped
    old = env.vehicle
    ego = IDMVehicle(old.road, old.position, old.heading, old.speed)
    ego.target_speed = scenario.cruise_speed_mps()
    destination = _destination(scenario)
    if destination is not None:
        ego.plan_route_to(destination)
    env.road.vehicles[env.road.vehicles.index(old)] = ego
    env.controlled_vehicles = [ego]
    tracker, dt_s = ProgressTracker(path), backend.dt_s
    own_hz, frequency_hz = type(env).default_config()["policy_frequency"], round(1 / dt_s)
    status, ticks = "time_limit", 0
    while ticks * dt_s < scenario.time_limit_s:
        env.road.act()
        env.road.step(dt_s)
        ticks += 1
        if scenario.env.refreshes_traffic and ends_policy_step(ticks, own_hz, frequency_hz):
            scenario.env.refresh_traffic(env)  # as the backend does: at the env's own rate
        if ego.crashed:
            status = "collision"
            break
        progress_m = tracker.update(*map(float, ego.position)).s_m
        if progress_m >= path.length_m - scenario.goal_tolerance_m:
            status = "goal"
            break
    backend.close()
    return {"status": status, "time_s": ticks * dt_s if status == "goal" else math.nan}


def _one(job: tuple[str, int]) -> dict[str, Any]:
    return run_idm(*job)


def main(argv: list[str] | None = None) -> int:
    """Run the baseline and print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=10, help="seeds 0..N-1")
    parser.add_argument("--scenarios", default=",".join(traffic_scenarios()))
    parser.add_argument("--jobs", type=int, default=1, help="worker processes")
    args = parser.parse_args(argv)
    header = "| scenario | ego | collisions | goal | median time to goal [s] |"
    print(f"{header}\n|---|---|---:|---:|---:|", flush=True)
    with ProcessPoolExecutor(args.jobs) as pool:
        for label in args.scenarios.split(","):
            runs = list(pool.map(_one, [(label, seed) for seed in range(args.seeds)]))
            statuses = [r["status"] for r in runs]
            times = [r["time_s"] for r in runs if r["status"] == "goal"]
            print(
                f"| {label} | IDMVehicle | {statuses.count('collision')}/{len(runs)} | "
                f"{statuses.count('goal')}/{len(runs)} | "
                f"{statistics.median(times) if times else math.nan:.1f} |",
                flush=True,
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
