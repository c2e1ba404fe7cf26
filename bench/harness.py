"""The benchmarks' one harness: a timer, figures as JSON, and the same figures on another
revision, side by side.

A benchmark script builds its figures (name -> number) in a function of its parsed arguments
and hands it to `main`, which adds three options to the script's parser:

- `--json FILE` writes the figures as JSON (`-`: to stdout, instead of the table);
- `--against REV` also measures the figures with the library of git revision REV (exported
  with `git archive` into a temporary folder): this script, run again in a fresh interpreter
  whose `PYTHONPATH` is that tree, alternating with this tree (run the same way) for
  `--rounds` rounds so both see the same machine load; each figure is printed with this
  tree's ratio to REV's;
- `--rounds N` (default 1): each figure is the smallest over N rounds (a time's fastest, a
  ratio's most conservative); with `--median`, the median over them. An exported revision
  starts without numba's cache: its first round compiles the compiled loop, so compare
  compiled figures with `--rounds 2` or more.

`best_of` is the one timer: the fastest of some runs of a prepared piece of work.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tarfile
import tempfile
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
Figures = dict[str, float]  # name -> number; over rounds, the smallest is kept
Clock = Callable[[], float]


def best_of(
    prepare: Callable[[], Callable[[], int]], repeats: int, clock: Clock = time.process_time
) -> float:
    """The fastest of `repeats` runs, in µs per unit of work: `prepare()` sets up a run
    (untimed), which returns how many units (ticks, episodes…) it did."""
    best = float("inf")
    for _ in range(repeats):
        run = prepare()
        start = clock()
        units = run()
        best = min(best, (clock() - start) / max(units, 1) * 1e6)
    return best


def main(parser: argparse.ArgumentParser, measure: Callable[[argparse.Namespace], Figures]) -> None:
    """Parse the script's arguments, measure, and print or write the figures."""
    parser.add_argument("--json", metavar="FILE", help="write the figures as JSON ('-': stdout)")
    parser.add_argument("--against", metavar="REV", help="also measure git revision REV")
    parser.add_argument("--rounds", type=int, default=1, help="rounds, alternating trees")
    parser.add_argument("--median", action="store_true", help="the median over the rounds")
    args = parser.parse_args()
    if args.against is None:
        rounds = [measure(args) for _ in range(args.rounds)]
        figures = {"this": _best(rounds, args.median)}
    else:
        figures = _side_by_side(args)
    if args.json == "-":
        json.dump(figures, sys.stdout, indent=1)
        print()
        return
    if args.json:
        Path(args.json).write_text(json.dumps(figures, indent=1) + "\n")
    print_table(figures)


def _best(rounds: list[Figures], median: bool = False) -> Figures:
    """Each figure's best over the rounds, its smallest (a time's fastest, a ratio's most
    conservative), or with `median` its median."""
    pick = statistics.median if median else min
    return {name: pick(r[name] for r in rounds) for name in rounds[0]}


def _side_by_side(args: argparse.Namespace) -> dict[str, Figures]:
    """This tree's figures and REV's, each from a fresh interpreter, in turns for
    `args.rounds` rounds."""
    argv = _forwarded(sys.argv[1:])
    ours: list[Figures] = []
    theirs: list[Figures] = []
    with exported(args.against) as tree:
        for _ in range(args.rounds):
            ours.append(_measure_in(ROOT, argv))
            theirs.append(_measure_in(tree, argv))
    return {"this": _best(ours, args.median), args.against: _best(theirs, args.median)}


def _forwarded(argv: list[str]) -> list[str]:
    """The script's own arguments, without the harness's."""
    kept, skip = [], False
    for arg in argv:
        if skip:
            skip = False
            continue
        name = arg.split("=", 1)[0]
        if name in ("--json", "--against", "--rounds", "--median"):
            skip = "=" not in arg and name != "--median"
            continue
        kept.append(arg)
    return kept


def _measure_in(tree: Path, argv: list[str]) -> Figures:
    """This script's figures with the library of `tree`, from a fresh interpreter."""
    env = {**os.environ, "PYTHONPATH": f"{tree}{os.pathsep}{tree / 'plugins'}"}
    command = [sys.executable, sys.argv[0], *argv, "--json", "-"]
    done = subprocess.run(command, env=env, capture_output=True, text=True, check=False)
    if done.returncode != 0:
        raise SystemExit(f"{tree}: the benchmark failed:\n{done.stderr[-2000:]}")
    return json.loads(done.stdout)["this"]


@contextmanager
def exported(revision: str) -> Iterator[Path]:
    """The files of git revision `revision` of this repository, in a temporary folder."""
    with tempfile.TemporaryDirectory(prefix="bench-") as folder:
        archive = subprocess.run(
            ["git", "-C", str(ROOT), "archive", revision], capture_output=True, check=False
        )
        if archive.returncode != 0:
            raise SystemExit(f"--against: {archive.stderr.decode().strip()}")
        with tempfile.TemporaryFile() as file:
            file.write(archive.stdout)
            file.seek(0)
            with tarfile.open(fileobj=file) as tar:
                tar.extractall(folder, filter="data")
        yield Path(folder)


def print_table(figures: dict[str, Figures]) -> None:
    """The figures, one row each; with a second tree, its column and this tree's ratio to it."""
    trees = list(figures)
    names = list(figures[trees[0]])
    width = max(len(n) for n in names)
    header = f"{'':{width}}  " + "  ".join(f"{t[:12]:>12}" for t in trees)
    print(header + ("  ratio" if len(trees) == 2 else ""))
    for name in names:
        row = f"{name:{width}}  " + "  ".join(f"{figures[t][name]:12.4g}" for t in trees)
        if len(trees) == 2:
            other = figures[trees[1]][name]
            row += f"  {figures[trees[0]][name] / other:5.2f}x" if other else "      -"
        print(row)
