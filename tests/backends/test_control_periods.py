"""Each scenario knows its backend's control period before the backend starts (that is what
lets a run file asking for too many ticks be refused up front); checked on the real simulators."""

from __future__ import annotations

from pathlib import Path

import pytest

from localmotion.backends.highway import HighwayScenario, supported_env_ids
from localmotion.backends.highway.environment import keep_traffic_class
from localmotion.config import load_run, read_config_file
from localmotion.plugins import make_backend
from tests.backends.luxembourg import luxembourg_folder

REPO = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("env_id", supported_env_ids())
def test_highway_env_default_frequencies_are_highway_envs_own(env_id: str) -> None:
    gymnasium = pytest.importorskip("gymnasium")
    pytest.importorskip("highway_env")
    scenario = HighwayScenario(env=env_id)
    restore = keep_traffic_class(scenario)  # making intersection resets it, which writes them
    env = gymnasium.make(env_id, disable_env_checker=True)
    try:
        assert env.unwrapped.config["simulation_frequency"] == scenario.env.control_frequency_hz
    finally:
        env.close()
        restore()


@pytest.mark.parametrize(
    "scenario",
    [
        {"type": "kinematic", "dt_s": 0.05},
        {
            "type": "sumo",
            "net_file": str(REPO / "sumo_scenarios/ring/ring.net.xml"),
            "route_edges": ["e0", "e1"],
            "sumo": {"step_length_s": 0.2},
        },
        {"type": "highway", "env": "racetrack-v0"},
        {"type": "highway", "env": {"id": "highway-fast-v0", "vehicles_count": 0}},
        {"type": "highway", "env": {"id": "lane-keeping-v0", "frequency_hz": 20}},
    ],
    ids=["kinematic", "sumo", "highway-default", "highway-fast", "highway-set"],
)
def test_the_scenario_control_period_is_the_backends(scenario: dict) -> None:
    config = load_run({"scenario": scenario}).scenario
    backend = make_backend(config.type)
    try:
        backend.reset(config, seed=0)
        assert backend.dt_s == pytest.approx(config.control_period_s, rel=1e-12)
    finally:
        backend.close()


def test_every_bundled_sumo_scenario_passes_its_input_checks() -> None:
    luxembourg_folder()  # the city's network and traffic are built on the user's machine
    for file in sorted((REPO / "sumo_scenarios").glob("*/*.yaml")):
        run = load_run(read_config_file(file), file.parent)
        run.scenario.check_inputs()  # raises on a problem
        assert run.scenario.input_files(), file
