"""From how many episodes of a controller each engine pays: the scalar loop, the arrays,
the compiled loop.

    python bench/bench_compiled_from.py [--episodes 1 4 16 32 64 256] [--controller NAME]

Each cell is one fresh interpreter running the first N episodes of `bench_batch.py`'s sweep
one by one on the scalar loop, or with `run_episodes` on the batched engine forced onto the
arrays or onto the compiled loop (`COMPILED_FROM`), timed from just before: CPU seconds, the
compiled loop's one-off load (importing numba, reading its cached code) included. Run it once
beforehand so numba's cache holds the compiled loop; a cold cache adds its first compile to
the first compiled cell.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent


def cell(count: int, engine: str, controller: str) -> None:
    """Run one cell in this process and print its CPU seconds."""
    sys.path.insert(0, str(HERE))
    from bench_batch import sweep

    from localmotion.run import batch

    tasks = sweep(count, controller)
    batch.COMPILED_FROM = 0 if engine == "compiled" else 10**9
    start = time.process_time()
    if engine == "scalar":
        for task in tasks:
            batch.run_task(task)
    else:
        batch.run_episodes(tasks)
    print(f"{time.process_time() - start:.2f}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, nargs="+", default=[1, 4, 16, 32, 64, 256])
    parser.add_argument("--controller", default="pure_pursuit")
    parser.add_argument("--cell", nargs=2, help=argparse.SUPPRESS)  # count engine: one cell
    args = parser.parse_args()
    if args.cell:
        cell(int(args.cell[0]), args.cell[1], args.controller)
        return
    print(f"{args.controller}: CPU s of a fresh process, the load included")
    print("| episodes | scalar | arrays | compiled |\n|---:|---:|---:|---:|")
    for count in args.episodes:
        command = [sys.executable, __file__, "--controller", args.controller, "--cell", str(count)]
        times = [
            subprocess.run(
                [*command, engine],
                check=True,
                capture_output=True,
                text=True,
            ).stdout.strip()
            for engine in ("scalar", "arrays", "compiled")
        ]
        print(f"| {count} | {' | '.join(times)} |")


if __name__ == "__main__":
    main()
