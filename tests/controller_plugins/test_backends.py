"""The new controllers pass the conformance check and drive every backend that is installed."""

from __future__ import annotations

import importlib.util
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from localmotion.backends.kinematic import SHAPE_NAMES, KinematicBackend
from localmotion.config import load_run
from localmotion.plugins import backends, controllers
from localmotion.run import run_episode
from localmotion.testing import check_controller

NEW_CONTROLLERS = ("regulated_pure_pursuit", "stanley")
ROOT = Path(__file__).resolve().parents[2]
RING = ROOT / "sumo_scenarios" / "ring"
EXE = Path(sys.executable).with_name("localmotion")


def _needs(module: str, backend: str) -> None:
    if importlib.util.find_spec(module) is None or backend not in backends():
        pytest.skip(f"needs the {backend} extra: pip install -e '.[{backend}]'")


@pytest.mark.parametrize("name", NEW_CONTROLLERS)
def test_passes_the_conformance_check(name: str) -> None:
    check_controller(name)


@pytest.mark.parametrize("shape", SHAPE_NAMES)
@pytest.mark.parametrize("name", NEW_CONTROLLERS)
def test_completes_every_kinematic_shape_on_a_vehicle_that_can_reverse(
    name: str, shape: str
) -> None:
    scenario = {
        "type": "kinematic",
        "path": {"type": shape},
        "vehicle": {"type": "bicycle", "max_reverse_speed_mps": 1.0},
    }
    run = load_run({"scenario": scenario, "controller": {"type": name}})
    result = run_episode(
        KinematicBackend(), run.scenario, controllers().get(name).cls(run.controller)
    )
    assert result.status.value == "goal", result.error
    assert result.metrics["completion"] > 0.98
    assert result.metrics["max_cross_track_m"] < 0.5


@pytest.mark.parametrize("name", NEW_CONTROLLERS)
def test_drives_a_sumo_ring_lap(name: str, tmp_path: Path) -> None:
    _needs("libsumo", "sumo")
    run_file = tmp_path / "ring.yaml"
    run_file.write_text(
        "scenario:\n  type: sumo\n"
        f"  net_file: {RING / 'ring.net.xml'}\n  routes_files: [{RING / 'ring.rou.xml'}]\n"
        "  route_edges: [e0, e1, e2, e3]\n  time_limit_s: 90\n  sumo:\n    step_length_s: 0.1\n"
        f"controller:\n  type: {name}\n  target_speed_mps: 13.89\n  goal_tolerance_m: 0.5\n"
        "  goal_decel_mps2: 2.0\n"
    )
    # libsumo runs one simulation per process: run the episode as a user does, in its own.
    env = {k: v for k, v in os.environ.items() if k != "LOCALMOTION_BLOCK_PLUGINS"}
    out = tmp_path / "out"
    done = subprocess.run(
        [str(EXE), "run", str(run_file), "--out", str(out), "--no-plot"],
        capture_output=True,
        text=True,
        timeout=120,
        env=env,
        cwd=tmp_path,
    )
    assert done.returncode == 0, done.stderr + done.stdout
    metrics = json.loads((out / "metrics.json").read_text())["metrics"]
    # Measured: max cross-track 0.06 m (regulated_pure_pursuit), 0.05 m (stanley).
    assert metrics["status"] == "goal"
    assert metrics["collisions"] == 0
    assert metrics["completion"] > 0.99
    assert metrics["max_cross_track_m"] < 0.3


@pytest.mark.parametrize(
    ("name", "fields", "reference_point", "rms_bound_m"),
    [
        # Measured RMS cross-track [m] in brackets.
        ("regulated_pure_pursuit", {"lookahead_m": 3.0, "lookahead_gain_s": 0.0}, "centre", 0.35),
        # [0.34] Stanley's own model: the pose is the rear axle, the front axle a wheelbase on.
        ("stanley", {}, "rear_axle", 0.45),
        # [1.07] With the car's centre as the pose and its 5 m length as the wheelbase, the
        # "front axle" is the front bumper and the centre runs inside the bends (lanes: 5 m).
        ("stanley", {}, "centre", 1.2),
        # [0.33] Steering the pose itself, with curvature feedforward, tracks like pursuit.
        ("stanley", {"reference": "pose"}, "centre", 0.4),
    ],
)
def test_laps_the_highway_env_racetrack(
    name: str, fields: dict, reference_point: str, rms_bound_m: float
) -> None:
    _needs("highway_env", "highway")
    from localmotion.backends.highway import HighwayBackend, HighwayScenario

    entry = controllers().get(name)
    config = entry.config(target_speed_mps=10.0, goal_decel_mps2=3.0, **fields)
    scenario = HighwayScenario.model_validate(
        {"env": "racetrack-v1", "time_limit_s": 60, "reference_point": reference_point}
    )
    result = run_episode(HighwayBackend(), scenario, entry.cls(config), seed=0)
    assert result.status.value == "goal", result.error
    assert not {event for _, event in result.log.events} & {"off_road", "collision"}
    assert result.metrics["completion"] > 0.99
    assert result.metrics["rms_cross_track_m"] < rms_bound_m
    assert result.metrics["max_cross_track_m"] < 2.5  # on the road
