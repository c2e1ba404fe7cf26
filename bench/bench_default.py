"""Wall time of `localmotion bench` with its defaults (the built-in suite, two workers, plots
and report), as a user runs it; against an older revision, the older default suite.

    python bench/bench_default.py --against 019d36c^ --rounds 2
    python bench/bench_default.py --vehicles [--repeats 3]

Each run is a fresh `python -m localmotion bench -o TMP --workers 2`, started in a temporary
folder (the library and the suite of the tree under test, from PYTHONPATH: the harness sets it
for the other revision); figures:
its wall time [s], its episodes and the wall time per episode [s]. The first run of an
exported revision compiles the compiled engine (no numba cache yet): use two rounds or more.

`--vehicles` runs the same suite three ways, in turn, `--repeats` times: as given (the plain
command), and from a benchmark file with every vehicle replaced by the BMW 320i, as the
kinematic bicycle with its wheelbase and limits or as CommonRoad's `single_track` (the
kinematic shapes' `vehicle`, the SUMO roads' `ego`: copies of their files with it set); figures:
each way's fastest wall time, its goals, and the `single_track` suite's wall time over the
others'.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import yaml
from harness import Figures, main

WORKERS = 2
WAYS = ("bicycle", "single_track")  # the vehicles `--vehicles` puts everywhere


def _vehicle(name: str) -> tuple[dict[str, Any], dict[str, Any]]:
    """The BMW 320i as `name` (one of `WAYS`): a kinematic scenario's `vehicle` and a SUMO
    scenario's `ego`. (Imported here: an older revision's library runs the plain command.)"""
    from bench_dynamics import BMW_BICYCLE, MODELS

    if name == "bicycle":
        return BMW_BICYCLE, {k: v for k, v in BMW_BICYCLE.items() if k != "type"}
    model = MODELS[name]
    return model, {"wheelbase_m": BMW_BICYCLE["wheelbase_m"], "model": model}


def _bench(folder: Path, *file: str) -> tuple[float, list[dict[str, Any]]]:
    """One `localmotion bench` run from `folder` (its benchmark `file`, else the default
    suite): its wall time [s] and records."""
    out = folder / "out"
    command = [sys.executable, "-m", "localmotion", "bench", *file, "-o", str(out)]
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
    records = [json.loads(line) for line in (out / "results.jsonl").open()]
    return wall_s, records


def _with_ego(folder: Path, file: Path, ego: dict[str, Any]) -> Path:
    """A copy of the SUMO run `file` in `folder`, its ego `ego` (its files' paths absolute)."""
    run = yaml.safe_load(file.read_text())
    scenario = run["scenario"]
    scenario["net_file"] = str(file.parent / scenario["net_file"])
    scenario["routes_files"] = [str(file.parent / f) for f in scenario["routes_files"]]
    scenario["ego"] = {**scenario.get("ego", {}), **ego}
    copy = folder / file.name
    copy.write_text(yaml.safe_dump(run))
    return copy


def _suite_file(folder: Path, name: str) -> Path:
    """The default suite as a benchmark file in `folder`, every vehicle `_vehicle(name)`."""
    from localmotion.backends.kinematic.builtin import builtin_scenario
    from localmotion.sweep.spec import BUNDLED_ROOT, default_suite

    vehicle, ego = _vehicle(name)
    suite = default_suite()
    scenarios: list[Any] = []
    for entry in suite["scenarios"]:
        if isinstance(entry, str):
            scenarios.append({"name": entry, **builtin_scenario(entry), "vehicle": vehicle})
        else:
            copy = _with_ego(folder, BUNDLED_ROOT / entry["file"], ego)
            scenarios.append({**entry, "file": str(copy)})
    file = folder / f"default-{name}.yaml"
    file.write_text(yaml.safe_dump({**suite, "scenarios": scenarios}))
    return file


def _vehicles(repeats: int) -> Figures:
    """The suite as given and on each of `WAYS`, in turn: fastest walls and goals."""
    walls: dict[str, float] = {}
    figures: Figures = {}
    for _ in range(repeats):
        for name in ("as given", *WAYS):
            with tempfile.TemporaryDirectory(prefix="bench-default-") as folder:
                file = () if name == "as given" else (str(_suite_file(Path(folder), name)),)
                wall_s, records = _bench(Path(folder), *file)
            walls[name] = min(walls.get(name, wall_s), wall_s)
            figures[f"{name}: goals"] = sum(r["status"] == "goal" for r in records)
            figures[f"{name}: episodes"] = len(records)
    for name, wall_s in walls.items():
        figures[f"{name}: wall [s]"] = wall_s
    for name in ("as given", "bicycle"):
        figures[f"single_track × {name}"] = walls["single_track"] / walls[name]
    return figures


def measure(args: argparse.Namespace) -> Figures:
    """One run of the default benchmark, timed from the command's start to its exit (with
    `--vehicles`, `_vehicles`)."""
    if args.vehicles:
        return _vehicles(args.repeats)
    with tempfile.TemporaryDirectory(prefix="bench-default-") as folder:
        wall_s, records = _bench(Path(folder))
    episodes = len(records)
    return {"wall_s": wall_s, "episodes": episodes, "wall_per_episode_s": wall_s / episodes}


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--vehicles", action="store_true", help="as given, bicycle, single_track")
    parser.add_argument("--repeats", type=int, default=3, help="runs of each way (--vehicles)")
    main(parser, measure)
