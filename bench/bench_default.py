"""Wall time of `localmotion bench` with its defaults (the built-in suite, two workers, plots
and report), as a user runs it; against an older revision, the older default suite.

    python bench/bench_default.py --against 019d36c^ --rounds 2

Each run is a fresh `python -m localmotion bench -o TMP --workers 2`, started in a temporary
folder (the library and the suite of the tree under test, from PYTHONPATH: the harness sets it
for the other revision); figures:
its wall time [s], its episodes and the wall time per episode [s]. The first run of an
exported revision compiles the compiled engine (no numba cache yet): use two rounds or more.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from harness import Figures, main

WORKERS = 2


def measure(args: argparse.Namespace) -> Figures:
    """One run of the default benchmark, timed from the command's start to its exit."""
    with tempfile.TemporaryDirectory(prefix="bench-default-") as folder:
        out = Path(folder) / "out"
        command = [sys.executable, "-m", "localmotion", "bench", "-o", str(out)]
        start = time.perf_counter()
        done = subprocess.run(  # run from `folder`: `-m` would import ./localmotion first
            [*command, "--workers", str(WORKERS)],
            capture_output=True,
            text=True,
            check=False,
            cwd=folder,
        )
        wall_s = time.perf_counter() - start
        if done.returncode != 0:
            raise SystemExit(f"localmotion bench failed:\n{done.stderr[-2000:]}")
        episodes = sum(1 for _ in (out / "results.jsonl").open())
    return {"wall_s": wall_s, "episodes": episodes, "wall_per_episode_s": wall_s / episodes}


if __name__ == "__main__":
    main(argparse.ArgumentParser(description=__doc__.splitlines()[0]), measure)
