"""Cost of the per-episode wall-clock limit: tiny episodes run with and without it.

    python bench/bench_limits.py --episodes 400 --repeats 5

Each repeat runs the same tiny episodes (the `bench_sweep.py` arcs, about 100 ticks each)
through `run_here` with no limit and with the default one (an interval timer armed and
disarmed around each episode), interleaved; it prints the best time per episode of each and
their ratio.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from bench_sweep import tiny_benchmark

from localmotion.run.limits import EPISODE_LIMIT_S
from localmotion.sweep import load_benchmark
from localmotion.sweep.episodes import run_here


def per_episode_us(specs: list, limit_s: float | None) -> float:
    """Wall time per episode of `specs` run one after another [µs]."""
    start = time.perf_counter()
    for spec in specs:
        run_here(spec, 0, limit_s)
    return (time.perf_counter() - start) / len(specs) * 1e6


def main() -> None:
    """Print the best per-episode time without and with the limit, and their ratio."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=400)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as folder:
        specs = list(load_benchmark(tiny_benchmark(Path(folder), args.episodes)).episodes)
    per_episode_us(specs[:20], None)  # warm up
    free, limited = [], []
    for _ in range(args.repeats):
        free.append(per_episode_us(specs, None))
        limited.append(per_episode_us(specs, EPISODE_LIMIT_S))
    print(f"{len(specs)} episodes, best of {args.repeats}")
    print(f"  no limit:      {min(free):8.1f} µs/episode")
    print(f"  limit {EPISODE_LIMIT_S:g} s: {min(limited):8.1f} µs/episode")
    print(f"  ratio: {min(limited) / min(free):.3f}")


if __name__ == "__main__":
    main()
