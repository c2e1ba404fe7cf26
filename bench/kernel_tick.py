"""The compiled loop alone: ns per tick of `kernel.run_episode`, without the Python around it.

    python bench/kernel_tick.py [--controller NAME] [--episodes 300] [--repeats 7]

The first `episodes` of `bench_batch.py`'s sweep for the controller are set up as
`run.compiled` sets them up (path arrays, parameter and start vectors, a log buffer each),
then every one is stepped to its end by the compiled loop, `repeats` times; the figure is the
fastest round's CPU time per tick. `bench_batch.py`'s ticks per second hold, in addition,
each episode's set-up, metrics and result in Python.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from bench_batch import sweep

from localmotion.plugins import controllers
from localmotion.run import batch, compiled, kernel


def kernel_inputs(name: str, episodes: int) -> list[tuple[np.ndarray, ...]]:
    """The compiled loop's arguments for each episode of the sweep."""
    cache: dict[object, object] = {}
    inputs = []
    for k, task in enumerate(sweep(episodes, name)):
        chosen = batch.engine_of(k, task, cache)
        assert chosen is not None, "an episode for the compiled loop"
        prepared, law = chosen
        inputs.append(compiled.kernel_arguments(prepared, law)[0])
    return inputs


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--controller", default="pure_pursuit", help="a built-in controller")
    parser.add_argument("--episodes", type=int, default=300)
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args()
    inputs = kernel_inputs(args.controller, args.episodes)
    law = controllers().get(args.controller).compiled_law
    assert law is not None
    run_episode = kernel.loop_for(law).run_episode
    run_episode(*inputs[0])  # the compiled code loaded
    best_ns = float("inf")
    for _ in range(args.repeats):
        start, ticks = time.process_time(), 0
        for arguments in inputs:
            ticks += run_episode(*arguments)[0]
        best_ns = min(best_ns, (time.process_time() - start) / ticks * 1e9)
    print(f"{args.controller}: {best_ns:.1f} ns a tick in the compiled loop ({ticks} ticks)")


if __name__ == "__main__":
    main()
