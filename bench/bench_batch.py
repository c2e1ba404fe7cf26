"""The compiled kinematic engine against the scalar episode loop, side by side in one process.

    python bench/bench_batch.py [--episodes 1000] [--scalar-sample 40] [--controller NAME]
                                [--traffic] [--rounds N] [--json FILE] [--against REV]

A sweep of `episodes` kinematic episodes — pure_pursuit (or another built-in controller) with a
grid of 20 settings (the lookahead schedule; Stanley's gain and softening) on five built-in
shapes, each seed with a random start offset (with `--traffic`, in scripted traffic: a lead
vehicle that stops and drives on, a light, an obstacle that leaves) — is run by the compiled engine
(`localmotion.run.batch.iter_episodes`: the compiled loop, metrics and logs included; the
one-off load of the compiled code, timed first on one episode, apart) and, for an evenly
spaced sample of the same episodes, by the scalar loop (`run_task`). Each keeps an episode's
metrics and lets its log go, as `localmotion bench` does; the sweep is then run once more
holding every episode's log (`run_episodes`). Figures are CPU time of this process (steadier
than wall time on a shared machine) per tick, their ratio, the largest metric difference on
the sample, and the projected time of a 1,000 parameter sets x 20 scenarios x 10 seeds
sweep; with `--rounds`, each figure's smallest over the rounds.
"""

from __future__ import annotations

import argparse
import itertools
import math
import time

import harness

from localmotion.config.loading import load_run
from localmotion.run.batch import BATCHED, EpisodeTask, iter_episodes, run_episodes, run_task

SHAPES = ("s_curve", "hairpin", "figure_eight", "lane_change", "sinusoid")
# The parameter grid of each controller: 4 x 5 settings (the pursuit family's lookahead
# schedule; Stanley's gain and softening).
GRIDS = {
    "pursuit": {"lookahead_m": (0.5, 0.8, 1.1, 1.4), "lookahead_gain_s": (0.4, 0.8, 1.2, 1.6, 2.0)},
    "stanley": {"gain": (0.5, 1.0, 2.0, 4.0), "softening_mps": (0.2, 0.5, 1.0, 1.5, 2.0)},
}
TIMING = ("mean_compute_us", "p95_compute_us")
BIG_SWEEP = 1_000 * 20 * 10
TRAFFIC = {
    "ego_front_m": 0.3,
    "leader": {
        "start_s_m": 4.0,
        "speed_profile": [[0, 1.0], [6, 1.0], [8, 0.0], [11, 0.0], [12, 1.5]],
    },
    "lights": [{"s_m": 12.0, "red_s": 6.0, "green_s": 20.0, "amber_s": 2.0, "offset_s": 15.0}],
    "obstacles": [{"s_m": 20.0, "until_s": 18.0}],
}


def sweep(count: int, controller: str = "pure_pursuit", traffic: bool = False) -> list[EpisodeTask]:
    """`count` episodes: parameter grid x shapes x seeds, in that order, cycling (in
    `TRAFFIC` with `traffic`)."""
    axes = GRIDS["stanley" if controller == "stanley" else "pursuit"]
    grid = list(itertools.product(*axes.values(), SHAPES))
    tasks = []
    for k in range(count):
        *settings, shape = grid[k % len(grid)]
        data = {
            "scenario": {
                "type": "kinematic",
                "path": {"type": shape},
                "perturbation": {"lateral_std_m": 0.15, "yaw_std_rad": 0.05},
                **({"traffic": TRAFFIC} if traffic else {}),
            },
            "controller": {"type": controller, **dict(zip(axes, settings, strict=True))},
            "seed": k // len(grid),
        }
        config = load_run(data)
        tasks.append(EpisodeTask(config.scenario, config.controller, config.seed))
    return tasks


def largest_difference(a: dict, b: dict) -> float:
    """The largest absolute difference of two metric dicts (NaN equal to NaN)."""
    worst = 0.0
    for key, value in a.items():
        other = b[key]
        if key in TIMING or not isinstance(value, float):
            if key not in TIMING and value != other:
                return math.inf
            continue
        if math.isnan(value) and math.isnan(other):
            continue
        worst = max(worst, abs(value - other))
    return worst


def measure(args: argparse.Namespace) -> dict[str, float]:
    """One round's figures: CPU µs per tick of each engine, their ratio, the largest metric
    difference on the sample, and the compiled engine holding every log."""
    tasks = sweep(args.episodes, args.controller, args.traffic)
    start = time.process_time()
    run_episodes(tasks[:1])  # loads the compiled loop (numba, its cached code), once a process
    load_s = time.process_time() - start
    step = max(1, len(tasks) // args.scalar_sample)
    sample = list(range(0, len(tasks), step))[: args.scalar_sample]
    start = time.process_time()
    compiled = {k: (result.metrics, engine) for k, result, engine in iter_episodes(tasks)}
    compiled_s = time.process_time() - start
    start = time.process_time()
    scalar = [run_task(tasks[k]).metrics for k in sample]
    scalar_s = time.process_time() - start
    start = time.process_time()
    held = run_episodes(tasks)
    held_s = time.process_time() - start
    ticks = sum(int(metrics["ticks"]) for metrics, _ in compiled.values())
    scalar_ticks = sum(int(metrics["ticks"]) for metrics in scalar)
    worst = max(largest_difference(m, compiled[k][0]) for k, m in zip(sample, scalar, strict=True))
    worst = max(worst, *(largest_difference(held[k][0].metrics, compiled[k][0]) for k in sample))
    compiled_us, scalar_us = compiled_s / ticks * 1e6, scalar_s / scalar_ticks * 1e6
    return {
        "compiled engine [µs/tick]": compiled_us,
        "scalar loop [µs/tick]": scalar_us,
        "speed-up (smallest round) [x]": scalar_us / compiled_us,
        "holding every log [µs/tick]": held_s / ticks * 1e6,
        "largest metric difference": worst,
        "scalar episodes off the compiled engine": float(
            sum(engine != BATCHED for _, engine in compiled.values())
        ),
        "load of the compiled code [s]": load_s,
        f"{BIG_SWEEP:,} episodes on one core [min]": compiled_s / len(tasks) * BIG_SWEEP / 60,
    }


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=1000)
    parser.add_argument("--scalar-sample", type=int, default=40)
    parser.add_argument("--controller", default="pure_pursuit", help="a built-in controller")
    parser.add_argument("--traffic", action="store_true", help="in scripted traffic")
    harness.main(parser, measure)
