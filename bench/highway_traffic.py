"""highway-env in traffic: collisions and route completion per environment and controller,
against highway-env's own `IDMVehicle` put in as the ego on the same environments and seeds.

    python bench/highway_traffic.py [--seeds 10] [--controllers pure_pursuit,stanley]
                                    [--envs highway-v0,roundabout-v1,intersection-v2]
                                    [--idm] [--blind] [--jobs 1] [--per-seed]
                                    [--time-limit-s 60] [--defaults]

Each built-in controller (fixed 3 m lookahead, or with `--defaults` its own defaults; 25 m/s on
highway-v0, 8 m/s elsewhere) drives the ego through the shared runner (the backend's default
reference point, the rear axle) with the traffic layer on (`driver.report_surroundings`);
`--blind` adds the same runs with it off (the behaviour before the layer). `--idm` adds
highway-env's `IDMVehicle` as the ego (its own IDM and lane changes, the same target speed and
destination, the same environment config and seeds), ended by the same rules: a collision, the
reference path's end, or the time limit. Prints a Markdown table: collisions and goals out of
the seeds, the median time to the goal, the smallest gap to a leader. `--per-seed` adds a
table of how each controller's episode ended: the time it stood, how far it got, and the share
of its last 10 s in which standing traffic blocked its path (`blocked_share`).
"""

from __future__ import annotations

import argparse
import itertools
import math
import statistics
from collections.abc import Iterable
from concurrent.futures import ProcessPoolExecutor
from typing import Any

import numpy as np

from localmotion.backends.highway import HighwayBackend, HighwayScenario
from localmotion.backends.highway.backend import ends_policy_step
from localmotion.geometry import ProgressTracker
from localmotion.interfaces import StopReason
from localmotion.plugins import controllers
from localmotion.run import run_episode

ENVS = ("highway-v0", "roundabout-v1", "intersection-v2")
SPEED_MPS = {"highway-v0": 25.0}  # 8 m/s elsewhere
TIME_LIMIT_S = 60.0
TUNING = {"lookahead_m": 3.0, "lookahead_gain_s": 0.0, "max_lookahead_m": 3.0}
IDM = "IDMVehicle ego"
STANDING_MPS = 0.1  # slower than this is standing [m/s]
QUEUE_M = 20.0  # a standing leader nearer than this blocks the path [m]
END_WINDOW_S = 10.0  # the last seconds of an episode that `blocked_share` looks at [s]


def scenario(env_id: str, see: bool = True, time_limit_s: float = TIME_LIMIT_S) -> HighwayScenario:
    """The scenario of `env_id` as swept: highway-v0 500 m of the ego's lane, 60 s."""
    env: dict[str, Any] = {"id": env_id}
    if env_id.startswith("highway"):
        env["path_length_m"] = 500.0
    return HighwayScenario.model_validate(
        {
            "env": env,
            "time_limit_s": time_limit_s,
            "driver": {"report_surroundings": see},
        }
    )


def builtin_controllers() -> list[str]:
    """The built-in controllers' names."""
    return sorted(
        e.name for e in controllers() if e.cls.__module__.startswith("localmotion_plugins.")
    )


def run_controller(
    env_id: str,
    name: str,
    seed: int,
    see: bool,
    time_limit_s: float = TIME_LIMIT_S,
    tuned: bool = True,
) -> dict[str, Any]:
    """One episode of a registered controller (`TUNING`, or only its speed set): status and
    traffic metrics."""
    entry = controllers().get(name)
    values = {**(TUNING if tuned else {}), "target_speed_mps": SPEED_MPS.get(env_id, 8.0)}
    fields = entry.config.model_fields
    config = entry.config.model_validate(
        {"type": name, **{k: v for k, v in values.items() if k in fields}}
    )
    sc = scenario(env_id, see, time_limit_s)
    result = run_episode(HighwayBackend(), sc, entry.cls(config), seed)
    m = result.metrics
    return {
        "status": result.status.value,
        "time_s": m.get("time_to_goal_s", math.nan),
        "min_gap_m": m.get("min_gap_m", math.nan),
        "seed": seed,
        **episode_end(result.log.columns()),
    }


def episode_end(cols: dict[str, np.ndarray]) -> dict[str, float]:
    """How the episode ended: seconds standing, progress [m], and the share of the last
    `END_WINDOW_S` in which standing traffic blocked the path — a standing leader within
    `QUEUE_M`, or a vehicle standing across the path (a `crossing` stop)."""
    t = cols["time_s"]
    dt_s = float(np.median(np.diff(t))) if t.size > 1 else 0.0
    last = t >= t[-1] - END_WINDOW_S
    queued = (cols["leader_gap_m"] < QUEUE_M) & (np.abs(cols["leader_speed_mps"]) < STANDING_MPS)
    across = cols["stop_reason"] == StopReason.CROSSING.code
    return {
        "standing_s": float(np.count_nonzero(cols["speed_mps"] < STANDING_MPS) * dt_s),
        "progress_m": float(cols["progress_m"][-1]),
        "blocked_share": float(np.mean((queued | across)[last])),
    }


