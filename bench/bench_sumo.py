"""SUMO backend speed: every bundled scenario with the ego under control and with SUMO driving it.

    python bench/bench_sumo.py [--controller pure_pursuit] [--rounds 5] [--json FILE]
        [--against REV]

For each bundled scenario (`sumo_scenarios/*/*.yaml`) two episodes are timed, each in a fresh
process (libsumo holds one simulation per process): `controller` (the controller steers through
the kinematic bicycle; the backend queries leader and lights, moves the ego with moveToXY and
reports its speed) and `sumo` (`ego_driver: sumo`, SUMO's own driver models move the ego; the
runner and controller still run each tick, their commands unused). Figures are the best over
`--rounds` rounds (`harness.py`): steps per second and real-time factor (simulated / wall
time) of the episode loop after reset (SUMO's start, imports and warm-up excluded), the wall
time per step spent in the backend's `step`, and the ego-control overhead = that time per
step with the ego controlled / with SUMO driving it. SUMO-driven episodes can differ in
length (SUMO's driver is not the controller), so compare per-step figures.
"""

from __future__ import annotations

import argparse
import multiprocessing
import sys
import time
from pathlib import Path

import harness
from timing import TimedBackend

from localmotion.config import load_run
from localmotion.config.loading import read_config_file
from localmotion.errors import LocalmotionError
from localmotion.plugins import make_backend, make_controller
from localmotion.run import run_episode

SCENARIOS = Path(__file__).resolve().parents[1] / "sumo_scenarios"


def time_episode(job: tuple[str, str, str]) -> dict[str, float | str]:
    """Steps, simulated time and wall times of one episode, in this process (or the one-line
    error that stopped it, as `error`).

    `loop_s` is the episode loop after reset (SUMO start, imports and warm-up excluded);
    `step_s` the part of it spent in the backend's `step` (SUMO plus ego control).
    """
    file, controller, driver = job
    path = Path(file)
    data = read_config_file(path)
    data["scenario"]["ego_driver"] = driver
    data.setdefault("controller", {})["type"] = controller
    try:
        run = load_run(data, path.parent)
        backend = TimedBackend(make_backend(run.scenario.type))
        start = time.perf_counter()
        result = run_episode(backend, run.scenario, make_controller(run.controller), run.seed)
    except LocalmotionError as exc:  # a network not built yet (`sumo_scenarios/build.py`)
        return {"error": str(exc)}
    total_s = time.perf_counter() - start
    return {
        "steps": int(result.metrics["ticks"]) - 1,
        "sim_s": float(result.metrics["duration_s"]),
        "loop_s": total_s - backend.reset_s,
        "step_s": backend.step_s,
        "status": result.status.value,
    }


def figures(args: argparse.Namespace) -> harness.Figures:
    """One round: every bundled scenario's two episodes, each in a fresh process; per
    scenario, its steps and simulated time, and for each driver its steps per second, its
    real-time factor and µs per backend step; and the ego-control overhead."""
    files = sorted(SCENARIOS.glob("*/*.yaml"))
    context = multiprocessing.get_context("spawn")
    found: harness.Figures = {}
    with context.Pool(processes=1, maxtasksperchild=1) as pool:  # one process per episode
        for f in files:
            case = f"{f.parent.name}/{f.stem}"
            runs = {
                driver: pool.apply(time_episode, ((str(f), args.controller, driver),))
                for driver in ("controller", "sumo")
            }
            if "error" in runs["controller"] or "error" in runs["sumo"]:
                print(f"{case}: left out: {runs['controller'].get('error')}", file=sys.stderr)
                continue
            found[f"{case}: steps"] = runs["controller"]["steps"]
            found[f"{case}: sim time [s]"] = runs["controller"]["sim_s"]
            for driver, r in runs.items():
                found[f"{case}, {driver}: steps/s"] = r["steps"] / r["loop_s"]
                found[f"{case}, {driver}: real-time factor"] = r["sim_s"] / r["loop_s"]
                found[f"{case}, {driver}: µs per backend.step"] = r["step_s"] / r["steps"] * 1e6
            found[f"{case}: ego-control overhead [x]"] = (
                found[f"{case}, controller: µs per backend.step"]
                / found[f"{case}, sumo: µs per backend.step"]
            )
    return found


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--controller", default="pure_pursuit", help="registered controller")
    harness.main(parser, figures)
