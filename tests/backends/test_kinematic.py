"""The kinematic backend: every controller completes every built-in shape."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import controller_names, recorded_track

from localmotion.backends.kinematic import SHAPE_NAMES, KinematicBackend, KinematicScenario
from localmotion.backends.kinematic.backend import PerturbationConfig
from localmotion.backends.kinematic.builtin import REVERSING_SHAPES, builtin_scenario
from localmotion.config import load_run
from localmotion.plugins import controllers
from localmotion.run import run_episode


@pytest.mark.parametrize("shape", SHAPE_NAMES)
@pytest.mark.parametrize("name", controller_names())
def test_every_controller_completes_every_built_in_shape(name: str, shape: str) -> None:
    if shape in REVERSING_SHAPES and not controllers().get(name).reverses:
        pytest.skip(f"{name} declares that it drives forwards only (reverses = False)")
    run = load_run({"scenario": builtin_scenario(shape), "controller": {"type": name}})
    result = run_episode(
        KinematicBackend(), run.scenario, controllers().get(name).cls(run.controller)
    )
    assert result.status.value == "goal", result.error
    cols = result.log.columns()
    for column in ("x_m", "y_m", "yaw_rad", "speed_mps", "cmd_curvature_1pm", "cross_track_m"):
        assert np.all(np.isfinite(cols[column])), column
    assert result.metrics["completion"] > 0.98
    assert result.metrics["max_cross_track_m"] < 0.5


@pytest.mark.parametrize("name", controller_names())
def test_every_controller_drives_a_recorded_track_past_where_the_recorder_stood(
    name: str,
) -> None:
    """A recorded drive, with the jitter of three stops (`recorded_track`): each of them kept
    the progress at one of the jitter's vertices, and every built-in controller circled there
    until `stuck`."""
    track, _ = recorded_track(np.random.default_rng(3))
    points = track.points.tolist()
    run = load_run(
        {
            "scenario": {"type": "kinematic", "path": {"type": "waypoints", "points": points}},
            "controller": {"type": name},
        }
    )
    result = run_episode(
        KinematicBackend(), run.scenario, controllers().get(name).cls(run.controller)
    )
    assert result.status.value == "goal", result.error
    assert result.metrics["rms_cross_track_m"] < 0.25


def test_seeded_perturbation_is_reproducible_and_differs_between_seeds() -> None:
    scenario = KinematicScenario(
        perturbation=PerturbationConfig(lateral_std_m=0.3, yaw_std_rad=0.1)
    )
    backend = KinematicBackend()
    a, b, c = (backend.reset(scenario, seed).state.pose for seed in (1, 1, 2))
    assert a == b and a != c


def test_random_shape_depends_on_its_seed_only() -> None:
    shapes = [
        builtin_scenario("random") | {"path": {"type": "random", "seed": s}} for s in (0, 0, 1)
    ]
    paths = [load_run({"scenario": s}).scenario.path.build().points for s in shapes]
    assert np.array_equal(paths[0], paths[1]) and not np.array_equal(paths[0], paths[2])
    assert math.isfinite(float(paths[2].sum()))


def test_random_shape_without_a_seed_follows_the_episode_seed() -> None:
    scenario = load_run({"scenario": builtin_scenario("random")}).scenario
    backend = KinematicBackend()
    a, b, c = (backend.reset(scenario, seed).path.points for seed in (3, 3, 4))
    assert np.array_equal(a, b) and not np.array_equal(a, c)
    fixed = load_run({"scenario": {"type": "kinematic", "path": {"type": "random", "seed": 7}}})
    d, e = (backend.reset(fixed.scenario, seed).path.points for seed in (3, 4))
    assert np.array_equal(d, e)