def run_idm(env_id: str, seed: int, time_limit_s: float = TIME_LIMIT_S) -> dict[str, Any]:
    """One episode with highway-env's `IDMVehicle` as the ego."""
    from highway_env.vehicle.behavior import IDMVehicle

    sc = scenario(env_id, see=False, time_limit_s=time_limit_s)
    backend = HighwayBackend()
    path = backend.reset(sc, seed).path
    env = backend.env.unwrapped
    old = env.vehicle
    ego = IDMVehicle(old.road, old.position, old.heading, old.speed)
    ego.target_speed = SPEED_MPS.get(env_id, 8.0)
    destination = getattr(sc.env, "destination", None) or {"roundabout": "nxr"}.get(
        env_id.split("-")[0]
    )
    if destination is not None:
        ego.plan_route_to(destination)
    env.road.vehicles[env.road.vehicles.index(old)] = ego
    env.controlled_vehicles = [ego]
    tracker, dt_s = ProgressTracker(path), backend.dt_s
    own_hz, frequency_hz = type(env).default_config()["policy_frequency"], round(1 / dt_s)
    status, ticks = "time_limit", 0
    while ticks * dt_s < sc.time_limit_s:
        if sc.stepping_mode == "env":
            env.step([0.0, 0.0])
        else:
            env.road.act()
            env.road.step(dt_s)
        ticks += 1
        if sc.env.refreshes_traffic and ends_policy_step(ticks, own_hz, frequency_hz):
            sc.env.refresh_traffic(env)  # as the backend does: at the env's own rate
        if ego.crashed:
            status = "collision"
            break
        if tracker.update(*map(float, ego.position)).s_m >= path.length_m - sc.goal_tolerance_m:
            status = "goal"
            break
    backend.close()
    return {"status": status, "time_s": ticks * dt_s if status == "goal" else math.nan}


def _one(
    job: tuple[str, str, int, bool, float, bool],
) -> tuple[tuple[str, str, bool], dict[str, Any]]:
    env_id, name, seed, see, limit_s, tuned = job
    if name == IDM:
        return (env_id, name, see), run_idm(env_id, seed, limit_s)
    outcome = run_controller(env_id, name, seed, see, limit_s, tuned)
    return (env_id, name, see), outcome


def _row(key: tuple[str, str, bool], outcomes: Iterable[dict[str, Any]]) -> str:
    runs = list(outcomes)
    env_id, name, see = key
    statuses = [r["status"] for r in runs]
    times = [r["time_s"] for r in runs if r["status"] == "goal"]
    gaps = [r["min_gap_m"] for r in runs if math.isfinite(r.get("min_gap_m", math.nan))]
    layer = "—" if name == IDM else ("on" if see else "off")
    return (
        f"| {env_id} | {name} | {layer} | {statuses.count('collision')}/{len(runs)} | "
        f"{statuses.count('goal')}/{len(runs)} | "
        f"{statistics.median(times) if times else math.nan:.1f} | "
        f"{min(gaps) if gaps else math.nan:.2f} |"
    )


def main(argv: list[str] | None = None) -> int:
    """Run the sweep and print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=10, help="seeds 0..N-1")
    parser.add_argument("--controllers", default=",".join(builtin_controllers()))
    parser.add_argument("--envs", default=",".join(ENVS))
    parser.add_argument("--idm", action="store_true", help="add the IDMVehicle ego baseline")
    parser.add_argument("--blind", action="store_true", help="add runs without the layer")
    parser.add_argument("--jobs", type=int, default=1, help="worker processes")
    parser.add_argument("--per-seed", action="store_true", help="how each episode ended")
    parser.add_argument("--time-limit-s", type=float, default=TIME_LIMIT_S, help="per episode")
    parser.add_argument("--defaults", action="store_true", help="only the speed set")
    args = parser.parse_args(argv)
    names = args.controllers.split(",") + ([IDM] if args.idm else [])
    layers = (True, False) if args.blind else (True,)
    jobs = [
        (env_id, name, seed, see, args.time_limit_s, not args.defaults)
        for env_id in args.envs.split(",")
        for name in names
        for see in (layers if name != IDM else (False,))
        for seed in range(args.seeds)
    ]
    print(
        "| env | ego | traffic layer | collisions | goal | median time to goal [s] | "
        "min gap [m] |\n|---|---|---|---:|---:|---:|---:|",
        flush=True,
    )
    ends = []
    with ProcessPoolExecutor(args.jobs) as pool:  # results come in order: a row per group
        for key, group in itertools.groupby(pool.map(_one, jobs), key=lambda kv: kv[0]):
            outcomes = [outcome for _, outcome in group]
            print(_row(key, outcomes), flush=True)
            ends.extend((key, outcome) for outcome in outcomes if "seed" in outcome)
    if args.per_seed:
        print_ends(ends)
    return 0


def print_ends(ends: list[tuple[tuple[str, str, bool], dict[str, Any]]]) -> None:
    """The `--per-seed` table."""
    print(
        "\n| env | ego | seed | end | standing [s] | progress [m] | blocked share, last 10 s |"
        "\n|---|---|---:|---|---:|---:|---:|"
    )
    for (env_id, name, _), r in ends:
        print(
            f"| {env_id} | {name} | {r['seed']} | {r['status']} | {r['standing_s']:.1f} | "
            f"{r['progress_m']:.1f} | {r['blocked_share']:.2f} |"
        )


if __name__ == "__main__":
    raise SystemExit(main())
