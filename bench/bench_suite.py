"""Benchmark-suite throughput: episodes per second of the default suite's kinematic part
(its SUMO scenarios left out) with 1 and 2 local workers, and the per-episode overhead of the
benchmark machinery against a plain loop.

    python bench/bench_suite.py [--seeds N] [--rounds 3] [--json FILE] [--against REV]

A round runs every variant once, in turn (so a change in machine load hits all of them); with
`--rounds` each figure is the best over the rounds (`harness.py`). Each benchmark run writes
into a fresh output folder.
"steady" rates count from the first stored record to the last, leaving out the start of the
worker processes (imports, plugin loading), which dominates a suite this small. CPU/wall is the
number of cores the variant kept busy (this process plus its workers): on a shared machine it
shows whether the second worker got a core at all.
"""

from __future__ import annotations

import argparse
import math
import os
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import harness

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
    """Seconds per `ResultStore.append` (JSON line, flush; fsync'ed at intervals) of this
    plan's records (without traces, which a benchmark stores apart)."""
    records = [run_spec(spec, 0) for spec in plan.episodes]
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


def figures(args: argparse.Namespace) -> harness.Figures:
    """One round: every variant once (in turn, so a change in machine load hits them all),
    and the figures: wall time, episodes per second (steady: first stored record to last),
    cores kept busy (CPU / wall), the scaling and the per-episode overheads."""
    plan = suite_plan(args.seeds)
    variants: dict[str, Callable[[], Measurement]] = {
        "plain loop (run_episode)": lambda: plain_loop(plan),
        "inline executor": lambda: through_benchmark(plan, InlineExecutor()),
        "process pool, 1 worker": lambda: through_benchmark(plan, ProcessExecutor(1)),
        "process pool, 2 workers": lambda: through_benchmark(plan, ProcessExecutor(2)),
    }
    plain_loop(plan)  # warm caches (paths, imports) so every variant starts equal
    runs = {name: measure() for name, measure in variants.items()}
    n = len(plan.episodes)
    found: harness.Figures = {"episodes": n}
    for name, m in runs.items():
        steady = (n - 1) / m.steady_s if math.isfinite(m.steady_s) else n / m.wall_s
        found[f"{name}: wall [s]"] = m.wall_s
        found[f"{name}: episodes/s"] = n / m.wall_s
        found[f"{name}: steady episodes/s"] = steady
        found[f"{name}: CPU/wall"] = m.cpu_s / m.wall_s
    plain, inline = runs["plain loop (run_episode)"], runs["inline executor"]
    pool1, pool2 = runs["process pool, 1 worker"], runs["process pool, 2 workers"]
    found["scaling, 2 workers vs 1, end to end [x]"] = pool1.wall_s / pool2.wall_s
    found["scaling, 2 workers vs 1, steady [x]"] = pool1.steady_s / pool2.steady_s
    found["inline executor vs plain loop, per episode [ms]"] = (
        (inline.wall_s - plain.wall_s) / n * 1e3
    )
    found["storing one record [ms]"] = append_cost_s(plan) * 1e3
    found["1-worker pool vs plain loop, per episode [ms]"] = (pool1.wall_s - plain.wall_s) / n * 1e3
    return found


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--seeds", type=int, default=0, help="run the default suite with this many seeds instead"
    )
    harness.main(parser, figures)
