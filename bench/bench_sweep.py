"""Benchmark runner at size: memory and time of large sweeps, per-episode overhead of each
executor, and scaling from 1 to 2 workers with the report and plots included.

    python bench/bench_sweep.py memory --episodes 2000 20000
    python bench/bench_sweep.py overhead --episodes 2000 --rounds 3
    python bench/bench_sweep.py scaling --episodes 1000 --rounds 3 --engine scalar
    python bench/bench_sweep.py scaling --episodes 1000 --sweep default --engine scalar

Every mode takes `--json FILE`, `--against REV` and `--rounds N` (`harness.py`): a round
runs each variant once, and each figure is the best over the rounds.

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
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import harness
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


def memory(args: argparse.Namespace) -> harness.Figures:
    """Peak memory and wall time of `localmotion bench` at each size."""
    found: harness.Figures = {}
    with tempfile.TemporaryDirectory() as folder:
        for size in args.episodes:
            bench = tiny_benchmark(Path(folder), size)
            out = Path(folder) / f"out{size}"
            seen = run_sampled(_command(bench, out, 2, args.engine))
            traces = sum(p.stat().st_size for p in (out / "traces").glob("*.parquet"))
            found[f"{size} episodes: wall [s]"] = seen.wall_s
            found[f"{size} episodes: ms/episode"] = seen.wall_s / size * 1e3
            found[f"{size} episodes: main peak RSS [MB]"] = seen.main_mb
            found[f"{size} episodes: worker peak RSS [MB]"] = seen.worker_mb
            found[f"{size} episodes: results.jsonl [MB]"] = (
                out / "results.jsonl"
            ).stat().st_size / 1e6
            found[f"{size} episodes: traces [MB]"] = traces / 1e6
    return found


def plain(bench: Path) -> float:
    """Seconds for the plan's episodes through `run_episode` (configs built beforehand)."""
    return plain_loop(load_benchmark(bench)).wall_s


def through(bench: Path, executor: Executor) -> float:
    """Seconds for `run_benchmark` with `executor` (records and decimated traces stored),
    from the first record to the last, so the workers' start is left out."""
    plan = load_benchmark(bench)
    steady_s = through_benchmark(plan, executor).steady_s
    return steady_s * len(plan.episodes) / (len(plan.episodes) - 1)


def overhead(args: argparse.Namespace) -> harness.Figures:
    """Per-episode cost of each executor over a plain loop, 1 worker each."""
    size = args.episodes[0]
    with tempfile.TemporaryDirectory() as folder:
        bench = tiny_benchmark(Path(folder), size)
        variants = {
            "plain loop": lambda: plain(bench),
            "inline": lambda: through(bench, InlineExecutor()),
            "process pool, 1 worker": lambda: through(bench, ProcessExecutor(1)),
            "dask local cluster, 1 worker": lambda: through(bench, DaskExecutor(None, 1)),
        }
        plain(bench)  # warm caches
        times = {name: measure() for name, measure in variants.items()}
    found: harness.Figures = {}
    for name, t in times.items():
        found[f"{name}: ms/episode"] = t / size * 1e3
        found[f"{name}: overhead [ms/episode]"] = (t - times["plain loop"]) / size * 1e3
    return found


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


def scaling(args: argparse.Namespace) -> harness.Figures:
    """`localmotion bench` end to end (report and plots included) with 1 and 2 workers, and
    the CPU time of its main process (serial: start, plan, storing, report) and workers;
    beside each run, the machine's own ceiling (`ceiling`) for the same number of processes."""
    found: harness.Figures = {}
    walls, spun = {}, {}
    with tempfile.TemporaryDirectory() as folder:
        bench = SWEEPS[args.sweep](Path(folder), args.episodes[0])
        for workers in (1, 2):
            run = run_sampled(_command(bench, Path(folder) / f"out{workers}", workers, args.engine))
            walls[workers], spun[workers] = run.wall_s, ceiling(workers)
            found[f"{workers} worker(s): wall [s]"] = run.wall_s
            found[f"{workers} worker(s): CPU/wall"] = (
                run.main_cpu_s + run.workers_cpu_s
            ) / run.wall_s
            found[f"{workers} worker(s): CPU of the main process [s]"] = run.main_cpu_s
            found[f"{workers} worker(s): CPU of the workers [s]"] = run.workers_cpu_s
            found[f"{workers} worker(s): ceiling work [s]"] = spun[workers]
    machine = spun[1] / spun[2]
    found["scaling 1 -> 2 workers [x]"] = walls[1] / walls[2]
    found["the machine's ceiling (pure-Python work, no coordination) [x]"] = machine
    found["scaling as a share of the ceiling"] = walls[1] / walls[2] / machine
    return found


MODES = {"memory": memory, "overhead": overhead, "scaling": scaling}


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("what", choices=sorted(MODES))
    parser.add_argument("--episodes", type=int, nargs="+", default=[2000])
    parser.add_argument(
        "--engine",
        choices=["auto", "scalar"],
        default="auto",
        help="`localmotion bench --engine` (memory, scaling): auto runs the kinematic "
        "episodes on the compiled engine, one share per worker; scalar runs them one by one",
    )
    parser.add_argument(
        "--sweep",
        choices=sorted(SWEEPS),
        default="tiny",
        help="scaling: tiny episodes (the machinery) or the default suite's kinematic part",
    )
    harness.main(parser, lambda args: MODES[args.what](args))
