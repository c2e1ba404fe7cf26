"""Benchmark runner at size: memory and time of large sweeps, per-episode overhead of each
executor, and scaling from 1 to 2 workers with the report and plots included.

    python bench/bench_sweep.py memory --episodes 2000 20000
    python bench/bench_sweep.py overhead --episodes 2000
    python bench/bench_sweep.py scaling --episodes 1000 --repeats 3 --engine scalar
    python bench/bench_sweep.py scaling --episodes 1000 --sweep default --engine scalar

`memory` runs `localmotion bench` (2 workers, records streamed, decimated traces, report and
plots) in a subprocess and samples the resident memory of it and of its workers every 50 ms.
`overhead` times the same short episodes through a plain loop of `run_episode` (specs built
beforehand) and through `run_benchmark` with the inline executor, a 1-worker process pool and a
1-worker Dask local cluster; the difference per episode is the machinery's cost (store, trace,
transport). `scaling` times `localmotion bench` end to end with 1 and 2 workers, interleaved,
and the CPU time of its main process and of its workers; beside each run it times the same
pure-Python work in 1 and in 2 processes, the most this machine gives (on a VM whose two
cores slow each other down that is well below 2x).
The episodes are tiny on purpose (a 3 m arc, time limit 2 s, about 100 ticks) so that what is
measured is the machinery, not the controllers.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import psutil
import yaml
from bench_suite import plain_loop, through_benchmark

from localmotion.sweep import (
    DaskExecutor,
    Executor,
    InlineExecutor,
    ProcessExecutor,
    load_benchmark,
)
from localmotion.sweep.spec import DEFAULT_SCENARIOS, default_suite

CONTROLLERS = ["pure_pursuit", "stanley", "adaptive_pure_pursuit", "regulated_pure_pursuit"]


def tiny_benchmark(folder: Path, episodes: int) -> Path:
    """`episodes` tiny episodes: 4 controllers x 5 arcs x episodes/20 seeds."""
    scenarios = [
        {
            "type": "kinematic",
            "name": f"arc_{k}",
            "time_limit_s": 2.0,
            "path": {"type": "circle", "radius_m": 3.0 + 0.5 * k},
        }
        for k in range(5)
    ]
    data = {
        "name": f"tiny{episodes}",
        "controllers": CONTROLLERS,
        "scenarios": scenarios,
        "seeds": list(range(episodes // 20)),
        "perturbation": {"lateral_std_m": 0.05},
    }
    file = folder / f"tiny{episodes}.yaml"
    file.write_text(yaml.safe_dump(data, sort_keys=False))
    return file


def default_kinematic_benchmark(folder: Path, episodes: int) -> Path:
    """`episodes` episodes of the default suite's kinematic part: the built-in controllers on
    its four shapes, with its start perturbation, as many seeds as that takes."""
    suite = default_suite()
    data = {
        **suite,
        "name": f"default{episodes}",
        "scenarios": list(DEFAULT_SCENARIOS),
        "seeds": list(range(episodes // (len(suite["controllers"]) * len(DEFAULT_SCENARIOS)))),
    }
    file = folder / f"default{episodes}.yaml"
    file.write_text(yaml.safe_dump(data, sort_keys=False))
    return file


SWEEPS = {"tiny": tiny_benchmark, "default": default_kinematic_benchmark}


def _command(bench: Path, out: Path, workers: int, engine: str) -> list[str]:
    return [
        sys.executable,
        "-m",
        "localmotion",
        "bench",
        str(bench),
        "-o",
        str(out),
        "-w",
        str(workers),
        "--engine",
        engine,
    ]


@dataclass(frozen=True)
class Sampled:
    """What `run_sampled` saw of a command and its workers (sampled every 50 ms)."""

    wall_s: float
    main_mb: float  # peak RSS of the main process
    worker_mb: float  # peak RSS of the largest worker
    main_cpu_s: float  # CPU time (user + system) of the main process
    workers_cpu_s: float  # CPU time of all its descendants together


def run_sampled(command: list[str]) -> Sampled:
    """Run `command`, sampling the memory and CPU time of it and of its descendants."""
    start = time.perf_counter()
    proc = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    main = psutil.Process(proc.pid)
    peak_main = peak_worker = 0
    cpu_s: dict[int, float] = {}  # last CPU time seen of each process
    while proc.poll() is None:
        try:
            peak_main = max(peak_main, main.memory_info().rss)
            cpu_s[main.pid] = sum(main.cpu_times()[:2])
            for child in main.children(recursive=True):
                peak_worker = max(peak_worker, child.memory_info().rss)
                cpu_s[child.pid] = sum(child.cpu_times()[:2])
        except psutil.Error:
            pass
        time.sleep(0.05)
    wall = time.perf_counter() - start
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(command)} exited {proc.returncode}")
    main_cpu = cpu_s.pop(proc.pid, 0.0)
    return Sampled(wall, peak_main / 1e6, peak_worker / 1e6, main_cpu, sum(cpu_s.values()))


def memory(sizes: list[int], engine: str) -> None:
    """Peak memory and wall time of `localmotion bench` at each size."""
    print(
        f"{'episodes':>9} {'wall [s]':>9} {'ms/episode':>11} {'main peak RSS [MB]':>19} "
        f"{'worker peak RSS [MB]':>21} {'results.jsonl [MB]':>19} {'traces [MB]':>12}"
    )
    with tempfile.TemporaryDirectory() as folder:
        for size in sizes:
            bench = tiny_benchmark(Path(folder), size)
            out = Path(folder) / f"out{size}"
            seen = run_sampled(_command(bench, out, 2, engine))
            results = (out / "results.jsonl").stat().st_size / 1e6
            traces = sum(p.stat().st_size for p in (out / "traces").glob("*.parquet")) / 1e6
            print(
                f"{size:>9} {seen.wall_s:>9.1f} {seen.wall_s / size * 1e3:>11.2f} "
                f"{seen.main_mb:>19.0f} {seen.worker_mb:>21.0f} {results:>19.1f} {traces:>12.1f}"
            )
    print(f"load average {os.getloadavg()[0]:.1f}")


def plain(bench: Path) -> float:
    """Seconds for the plan's episodes through `run_episode` (configs built beforehand)."""
    return plain_loop(load_benchmark(bench)).wall_s


