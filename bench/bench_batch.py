"""The batched kinematic engine against the scalar episode loop, side by side in one process.

    python bench/bench_batch.py [--episodes 1000] [--scalar-sample 40] [--controller NAME]
                                [--rounds 1]

A sweep of `episodes` kinematic episodes — pure_pursuit (or another built-in controller) with a
grid of 20 settings (the lookahead schedule; Stanley's gain and softening) on five built-in
shapes, each seed with a random start offset — is run once by the batched engine
(`localmotion.run.batch.iter_episodes`: the compiled loop, metrics and logs
included; the one-off load of the compiled code, timed first on one episode, apart) and, for an
evenly spaced sample of the same episodes, by the scalar loop (`run_episode`). Each keeps an
episode's metrics and lets its log go, as `localmotion bench` does (it keeps a decimated
trace); the batched sweep is then run once more holding every episode's log
(`run_episodes`). Figures are CPU time of this process (steadier than wall time on a shared
machine; with `rounds`, each side is run that many times, alternating, and timed at its
fastest): ticks per second of each, their ratio, the largest metric difference on the sample,
and the projected time of a 1,000 parameter sets x 20 scenarios x 10 seeds sweep. With
`rounds`, also each round's own ratio (its two sides measured back to back): their median and
range.
"""

from __future__ import annotations

import argparse
import itertools
import math
import os
import statistics
import time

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


def sweep(count: int, controller: str = "pure_pursuit") -> list[EpisodeTask]:
    """`count` episodes: parameter grid x shapes x seeds, in that order, cycling."""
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


def time_both(
    tasks: list[EpisodeTask], sample: list[int], rounds: int
) -> tuple[dict[int, tuple[dict, str]], list[float], list[dict], list[float]]:
    """(batched metrics and engine by task, CPU s of each round; the sample's scalar metrics,
    CPU s of each round): each side run `rounds` times, alternating."""
    batched_s: list[float] = []
    scalar_s: list[float] = []
    for _ in range(rounds):
        start = time.process_time()
        batched = {k: (result.metrics, engine) for k, result, engine in iter_episodes(tasks)}
        batched_s.append(time.process_time() - start)
        start = time.process_time()
        scalar = [run_task(tasks[k]).metrics for k in sample]
        scalar_s.append(time.process_time() - start)
    return batched, batched_s, scalar, scalar_s


def paired_ratios(
    batched_s: list[float], scalar_s: list[float], ticks: int, scalar_ticks: int
) -> list[float]:
    """Each round's batched ÷ scalar ticks per second: the two sides measured a second apart,
    so a slow minute of the machine slows both."""
    return sorted(
        (ticks / b) / (scalar_ticks / s) for b, s in zip(batched_s, scalar_s, strict=True)
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=1000)
    parser.add_argument("--scalar-sample", type=int, default=40)
    parser.add_argument("--controller", default="pure_pursuit", help="a built-in controller")
    parser.add_argument("--rounds", type=int, default=1, help="runs of each side, alternating")
    args = parser.parse_args()
    print(f"load average before: {os.getloadavg()[0]:.2f}")
    tasks = sweep(args.episodes, args.controller)
    start = time.process_time()
    run_episodes(tasks[:1])  # loads the compiled loop (numba, its cached code), once a process
    load_s = time.process_time() - start
    step = max(1, len(tasks) // args.scalar_sample)
    sample = list(range(0, len(tasks), step))[: args.scalar_sample]
    batched, batched_rounds, scalar, scalar_rounds = time_both(tasks, sample, args.rounds)
    batched_s, scalar_s = min(batched_rounds), min(scalar_rounds)
    ticks = sum(int(metrics["ticks"]) for metrics, _ in batched.values())
    engines = {engine for _, engine in batched.values()}
    start = time.process_time()
    held = run_episodes(tasks)
    held_s = time.process_time() - start
    scalar_ticks = sum(int(metrics["ticks"]) for metrics in scalar)
    pairs = zip(sample, scalar, strict=True)
    worst = max(largest_difference(metrics, batched[k][0]) for k, metrics in pairs)
    worst = max(worst, *(largest_difference(held[k][0].metrics, batched[k][0]) for k in sample))
    batched_rate, scalar_rate = ticks / batched_s, scalar_ticks / scalar_s
    per_episode_s = batched_s / len(tasks)
    print(f"load average after: {os.getloadavg()[0]:.2f}")
    print(
        f"batched engine: {len(tasks)} episodes, {ticks} ticks in {batched_s:.2f} s CPU "
        f"-> {batched_rate:,.0f} ticks/s (engines: {', '.join(sorted(engines))})"
    )
    print(
        f"scalar loop:    {len(sample)} of them, {scalar_ticks} ticks in {scalar_s:.2f} s CPU "
        f"-> {scalar_rate:,.0f} ticks/s"
    )
    print(
        f"ratio: {batched_rate / scalar_rate:.1f}x; largest metric difference on the sample: "
        f"{worst:.2e}; all batched: {engines == {BATCHED}}"
    )
    paired = paired_ratios(batched_rounds, scalar_rounds, ticks, scalar_ticks)
    print(
        f"ratio round by round: median {statistics.median(paired):.1f}x, "
        f"{paired[0]:.1f}x to {paired[-1]:.1f}x over {len(paired)} rounds"
    )
    print(
        f"holding every log: {held_s:.2f} s CPU -> {ticks / held_s:,.0f} ticks/s, "
        f"ratio {ticks / held_s / scalar_rate:.1f}x"
    )
    with_load = ticks / (batched_s + load_s) / scalar_rate
    print(f"one-off load of the compiled code: {load_s:.2f} s CPU; ratio with it: {with_load:.1f}x")
    print(
        f"1,000 x 20 x 10 = {BIG_SWEEP:,} episodes projected: "
        f"{BIG_SWEEP * per_episode_s / 60:.1f} min batched (one core), "
        f"{BIG_SWEEP * (scalar_s / len(sample)) / 3600:.1f} h with the scalar loop"
    )


if __name__ == "__main__":
    main()
