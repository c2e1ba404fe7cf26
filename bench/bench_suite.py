"""Benchmark-suite throughput: episodes per second of the default suite's kinematic part
(its SUMO scenarios left out) with 1 and 2 local workers, and the per-episode overhead of the
benchmark machinery against a plain loop.

    /work/venv/bin/python bench/bench_suite.py [--repeats 3] [--seeds N]

The variants run interleaved (so a change in machine load hits all of them) and every figure
is the median over the repeats; each benchmark run writes into a fresh output folder.
"steady" rates count from the first stored record to the last, leaving out the start of the
worker processes (imports, plugin loading), which dominates a suite this small. CPU/wall is the
number of cores the variant kept busy (this process plus its workers): on a shared machine it
shows whether the second worker got a core at all.
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from localmotion.config.loading import load_run
from localmotion.plugins import make_backend, make_controller
from localmotion.run.episode import run_episode
from localmotion.sweep import (
    BenchmarkPlan,
    Executor,
    InlineExecutor,
    ProcessExecutor,
    ResultStore,
    resolve_benchmark,
    run_benchmark,
    run_spec,
)
from localmotion.sweep.spec import DEFAULT_SCENARIOS, default_suite


@dataclass(frozen=True)
class Measurement:
    """One timed run of a variant."""

    wall_s: float
    steady_s: float  # first stored record to last; NaN where nothing is stored
    cpu_s: float  # CPU time of this process and of its finished children


def _cpu_s() -> float:
    t = os.times()
    return t.user + t.system + t.children_user + t.children_system


def plain_loop(plan: BenchmarkPlan) -> Measurement:
    """The plan's episodes through `run_episode` directly (configs built before timing)."""
    configs = [
        load_run({"scenario": s.scenario, "controller": s.controller, "seed": s.seed})
        for s in plan.episodes
    ]
    cpu, start = _cpu_s(), time.perf_counter()
    for config in configs:
        run_episode(
            make_backend(config.scenario.type),
            config.scenario,
            make_controller(config.controller),
            config.seed,
        )
    return Measurement(time.perf_counter() - start, math.nan, _cpu_s() - cpu)


def through_benchmark(plan: BenchmarkPlan, executor: Executor) -> Measurement:
    """The plan through `run_benchmark` (records, fsync'ed JSON lines) with `executor`."""
    stored: list[float] = []
    with tempfile.TemporaryDirectory() as folder:
        cpu, start = _cpu_s(), time.perf_counter()
        try:
            run = run_benchmark(
                plan,
                Path(folder) / "out",
                executor,
                on_record=lambda _: stored.append(time.perf_counter()),
            )
        finally:
            executor.close()
        wall = time.perf_counter() - start
    assert run.ran == len(plan.episodes) and run.failed == 0
    return Measurement(wall, stored[-1] - stored[0], _cpu_s() - cpu)


def append_cost_s(plan: BenchmarkPlan) -> float:
    """Seconds per `ResultStore.append` (JSON line, flush, fsync) of this plan's records."""
    records = [run_spec(spec) for spec in plan.episodes]
    with tempfile.TemporaryDirectory() as folder:
        store = ResultStore(Path(folder))
        start = time.perf_counter()
        for record in records:
            store.append(record)
        elapsed = time.perf_counter() - start
        store.close()
    return elapsed / len(records)


def suite_plan(seeds: int) -> BenchmarkPlan:
    """The default suite on its default scenarios, with `seeds` seeds if not 0."""
    data = {**default_suite(), "scenarios": list(DEFAULT_SCENARIOS)}
    if seeds:
        data["seeds"] = list(range(seeds))
    return resolve_benchmark(data, Path(), "x")


def main() -> None:
    """Measure and print the figures."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument(
        "--seeds", type=int, default=0, help="run the default suite with this many seeds instead"
    )
    args = parser.parse_args()
    plan = suite_plan(args.seeds)
    variants: dict[str, Callable[[], Measurement]] = {
        "plain loop (run_episode)": lambda: plain_loop(plan),
        "inline executor": lambda: through_benchmark(plan, InlineExecutor()),
        "process pool, 1 worker": lambda: through_benchmark(plan, ProcessExecutor(1)),
        "process pool, 2 workers": lambda: through_benchmark(plan, ProcessExecutor(2)),
    }
    plain_loop(plan)  # warm caches (paths, imports) so every variant starts equal
    load_before = os.getloadavg()[0]
    runs: dict[str, list[Measurement]] = {name: [] for name in variants}
    for _ in range(args.repeats):  # interleaved: a change in machine load hits every variant
        for name, measure in variants.items():
            runs[name].append(measure())
    append_s = statistics.median(append_cost_s(plan) for _ in range(args.repeats))
    print(
        f"{'default suite' + (', more seeds' if args.seeds else '')}: "
        f"{len(plan.episodes)} episodes ({len(plan.controllers)} controllers x "
        f"{len(plan.scenarios)} scenarios x {len(plan.seeds)} seeds), "
        f"median of {args.repeats} interleaved runs on {os.cpu_count()} CPUs"
    )
    print(f"load average (1 min) before/after: {load_before:.2f} / {os.getloadavg()[0]:.2f}")
    print_figures(len(plan.episodes), runs, append_s)


def print_figures(n: int, runs: dict[str, list[Measurement]], append_s: float) -> None:
    """The table of the `n`-episode variants' medians, the scaling and the overheads."""
    wall = {name: statistics.median(m.wall_s for m in ms) for name, ms in runs.items()}
    steady = {name: statistics.median(m.steady_s for m in ms) for name, ms in runs.items()}
    cores = {name: statistics.median(m.cpu_s / m.wall_s for m in ms) for name, ms in runs.items()}
    plain, inline = wall["plain loop (run_episode)"], wall["inline executor"]
    pool1, pool2 = wall["process pool, 1 worker"], wall["process pool, 2 workers"]
    print(f"{'variant':<28}{'wall [s]':>10}{'episodes/s':>12}{'steady ep/s':>13}{'CPU/wall':>10}")
    for name, seconds in wall.items():
        rate = (n - 1) / steady[name] if math.isfinite(steady[name]) else n / seconds
        print(f"{name:<28}{seconds:>10.3f}{n / seconds:>12.1f}{rate:>13.1f}{cores[name]:>10.2f}")
    print(
        f"scaling, 2 workers vs 1 worker: {pool1 / pool2:.2f}x end to end, "
        f"{steady['process pool, 1 worker'] / steady['process pool, 2 workers']:.2f}x steady "
        "(first to last record)"
    )
    print(
        "machinery overhead per episode, inline executor vs plain loop: "
        f"{(inline - plain) / n * 1e3:+.2f} ms ({(inline / plain - 1) * 100:+.1f} %)"
    )
    print(f"of which storing one record (JSON line + flush + fsync): {append_s * 1e3:.2f} ms")
    print(
        "overhead per episode, 1-worker pool vs plain loop (incl. worker start): "
        f"{(pool1 - plain) / n * 1e3:+.2f} ms"
    )


if __name__ == "__main__":
    main()
