"""First-run cost of the compiled engine: numba compiling one controller's loop on a cold cache.

    python bench/compile_time.py [--against REV --rounds 2]

For each vehicle model of `bench_dynamics.py` (the BMW's kinematic bicycle and its
`single_track`), one episode of that script's circle (pure_pursuit) runs on the compiled engine
in a fresh interpreter whose numba cache is an empty temporary folder, then again in a second
fresh interpreter on the cache the first wrote. The figures are the CPU seconds of the episode
in each (the import of localmotion not counted): the first is nearly all compiling, the second
loading the compiled code. Every round compiles afresh, so `--rounds` and `--against` see cold
caches too.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time

import harness

MODELS = ("bicycle", "single_track")


def _episode_cpu_s(model: str) -> float:
    """CPU seconds of one compiled episode of the circle on `model`, in this process."""
    import bench_dynamics

    from localmotion.run.batch import BATCHED, run_episodes

    task = bench_dynamics._circle(bench_dynamics.MODELS[model])
    start_s = time.process_time()
    [(_, engine)] = run_episodes([task])
    assert engine == BATCHED, "an episode for the compiled engine"
    return time.process_time() - start_s


def _in_fresh_process(model: str, cache: str) -> float:
    """`_episode_cpu_s` in a fresh interpreter whose numba cache is the folder `cache`."""
    command = [sys.executable, __file__, "--child", model]
    env = {**os.environ, "NUMBA_CACHE_DIR": cache}
    done = subprocess.run(command, env=env, capture_output=True, text=True, check=False)
    if done.returncode != 0:
        raise SystemExit(f"the episode on {model} failed:\n{done.stderr[-2000:]}")
    return float(done.stdout.split()[-1])


def measure(args: argparse.Namespace) -> harness.Figures:
    figures: harness.Figures = {}
    for model in MODELS:
        with tempfile.TemporaryDirectory(prefix="numba-cache-") as cache:
            cold_s = _in_fresh_process(model, cache)
            warm_s = _in_fresh_process(model, cache)
        figures[f"first run, {model} [CPU s]"] = cold_s
        figures[f"cached run, {model} [CPU s]"] = warm_s
    return figures


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--child", choices=MODELS, help=argparse.SUPPRESS)
    if "--child" in sys.argv:
        known, _ = parser.parse_known_args()
        print(_episode_cpu_s(known.child))
    else:
        harness.main(parser, measure)