def through(bench: Path, executor: Executor) -> float:
    """Seconds for `run_benchmark` with `executor` (records and decimated traces stored),
    from the first record to the last, so the workers' start is left out."""
    plan = load_benchmark(bench)
    steady_s = through_benchmark(plan, executor).steady_s
    return steady_s * len(plan.episodes) / (len(plan.episodes) - 1)


def overhead(size: int, repeats: int) -> None:
    """Per-episode cost of each executor over a plain loop, 1 worker each."""
    with tempfile.TemporaryDirectory() as folder:
        bench = tiny_benchmark(Path(folder), size)
        variants = {
            "plain loop": lambda: plain(bench),
            "inline": lambda: through(bench, InlineExecutor()),
            "process pool, 1 worker": lambda: through(bench, ProcessExecutor(1)),
            "dask local cluster, 1 worker": lambda: through(bench, DaskExecutor(None, 1)),
        }
        plain(bench)  # warm caches
        times: dict[str, list[float]] = {name: [] for name in variants}
        for _ in range(repeats):
            for name, measure in variants.items():
                times[name].append(measure())
    base = statistics.median(times["plain loop"])
    print(f"{size} episodes, median of {repeats}; load average {os.getloadavg()[0]:.1f}")
    pool = times["process pool, 1 worker"]
    print(
        f"{'variant':<30}{'s':>8}{'ms/episode':>12}{'overhead ms/episode':>21}"
        f"{'ms/episode - pool, paired':>27}"
    )
    for name, values in times.items():
        t = statistics.median(values)
        paired = statistics.median(v - p for v, p in zip(values, pool, strict=True)) / size * 1e3
        print(
            f"{name:<30}{t:>8.2f}{t / size * 1e3:>12.2f}{(t - base) / size * 1e3:>21.2f}"
            f"{paired:>27.2f}"
        )


