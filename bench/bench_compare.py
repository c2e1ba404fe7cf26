"""`localmotion compare` at scale: time and peak memory against reading the records alone.

    python bench/bench_compare.py --episodes 20000 200000

Two folders of synthetic records (100 controllers x 2 scenarios x seeds, every seed in both,
every outcome different) are written for each size; each comparison runs in a fresh process,
which reports its wall time and peak RSS. The baseline, in its own fresh process, only reads
both folders' records (`iter_records`): the floor any comparison pays. Figures: seconds, MiB,
and the ratios compare / read.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from localmotion.sweep.summary import MAIN_METRICS

# The child's own peak RSS [KiB]: VmHWM (ru_maxrss would carry over the forking parent's).
PEAK = """
def peak_kib():
    return next(line for line in open("/proc/self/status") if line.startswith("VmHWM")).split()[1]
"""
READ = (
    PEAK
    + """
import sys, time
from pathlib import Path
from localmotion.sweep.store import iter_records
start = time.perf_counter()
count = sum(1 for f in sys.argv[1:] for _ in iter_records(Path(f) / "results.jsonl"))
print(time.perf_counter() - start, peak_kib(), count)
"""
)
COMPARE = (
    PEAK
    + """
import sys, time
from pathlib import Path
from localmotion.sweep import compare_folders
start = time.perf_counter()
c = compare_folders(Path(sys.argv[1]), Path(sys.argv[2]))
print(time.perf_counter() - start, peak_kib(), c.tests)
"""
)


def write_folder(folder: Path, episodes: int, seed: int) -> None:
    """`episodes` records whose metrics are 1 + noise (this folder's generator)."""
    folder.mkdir()
    noise = np.random.default_rng(seed).normal(size=episodes)
    seeds = episodes // 200
    with (folder / "results.jsonl").open("w") as handle:
        for index in range(episodes):
            scenario, rest = divmod(index, 100 * seeds)
            controller, episode_seed = divmod(rest, seeds)
            record = {
                "key": f"k{index}",
                "scenario_label": f"scenario{scenario}",
                "controller_label": f"controller{controller}",
                "seed": episode_seed,
                "status": "goal",
                "metrics": {m: 1.0 + 0.1 * float(noise[index]) for m in MAIN_METRICS},
            }
            handle.write(json.dumps(record) + "\n")


def measure(script: str, *folders: Path) -> tuple[float, float]:
    """(seconds, peak RSS in MiB) of `script` in a fresh interpreter."""
    done = subprocess.run(
        [sys.executable, "-c", script, *map(str, folders)],
        capture_output=True,
        text=True,
        check=True,
    )
    seconds, peak_kib, _ = done.stdout.split()
    return float(seconds), int(peak_kib) / 1024


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, nargs="+", default=[20_000, 200_000])
    args = parser.parse_args()
    print("| episodes a side | read [s] | compare [s] | ratio | read [MiB] | compare [MiB] |")
    print("|---:|---:|---:|---:|---:|---:|")
    for episodes in args.episodes:
        with tempfile.TemporaryDirectory() as root:
            a, b = Path(root) / "a", Path(root) / "b"
            write_folder(a, episodes, 0)
            write_folder(b, episodes, 1)
            read_s, read_mib = measure(READ, a, b)
            compare_s, compare_mib = measure(COMPARE, a, b)
        print(
            f"| {episodes:,} | {read_s:.2f} | {compare_s:.2f} | {compare_s / read_s:.1f}x "
            f"| {read_mib:.0f} | {compare_mib:.0f} |"
        )


if __name__ == "__main__":
    main()
