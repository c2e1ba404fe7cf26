"""The scalar per-tick table of issue 13: this checkout against a previous tree and the
point-walking baseline, measured alternately in one run.

    git archive speed2 | tar -x -C /tmp/prev      # the previous tree, once
    python bench/bench_tick_trees.py --previous /tmp/prev [--rounds 3] [--repeats 3]

Each round runs `tick_probe.py` in the previous tree, then in this checkout (each in its own
process, whose imports resolve to that tree); every figure is the best over the rounds of the
best of `repeats`, CPU time (`time.process_time`) in µs per tick, so a load that comes and
goes hits both trees alike. The point-walking baseline is the probe's own code, timed in this
checkout's rounds.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
CHECKOUT = HERE.parent
CONTROLLERS = ("pure_pursuit", "pure_pursuit_circle", "adaptive_pure_pursuit")
SIZES = (500, 5_000, 50_000, 500_000)
# Set by a development helper to pin the checkout Python imports; each probe picks its own.
PINNED_CHECKOUT = "LOCALMOTION_CHECKOUT"


def probe(tree: Path, repeats: int, point_walking: bool) -> dict:
    """One run of `tick_probe.py` with `tree` as the imported checkout."""
    command = [sys.executable, str(HERE / "tick_probe.py"), "--repeats", str(repeats)]
    command += ["--sizes", *map(str, SIZES), "--controllers", *CONTROLLERS]
    if point_walking:
        command.append("--point-walking")
    env = {k: v for k, v in os.environ.items() if k != PINNED_CHECKOUT}
    env["PYTHONPATH"] = os.pathsep.join([str(tree), str(tree / "plugins")])
    run = subprocess.run(command, cwd=tree, env=env, check=True, capture_output=True, text=True)
    figures = json.loads(run.stdout)
    if Path(figures["checkout"]).resolve() != tree.resolve():
        raise RuntimeError(f"the probe imported {figures['checkout']}, not {tree}")
    return figures


def merge_best(best: dict[str, float], figures: dict, tree: str) -> None:
    """Keep the smaller of each figure of `figures` (a probe's output) and `best`."""
    cells = {
        f"{tree}:{name}:{size}": value
        for name, row in figures["per_tick_us"].items()
        for size, value in row.items()
    }
    cells[f"{tree}:loop_overhead"] = figures["loop_overhead_us"]
    for key, value in cells.items():
        best[key] = min(best.get(key, float("inf")), value)


def print_table(best: dict[str, float]) -> None:
    """The per-tick table and the ratios the issue sets targets for."""
    print("µs per tick (CPU time, best of all rounds); previous -> this checkout")
    print(f"{'points':>8} " + " ".join(f"{name:>30}" for name in CONTROLLERS) + " point_walking")
    for size in SIZES:
        cells = [
            f"{best[f'prev:{n}:{size}']:.2f} -> {best[f'new:{n}:{size}']:.2f}" for n in CONTROLLERS
        ]
        walking = best[f"new:point_walking:{size}"]
        print(f"{size:>8} " + " ".join(f"{c:>30}" for c in cells), f"{walking:>13.2f}")
    print(f"loop overhead: {best['prev:loop_overhead']:.2f} -> {best['new:loop_overhead']:.2f}")
    for tree in ("prev", "new"):
        pp = {size: best[f"{tree}:pure_pursuit:{size}"] for size in SIZES}
        flat = pp[SIZES[-1]] / pp[SIZES[0]]
        circle = max(best[f"{tree}:pure_pursuit_circle:{s}"] / pp[s] for s in SIZES)
        adaptive = max(best[f"{tree}:adaptive_pure_pursuit:{s}"] / pp[s] for s in SIZES)
        walking = pp[500] / best[f"new:point_walking:{500}"]
        print(
            f"{tree}: pure_pursuit 500k/500 {flat:.2f}x; circle/pp worst {circle:.2f}x; "
            f"adaptive/pp worst {adaptive:.2f}x; pp/point-walking at 500 {walking:.2f}x"
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--previous", type=Path, required=True, help="the previous tree")
    parser.add_argument("--rounds", type=int, default=3, help="alternate runs of each tree")
    parser.add_argument("--repeats", type=int, default=3, help="best of this many per probe")
    args = parser.parse_args()
    best: dict[str, float] = {}
    for _ in range(args.rounds):
        merge_best(best, probe(args.previous, args.repeats, False), "prev")
        merge_best(best, probe(CHECKOUT, args.repeats, True), "new")
    print_table(best)


if __name__ == "__main__":
    main()