SPIN_LOOPS = 120_000_000  # iterations of the ceiling's pure-Python work in all [5-10 s]


def _spin(loops: int) -> int:
    total = 0
    for i in range(loops):
        total += i * i
    return total


def ceiling(workers: int) -> float:
    """Seconds for SPIN_LOOPS of pure-Python work split across `workers` spawned processes
    (started beforehand): what this machine gives for work that needs no coordination."""
    import multiprocessing

    with multiprocessing.get_context("spawn").Pool(workers) as pool:
        pool.map(_spin, [1] * workers)
        start = time.perf_counter()
        pool.map(_spin, [SPIN_LOOPS // workers] * workers)
        return time.perf_counter() - start


def scaling(size: int, repeats: int, engine: str, sweep: str) -> None:
    """`localmotion bench` end to end (report and plots included) with 1 and 2 workers, and
    the CPU time of its main process (serial: start, plan, storing, report) and workers;
    beside each run, the machine's own ceiling (`ceiling`) for the same number of processes."""
    seen: dict[int, list[Sampled]] = {1: [], 2: []}
    spun: dict[int, list[float]] = {1: [], 2: []}
    with tempfile.TemporaryDirectory() as folder:
        bench = SWEEPS[sweep](Path(folder), size)
        for k in range(repeats):
            for workers in (1, 2):
                out = Path(folder) / f"out{workers}-{k}"
                seen[workers].append(run_sampled(_command(bench, out, workers, engine)))
                spun[workers].append(ceiling(workers))
    print(
        f"{size} episodes of the {sweep} sweep (--engine {engine}), report and plots included, "
        f"median of {repeats} interleaved runs; load average {os.getloadavg()[0]:.1f}"
    )
    walls = {}
    for workers, runs in seen.items():
        walls[workers] = statistics.median(r.wall_s for r in runs)
        main_cpu = statistics.median(r.main_cpu_s for r in runs)
        workers_cpu = statistics.median(r.workers_cpu_s for r in runs)
        cpu_per_wall = statistics.median((r.main_cpu_s + r.workers_cpu_s) / r.wall_s for r in runs)
        print(
            f"  {workers} worker(s): {walls[workers]:.2f} s (CPU/wall {cpu_per_wall:.2f}; "
            f"CPU main {main_cpu:.2f} s, workers {workers_cpu:.2f} s); "
            f"ceiling work {statistics.median(spun[workers]):.2f} s"
        )
    machine = statistics.median(spun[1]) / statistics.median(spun[2])
    print(f"  scaling 1 -> 2 workers: {walls[1] / walls[2]:.2f}x")
    print(f"  the machine's ceiling (pure-Python work, no coordination): {machine:.2f}x")
    print(f"  scaling as a share of the ceiling: {walls[1] / walls[2] / machine:.0%}")


def main() -> None:
    """Parse the command line and run one measurement."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("what", choices=["memory", "overhead", "scaling"])
    parser.add_argument("--episodes", type=int, nargs="+", default=[2000])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument(
        "--engine",
        choices=["auto", "scalar"],
        default="auto",
        help="`localmotion bench --engine` (memory, scaling): auto steps the kinematic "
        "episodes in lockstep, one share per worker; scalar runs them one by one",
    )
    parser.add_argument(
        "--sweep",
        choices=sorted(SWEEPS),
        default="tiny",
        help="scaling: tiny episodes (the machinery) or the default suite's kinematic part",
    )
    args = parser.parse_args()
    if args.what == "memory":
        memory(args.episodes, args.engine)
    elif args.what == "overhead":
        overhead(args.episodes[0], args.repeats)
    else:
        scaling(args.episodes[0], args.repeats, args.engine, args.sweep)


if __name__ == "__main__":
    main()
