"""SUMO's own driver listed beside the controllers of a benchmark (`sumo_driver`)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from localmotion.config.loading import ConfigError
from localmotion.sweep import load_benchmark
from localmotion.sweep.summary import format_value

RING = Path(__file__).parents[2] / "sumo_scenarios" / "ring" / "ring.yaml"
ROAD = {"type": "pure_pursuit", "lookahead_m": 2.5, "lookahead_gain_s": 0.35,
        "max_lookahead_m": 12.0}


def _bench(folder: Path, scenarios: list) -> Path:
    file = folder / "bench.yaml"
    file.write_text(yaml.safe_dump(
        {"name": "ring", "controllers": [ROAD, "sumo_driver"], "scenarios": scenarios,
         "seeds": [0]}
    ))
    return file


def test_sumo_driver_runs_the_same_scenario_with_sumo_driving(tmp_path: Path) -> None:
    plan = load_benchmark(_bench(tmp_path, [str(RING)]))
    controlled, driven = plan.episodes
    assert driven.controller_label == "sumo_driver"
    assert controlled.scenario.get("ego_driver", "controller") == "controller"
    assert driven.scenario == {**controlled.scenario, "ego_driver": "sumo"}
    assert driven.key != controlled.key


def test_sumo_driver_needs_sumo_scenarios(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match=r"sumo_driver .* SUMO scenarios only; scenario "
                       r"'lesson' is 'kinematic'"):
        load_benchmark(_bench(tmp_path, [str(RING), "lesson"]))


def test_the_report_sets_each_controller_against_sumo_driver(tmp_path: Path) -> None:
    out = tmp_path / "out"
    done = subprocess.run(
        [sys.executable, "-m", "localmotion", "bench", str(_bench(tmp_path, [str(RING)])),
         "--out", str(out), "--workers", "1", "--no-plots"],
        capture_output=True, text=True, check=False,
    )
    assert done.returncode == 0, done.stderr
    lines = (out / "results.jsonl").read_text().splitlines()
    records = {r["controller_label"]: r for r in map(json.loads, lines)}
    assert {r["status"] for r in records.values()} == {"goal"}
    times = {name: r["metrics"]["time_to_goal_s"] for name, r in records.items()}
    ratio = times["pure_pursuit"] / times["sumo_driver"]
    assert ratio > 1.0  # measured: 63.3 s against SUMO's 49.8 s (45.2 s at its drawn 1.1 speed factor)
    report = (out / "report.md").read_text()
    assert "## Against SUMO's driver" in report
    shown = {name: format_value(value, 3) for name, value in times.items()}
    stops = {name: r["metrics"]["stops"] for name, r in records.items()}
    assert (f"| ring | pure_pursuit | 1/1 | {shown['pure_pursuit']} | {format_value(ratio, 3)} "
            f"| {format_value(stops['pure_pursuit'], 3)} | 0 | 0 | 0 |") in report
    assert (f"| ring | sumo_driver | 1/1 | {shown['sumo_driver']} | 1.00 "
            f"| {format_value(stops['sumo_driver'], 3)} |") in report


# Runs in a fresh interpreter (libsumo: one simulation per process): SUMO's driver on the ring.
DRIVEN = """
import json, sys
from pathlib import Path
import numpy as np
import yaml
from localmotion.backends.sumo import SumoBackend, SumoScenario
from localmotion.plugins import controllers
from localmotion.run import run_episode

file = Path(sys.argv[1])
data = {**yaml.safe_load(file.read_text())["scenario"], "ego_driver": "sumo"}
scenario = SumoScenario.model_validate(data, context={"base_dir": file.parent})
entry = controllers().get("pure_pursuit")
backend = SumoBackend()
result = run_episode(backend, scenario, entry.cls(entry.config(target_speed_mps=13.89)))
print(json.dumps({"status": result.status.value,
                  "top_speed_mps": float(np.max(result.log.columns()["speed_mps"])),
                  "limit_mps": max(backend.reference.limit_mps)}))
"""


def test_sumo_driver_keeps_to_the_road_speed_the_ego_drives_at() -> None:
    # Before: SUMO drew the driver's speed factor from the default type's spread (speedDev
    # 0.1) although its mean was 1.0, and it drove the 13.89 m/s ring at up to 15.4 m/s.
    done = subprocess.run([sys.executable, "-c", DRIVEN, str(RING)],
                          capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stderr
    episode = json.loads(done.stdout.splitlines()[-1])
    assert episode["status"] == "goal", episode
    assert episode["top_speed_mps"] <= episode["limit_mps"] + 1e-6, episode
