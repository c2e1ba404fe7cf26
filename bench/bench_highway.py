"""highway backend speed: control ticks per second through gymnasium's env.step and the road.

    python bench/bench_highway.py [--controller pure_pursuit] [--seconds 60] [--rounds 3]
        [--json FILE] [--against REV]

Each case runs one episode through the shared runner (`run_episode`) with the controller driving
highway-env's ego. `env` stepping calls gymnasium's public `env.step` (which also computes the
environment's observation, reward and info); `road` stepping acts on the ego and steps
highway-env's `Road` directly, the same simulation (the test suite checks the trajectories
agree). The backend's default `env_observation: none` makes highway-env compute an empty
observation; the "default observation" cases keep the environment's own. Figures are the best
over `--rounds` rounds (`harness.py`), in CPU time of this process (steady on a shared
machine, unlike wall time):
control ticks per second of the episode loop (reset and close excluded; the runner's per-tick
bookkeeping and final metrics included), its time per tick, and the shares of it spent in the
backend's `step` and in the controller's `compute`.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from dataclasses import dataclass
from typing import Any

import harness
from timing import TimedBackend, TimedController

from localmotion.backends.highway import HighwayBackend, HighwayScenario
from localmotion.plugins import controllers
from localmotion.run import run_episode

CASES: list[tuple[str, dict[str, Any]]] = [
    ("racetrack, empty", {"env": {"id": "racetrack-v1"}}),
    (
        "racetrack, empty, default observation",
        {"env": {"id": "racetrack-v1"}, "env_observation": "default"},
    ),
    ("racetrack, 5 cars", {"env": {"id": "racetrack-v1", "other_vehicles": 5}}),
    ("highway-fast, 20 cars", {"env": {"id": "highway-fast-v0", "vehicles_count": 20}}),
    ("highway, 50 cars", {"env": {"id": "highway-v0", "vehicles_count": 50}}),
    ("lane-keeping", {"env": {"id": "lane-keeping-v0"}}),
    ("roundabout", {"env": {"id": "roundabout-v1"}}),
    ("intersection", {"env": {"id": "intersection-v2"}}),
    (
        "intersection, default observation",
        {"env": {"id": "intersection-v2"}, "env_observation": "default"},
    ),
    ("racetrack, recording MP4", {"env": {"id": "racetrack-v1"}, "record_path": "{tmp}/a.mp4"}),
]
SPEED_MPS = {"racetrack": 10.0, "lane-keeping": 8.3, "highway": 25.0}


CLOCK = time.process_time  # CPU time of this process: steady on a shared machine


@dataclass
class Timing:
    ticks: int
    loop_s: float  # episode loop CPU time, reset and close excluded [s]
    step_s: float  # backend steps [s]
    compute_s: float  # controller computes [s]

    @property
    def per_tick_ms(self) -> float:
        return 1e3 * self.loop_s / self.ticks


def time_case(fields: dict[str, Any], controller: str, seed: int) -> Timing:
    """One episode: ticks, and the CPU time of the loop, the steps and the controller."""
    scenario = HighwayScenario.model_validate(fields)
    env_family = scenario.env.id.split("-")[0]
    entry = controllers().get(controller)
    speed = SPEED_MPS.get(env_family, 8.0)
    tuning = {
        "target_speed_mps": speed,
        "lookahead_m": 3.0,
        "lookahead_gain_s": 0.0,
        "max_lookahead_m": 3.0,
        "goal_decel_mps2": 3.0,
    }
    config = entry.config.model_validate(
        {"type": controller, **{k: v for k, v in tuning.items() if k in entry.config.model_fields}}
    )
    backend = TimedBackend(HighwayBackend(), CLOCK)
    controller_ = TimedController(entry.cls(config), CLOCK)
    start = CLOCK()
    result = run_episode(backend, scenario, controller_, seed)  # type: ignore[arg-type]
    loop_s = CLOCK() - start - backend.reset_s - backend.close_s
    ticks = int(result.metrics["ticks"])
    return Timing(ticks, loop_s, backend.step_s, controller_.compute_s)


def figures(args: argparse.Namespace) -> harness.Figures:
    """One round: every case once in each of its stepping modes; per case, its ticks, ticks
    per second, ms per tick and the shares of the backend's `step` and the controller."""
    found: harness.Figures = {}
    with tempfile.TemporaryDirectory() as tmp:
        for name, fields in CASES:
            fields = {**fields, "time_limit_s": args.seconds}
            if "record_path" in fields:
                fields["record_path"] = str(fields["record_path"]).format(tmp=tmp)
            env_model = HighwayScenario.model_validate(fields).env
            for stepping in env_model.stepping_modes[::-1]:  # env first where both are allowed
                run = time_case({**fields, "stepping": stepping}, args.controller, args.seed)
                case = f"{name} ({stepping})"
                found[f"{case}: ticks"] = run.ticks
                found[f"{case}: ticks/s"] = run.ticks / run.loop_s
                found[f"{case}: ms/tick"] = run.per_tick_ms
                found[f"{case}: backend step share"] = run.step_s / run.loop_s
                found[f"{case}: controller share"] = run.compute_s / run.loop_s
    return found


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--controller", default="pure_pursuit", help="registered controller")
    parser.add_argument("--seconds", type=float, default=60.0, help="time limit per run [s]")
    parser.add_argument("--seed", type=int, default=0)
    harness.main(parser, figures)
