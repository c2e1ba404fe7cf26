"""What the traffic layer costs per tick: this tree against a baseline revision, side by side.

    python bench/bench_traffic.py [--baseline 355213e] [--repeats 7]

The baseline (by default the last commit before the traffic layer) is extracted with
`git archive` into a temporary folder. Each case is an episode run in a fresh process per tree
and repeat, baseline and current alternating so both see the same machine load; the best of
`repeats` is kept. Per tick, of the episode loop after reset (imports, SUMO's start and warm-up
excluded): *µs per tick* is the whole loop (controller, traffic bound, log, backend step),
*µs per step* the part inside the backend's `step`.

Cases: the kinematic `lesson` scenario (pure_pursuit) as it is, and — current tree
only, against the baseline's plain tick — with scripted traffic (a lead vehicle and a light);
every bundled SUMO scenario with pure_pursuit steering the ego.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tarfile
import tempfile
from pathlib import Path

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


def extract(revision: str, folder: Path) -> Path:
    """The tree of `revision` of this repository, unpacked into `folder`."""
    archive = folder / "baseline.tar"
    subprocess.run(["git", "-C", str(ROOT), "archive", "-o", str(archive), revision], check=True)
    with tarfile.open(archive) as tar:
        tar.extractall(folder / "tree", filter="data")
    return folder / "tree"


def probe(tree: Path, case: dict) -> dict:
    """One episode of `case` with the code of `tree`, in its own process."""
    env = dict(os.environ, PYTHONPATH=f"{tree}{os.pathsep}{tree / 'plugins'}")
    done = subprocess.run(
        [sys.executable, "-c", PROBE, json.dumps(case), str(tree / "bench")],
        capture_output=True,
        text=True,
        env=env,
        cwd=tree,
        check=False,
        timeout=600,
    )
    if done.returncode != 0:
        raise RuntimeError(f"{case} on {tree}: {done.stderr.strip().splitlines()[-1:]}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def keep_best(results: dict, key: tuple[str, str], run: dict) -> None:
    """Keep the fastest run per (case, tree)."""
    if key not in results or run["tick_us"] < results[key]["tick_us"]:
        results[key] = run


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
    print(f"| TrafficGuard.bound, surroundings {name} | "
          f"{per_call_us(lambda: guard.bound(obs, command)):.2f} |")
print(f"| ScriptedTraffic.update (leader + light) | "
      f"{per_call_us(lambda: traffic.update(10.0, 0.0, 1.0)):.2f} |")
"""


def layer_costs() -> str:
    """Per-call cost of the traffic layer's own parts in this tree, in a fresh process [µs]."""
    code = f"TRAFFIC = {LESSON_TRAFFIC!r}\n" + LAYER
    env = dict(os.environ, PYTHONPATH=f"{ROOT}{os.pathsep}{ROOT / 'plugins'}")
    done = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        env=env,
        check=True,
        timeout=600,
    )
    return done.stdout


def main(argv: list[str] | None = None) -> int:
    """Print a Markdown table: baseline and current µs per tick and per step, and ratios."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline", default="355213e", help="git revision to compare with")
    parser.add_argument("--repeats", type=int, default=7, help="runs per case (best is kept)")
    args = parser.parse_args(argv)
    cases = {"kinematic lesson": {"file": "", "traffic": None}}
    cases |= {
        f"sumo {f.parent.name}/{f.stem}": {"file": str(f), "traffic": None}
        for f in sorted(SCENARIOS.glob("*/*.yaml"))
    }
    with tempfile.TemporaryDirectory(prefix="bench-traffic-") as tmp:
        base_tree = extract(args.baseline, Path(tmp))
        trees = {"baseline": base_tree, "current": ROOT}
        results: dict[tuple[str, str], dict] = {}
        for name, case in cases.items():
            for _ in range(args.repeats):  # alternate, so both trees see the same load
                for label, tree in trees.items():
                    keep_best(results, (name, label), probe(tree, case))
                if name == "kinematic lesson":
                    traffic = probe(ROOT, {"file": "", "traffic": LESSON_TRAFFIC})
                    keep_best(results, ("kinematic lesson + traffic", "current"), traffic)
    results["kinematic lesson + traffic", "baseline"] = results["kinematic lesson", "baseline"]
    out = sys.stdout
    out.write(
        "| case | ticks (base / now) | µs per tick: baseline | current | ratio "
        "| µs per step: baseline | current | ratio |\n|---|---:|---:|---:|---:|---:|---:|---:|\n"
    )
    for name in [*cases, "kinematic lesson + traffic"]:
        b, c = results[name, "baseline"], results[name, "current"]
        out.write(
            f"| {name} | {b['ticks']} / {c['ticks']} | {b['tick_us']:.1f} | {c['tick_us']:.1f} "
            f"| {c['tick_us'] / b['tick_us']:.2f} | {b['step_us']:.1f} | {c['step_us']:.1f} "
            f"| {c['step_us'] / b['step_us']:.2f} |\n"
        )
        for label, r in (("baseline", b), ("current", c)):
            if r["status"] != "goal":
                out.write(f"<!-- {name} ({label}) ended with status {r['status']} -->\n")
    out.write("\n| traffic layer part (current tree) | µs per call |\n|---|---:|\n")
    out.write(layer_costs())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
