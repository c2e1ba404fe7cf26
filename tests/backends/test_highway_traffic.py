"""The highway backend in traffic, with the real highway-env: a reference path without kinks or
gaps at lane joins; surroundings read from the road so the law brakes, follows and yields."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("highway_env", reason="needs the highway extra: pip install -e '.[highway]'")

from localmotion.backends.highway import HighwayBackend, HighwayScenario

MAX_TURN_RAD = 0.05  # no vertex of a 0.25 m-spaced path turns more (a 9 m bend turns 0.028)
PATH_SPACING_M = 0.25


@pytest.mark.parametrize(
    "env",
    [
        {"id": "racetrack-v1"},
        {"id": "lane-keeping-v0"},
        {"id": "roundabout-v1", "exit": "north"},
        {"id": "roundabout-v1", "exit": "west"},
        {"id": "intersection-v2", "destination": "o1"},
        {"id": "intersection-v2", "destination": "o3"},
    ],
)
def test_the_reference_path_has_no_kink_and_no_gap_at_lane_joins(env: dict) -> None:
    backend = HighwayBackend()
    scenario = HighwayScenario.model_validate({"env": env, "path_spacing_m": PATH_SPACING_M})
    points = backend.reset(scenario, seed=0).path.points
    steps = np.diff(points, axis=0)
    headings = np.arctan2(steps[:, 1], steps[:, 0])
    turns = np.angle(np.exp(1j * np.diff(headings)))
    assert np.max(np.abs(turns)) < MAX_TURN_RAD
    assert np.max(np.hypot(*steps.T)) < 1.05 * PATH_SPACING_M
    network = backend.env.unwrapped.road.network
    for point in points[::4]:  # on the road all along, blends included
        lane = network.get_lane(network.get_closest_lane_index(point))
        assert lane.on_lane(point), point
    backend.close()
