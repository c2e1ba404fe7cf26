"""A real city: the bundled Luxembourg network (OpenStreetMap through netconvert)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from localmotion.backends.sumo import SumoScenario
from localmotion.backends.sumo.errors import SumoInputError
from localmotion.backends.sumo.network import VEHICLE_CLASS, build_reference, load_net
from localmotion.backends.sumo.scenario import EgoConfig
from localmotion.backends.sumo.smoothing import MIN_RADIUS_SHARE, SAMPLE_M, turn_curvature
from localmotion.geometry import split_at_cusps
from localmotion.geometry.polyline import points_at
from tests.backends.luxembourg import luxembourg_folder


@pytest.fixture(scope="module")
def net():
    return load_net(luxembourg_folder() / "luxembourg.net.xml")


def _largest_turn_rad(points: np.ndarray) -> float:
    heading = np.arctan2(*np.diff(points, axis=0).T[::-1])
    return float(np.max(np.abs((np.diff(heading) + math.pi) % (2 * math.pi) - math.pi)))


def test_every_junction_path_is_forwards_and_drivable_or_refused(net) -> None:
    # Every pair of car edges joined at a junction, as a two-edge route: one forward section,
    # smoothed to the default ego's turning radius, or refused as a turn it cannot make.
    radius_m = EgoConfig().min_turn_radius_m
    sharp = refused = pairs = 0
    for edge in net.getEdges():
        if edge.isSpecial() or not edge.allows(VEHICLE_CLASS):
            continue
        for nxt in edge.getAllowedOutgoing(VEHICLE_CLASS):
            pairs += 1
            route = [edge.getID(), nxt.getID()]
            raw = build_reference(net, route, "best", 0.0).path
            sharp += _largest_turn_rad(raw.points) > math.pi / 2
            try:
                path = build_reference(net, route, "best", 0.0, min_radius_m=radius_m).path
            except SumoInputError as exc:
                assert "\n" not in str(exc) and f"({radius_m:.2f} m)" in str(exc)
                refused += 1
                continue
            sections = split_at_cusps(path)
            assert len(sections) == 1 and not sections[0].reverse, route
            # Measured over chords of another phase than the smoothing's own samples, the
            # tightest radius reads up to 7 % lower (2.26 against 2.42 m on one junction).
            assert _tightest_radius_m(path) >= 0.9 * MIN_RADIUS_SHARE * radius_m, route
    # The city has junction paths a vertex of which turns by more than 90°: a rule that read
    # such a vertex as a cusp would have split them. Measured: 11,528 pairs, 429 with such a
    # vertex, 541 refused (242 of them a dead end's turnaround).
    assert pairs > 8000 and sharp > 100 and refused < 0.06 * pairs, (pairs, sharp, refused)


def _tightest_radius_m(path) -> float:
    """The tightest radius of the path over chords of `SAMPLE_M` [m]."""
    dense = points_at(path.points, path.s_m, np.arange(0.0, path.length_m, SAMPLE_M))
    return float(1.0 / max(turn_curvature(dense).max(initial=0.0), 1e-12))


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


def test_a_route_with_a_turn_the_ego_cannot_make_is_refused_in_one_line(tmp_path) -> None:
    import subprocess
    import sys

    folder = luxembourg_folder()
    run_file = tmp_path / "turnaround.yaml"
    run_file.write_text(
        "scenario:\n  type: sumo\n"
        f"  net_file: {folder / 'luxembourg.net.xml'}\n"
        "  route_edges: ['--30254#0', '-30254#0']\n"  # a dead end's turnaround
    )
    exe = Path(sys.executable).with_name("localmotion")
    done = subprocess.run(
        [str(exe), "run", str(run_file)], capture_output=True, text=True, timeout=300
    )
    assert done.returncode == 2, done.stderr
    (line,) = done.stderr.strip().splitlines()
    assert "junction '-13852'" in line and "radius of 0.75 m" in line and "(3.95 m)" in line
