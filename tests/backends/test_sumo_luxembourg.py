"""A real city: the bundled Luxembourg network (OpenStreetMap through netconvert)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from localmotion.backends.sumo import SumoScenario
from localmotion.backends.sumo.network import VEHICLE_CLASS, build_reference, load_net
from localmotion.geometry import split_at_cusps
from tests.backends.luxembourg import luxembourg_folder


@pytest.fixture(scope="module")
def net():
    return load_net(luxembourg_folder() / "luxembourg.net.xml")


def _largest_turn_rad(points: np.ndarray) -> float:
    heading = np.arctan2(*np.diff(points, axis=0).T[::-1])
    return float(np.max(np.abs((np.diff(heading) + math.pi) % (2 * math.pi) - math.pi)))


def test_no_road_path_through_any_junction_reverses(net) -> None:
    # Every pair of car edges joined at a junction, as a two-edge route: one forward section.
    sharp = 0
    pairs = 0
    for edge in net.getEdges():
        if edge.isSpecial() or not edge.allows(VEHICLE_CLASS):
            continue
        for nxt in edge.getAllowedOutgoing(VEHICLE_CLASS):
            ref = build_reference(net, [edge.getID(), nxt.getID()], "best", 0.0)
            sections = split_at_cusps(ref.path)
            assert len(sections) == 1 and not sections[0].reverse, (edge.getID(), nxt.getID())
            pairs += 1
            sharp += _largest_turn_rad(ref.path.points) > math.pi / 2
    # The city has junction paths a vertex of which turns by more than 90°: a rule that read
    # such a vertex as a cusp would have split them.
    assert pairs > 8000 and sharp > 0, (pairs, sharp)


def test_random_routes_are_drawn_from_the_seed_within_the_lengths() -> None:
    file = luxembourg_folder() / "luxembourg.yaml"
    import yaml

    data = yaml.safe_load(file.read_text())["scenario"]
    scenario = SumoScenario.model_validate(data, context={"base_dir": file.parent})
    routes = [scenario.for_episode(seed).route_edges for seed in (0, 1, 0)]
    assert routes[0] == routes[2] and routes[0] != routes[1]
    net = load_net(file.parent / "luxembourg.net.xml")
    for edges in routes:
        length_m = sum(net.getEdge(e).getLength() for e in edges)
        assert 700.0 <= length_m <= 2000.0
