"""What the traffic layer costs per tick, and its parts per call.

    python bench/bench_traffic.py [--rounds 7] [--json FILE] [--against 355213e]

Each case is an episode run in a fresh process; with `--rounds` each figure is the best over
the rounds, and with `--against REV` (the last commit before the traffic layer was 355213e)
the same figures of that revision alternate with this tree's (`harness.py`). Per tick, of the
episode loop after reset (imports, SUMO's start and warm-up excluded): *µs per tick* is the
whole loop (controller, traffic bound, log, backend step), *µs per step* the part inside the
backend's `step`.

Cases: the kinematic `lesson` scenario (pure_pursuit) as it is and with scripted traffic (a
lead vehicle and a light; a revision without scripted traffic runs it without); every bundled
SUMO scenario with pure_pursuit steering the ego. Then the traffic layer's parts, µs per call
(NaN on a revision without them).
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
from pathlib import Path

import harness

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "sumo_scenarios"
LESSON_TRAFFIC = {
    "ego_front_m": 0.4,
    "leader": {
        "start_s_m": 6.0,
        "speed_profile": [[0, 1.2], [8, 1.2], [10, 0], [12, 0], [14, 1.5]],
    },
    "lights": [{"s_m": 20.0, "red_s": 14.0, "green_s": 30.0, "amber_s": 3.0}],
}

# Runs in a fresh interpreter of either tree: one episode; prints its per-tick figures.
PROBE = """
import json, sys, time
from pathlib import Path
sys.path.insert(0, sys.argv[2])
from timing import TimedBackend
from localmotion.config import load_run
from localmotion.config.loading import read_config_file
from localmotion.plugins import make_backend, make_controller
from localmotion.run import run_episode
case = json.loads(sys.argv[1])
if case["file"]:
    data = read_config_file(Path(case["file"]))
    data.setdefault("controller", {})["type"] = "pure_pursuit"
    base = Path(case["file"]).parent
else:
    from localmotion.backends.kinematic.builtin import LESSON_SCENARIO
    data = {"scenario": dict(LESSON_SCENARIO), "controller": {"type": "pure_pursuit",
            "lookahead_m": 2.0, "lookahead_gain_s": 0.0, "target_speed_mps": 1.5}}
    if case["traffic"]:
        data["scenario"]["traffic"] = case["traffic"]
    base = Path.cwd()
run = load_run(data, base)
backend = TimedBackend(make_backend(run.scenario.type))
start = time.perf_counter()
result = run_episode(backend, run.scenario, make_controller(run.controller), run.seed)
loop_s = time.perf_counter() - start - backend.reset_s - backend.close_s
ticks = int(result.metrics["ticks"])
print(json.dumps({"ticks": ticks, "tick_us": loop_s / ticks * 1e6,
                  "step_us": backend.step_s / max(ticks - 1, 1) * 1e6,
                  "status": result.status.value}))
"""


def probe(case: dict) -> dict | None:
    """One episode of `case` in its own process, with this interpreter's library (None: that
    library cannot run it)."""
    done = subprocess.run(
        [sys.executable, "-c", PROBE, json.dumps(case), str(ROOT / "bench")],
        capture_output=True,
        text=True,
        check=False,
        timeout=600,
    )
    if done.returncode != 0:
        print(f"{case}: {done.stderr.strip().splitlines()[-1:]}", file=sys.stderr)
        return None
    return json.loads(done.stdout.strip().splitlines()[-1])


LAYER = """
import timeit
from localmotion.backends.kinematic import KinematicScenario
from localmotion.backends.kinematic.traffic import KinematicTraffic, ScriptedTraffic
from localmotion.control import BicycleConfig, Command, VehicleState
from localmotion.geometry import Path, Pose2D
from localmotion.interfaces import (NO_SURROUNDINGS, Leader, Observation, SpeedLimit, StopPoint,
                                    StopReason, Surroundings)
from localmotion.plugins import controllers
from localmotion.run.traffic import TrafficGuard
path = Path([(0.0, 0.0), (100.0, 0.0)])
state = VehicleState(Pose2D(10.0, 0.0, 0.0), 8.0, 1.0)
busy = Surroundings(Leader(30.0, 7.0), (StopPoint(60.0, StopReason.RED_LIGHT),),
                    (SpeedLimit(0.0, 13.9), SpeedLimit(80.0, 8.3)))
entry = controllers().get("pure_pursuit")
guard = TrafficGuard(entry.cls(entry.config()), KinematicScenario(), BicycleConfig().spec(), 0.1)
command = Command(9.0, 0.01)
traffic = ScriptedTraffic(KinematicTraffic.model_validate(TRAFFIC), path)
def per_call_us(call):
    return min(timeit.repeat(call, number=20000, repeat=5)) / 20000 * 1e6
for name, obs in (("empty", Observation(state, path)),
                  ("leader, red light, 2 limits", Observation(state, path, surroundings=busy))):
    print(f"TrafficGuard.bound, surroundings {name} [µs]",
          per_call_us(lambda: guard.bound(obs, command)), sep="\t")
print("ScriptedTraffic.update (leader + light) [µs]",
      per_call_us(lambda: traffic.update(10.0, 0.0, 1.0)), sep="\t")
"""
LAYER_PARTS = (
    "TrafficGuard.bound, surroundings empty [µs]",
    "TrafficGuard.bound, surroundings leader, red light, 2 limits [µs]",
    "ScriptedTraffic.update (leader + light) [µs]",
)


def layer_costs() -> harness.Figures:
    """Per-call cost of the traffic layer's own parts, in a fresh process [µs] (NaN where the
    library has none)."""
    code = f"TRAFFIC = {LESSON_TRAFFIC!r}\n" + LAYER
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=False, timeout=600
    )
    found = dict.fromkeys(LAYER_PARTS, math.nan)
    if done.returncode == 0:
        found |= {
            name: float(us) for name, us in (line.split("\t") for line in done.stdout.splitlines())
        }
    return found


def figures(args: argparse.Namespace) -> harness.Figures:
    """One round: every case's episode once, then the layer's parts."""
    cases = {"kinematic lesson": {"file": "", "traffic": None}}
    cases["kinematic lesson + traffic"] = {"file": "", "traffic": LESSON_TRAFFIC}
    cases |= {
        f"sumo {f.parent.name}/{f.stem}": {"file": str(f), "traffic": None}
        for f in sorted(SCENARIOS.glob("*/*.yaml"))
    }
    found: harness.Figures = {}
    for name, case in cases.items():
        run = probe(case)
        if run is None and case["traffic"]:  # a revision without scripted traffic
            run = probe({**case, "traffic": None})
        if run is None:  # said why on stderr (a network not built yet, `sumo_scenarios/build.py`)
            continue
        found[f"{name}: ticks"] = run["ticks"]
        found[f"{name}: µs per tick"] = run["tick_us"]
        found[f"{name}: µs per step"] = run["step_us"]
    return found | layer_costs()


if __name__ == "__main__":
    harness.main(argparse.ArgumentParser(description=__doc__.splitlines()[0]), figures)
