"""A real city: the bundled Luxembourg network (OpenStreetMap through netconvert)."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from localmotion.backends.sumo import SumoScenario
from localmotion.backends.sumo.errors import SumoInputError
from localmotion.backends.sumo.network import (
    MIN_RADIUS_SHARE,
    VEHICLE_CLASS,
    build_reference,
    load_net,
)
from localmotion.backends.sumo.scenario import EgoConfig
from localmotion.geometry import split_at_cusps
from tests.backends.luxembourg import city_episodes, luxembourg_folder

EXE = Path(sys.executable).with_name("localmotion")


@pytest.fixture(scope="module")
def net():
    return load_net(luxembourg_folder() / "luxembourg.net.xml")


def _largest_turn_rad(points: np.ndarray) -> float:
    heading = np.arctan2(*np.diff(points, axis=0).T[::-1])
    return float(np.max(np.abs((np.diff(heading) + math.pi) % (2 * math.pi) - math.pi)))


def _radii_m(points: np.ndarray) -> np.ndarray:
    """Radius at each inner vertex: the mean of its two chords over its turn [m]."""
    seg = np.hypot(*np.diff(points, axis=0).T)
    heading = np.arctan2(*np.diff(points, axis=0).T[::-1])
    turn = np.abs((np.diff(heading) + math.pi) % (2 * math.pi) - math.pi)
    return 0.5 * (seg[:-1] + seg[1:]) / np.maximum(turn, 1e-12)


def test_every_junction_path_is_forwards_and_drivable_or_refused(net) -> None:
    # Every pair of car edges joined at a junction, as a two-edge route: as chained, one
    # forward section; rounded for the default ego, forwards and no tighter than it turns
    # (but for the refused share), or refused in one line.
    ego = EgoConfig().turning()
    sharp = refused = pairs = 0
    for edge in net.getEdges():
        if edge.isSpecial() or not edge.allows(VEHICLE_CLASS):
            continue
        for nxt in edge.getAllowedOutgoing(VEHICLE_CLASS):
            pairs += 1
            route = [edge.getID(), nxt.getID()]
            raw = build_reference(net, route, "best", 0.0).path
            sections = split_at_cusps(raw)
            assert len(sections) == 1 and not sections[0].reverse, route
            sharp += _largest_turn_rad(raw.points) > math.pi / 2
            try:
                path = build_reference(net, route, "best", 0.0, ego=ego).path
            except SumoInputError as exc:
                assert "\n" not in str(exc) and f"({ego.min_radius_m:.2f} m)" in str(exc)
                refused += 1
                continue
            sections = split_at_cusps(path)
            assert len(sections) == 1 and not sections[0].reverse, route
            assert _largest_turn_rad(path.points) < math.radians(30.0), route
            assert _radii_m(path.points).min() >= 0.99 * MIN_RADIUS_SHARE * ego.min_radius_m
    # The city has junction paths a vertex of which turns by more than 90°: a rule that read
    # such a vertex as a cusp would have split them. Measured: 11,528 pairs, 429 with such a
    # vertex; 867 refused (1,496 with every kink rounded by an arc tangent to both pieces, all
    # inside it: 955 of them at a kink of an edge's own polyline, most a 90° vertex that a
    # 3.2 m lane leaves 1.69 m for; swung out, up to 4.78 m where its pieces are 15 m long).
    assert pairs > 8000 and sharp > 100 and refused < 0.15 * pairs, (pairs, sharp, refused)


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
    run_file = tmp_path / "turnaround.yaml"
    run_file.write_text(
        "scenario:\n  type: sumo\n"
        f"  net_file: {luxembourg_folder() / 'luxembourg.net.xml'}\n"
        "  route_edges: ['--30254#0', '-30254#0']\n"  # a dead end's turnaround
    )
    done = subprocess.run(
        [str(EXE), "run", str(run_file)], capture_output=True, text=True, timeout=300
    )
    assert done.returncode == 2, done.stderr
    (line,) = done.stderr.strip().splitlines()
    assert "junction '-13852'" in line and "radius of 0.56 m" in line and "(3.95 m)" in line


# Three short routes through the city's sharpest junction turns the default ego can make
# (the turn's internal lanes bend on 2.3-3.3 m): each one episode of pure_pursuit at the
# road's speed, in the city's traffic, in one fresh interpreter (libsumo runs one simulation
# per process). Prints one JSON line per route, with the front bumper's farthest distance from
# the lanes' line and the largest lane offset on each lane the front was on.
SHARP_ROUTES = [["--32820#4", "-32640#0"], ["--30586#8", "-32094#0"], ["-31898#1", "--31030#1"]]
SLICE = """
import json, sys
from pathlib import Path
import numpy as np
from localmotion.backends.sumo import SumoBackend, SumoScenario
from localmotion.backends.sumo.network import build_reference, load_net
from localmotion.plugins import controllers
from localmotion.run import run_episode

folder = Path(sys.argv[1])
net = load_net(folder / "luxembourg.net.xml")
entry = controllers().get("pure_pursuit")
for route in json.loads(sys.argv[2]):
    scenario = SumoScenario(
        net_file=folder / "luxembourg.net.xml", routes_files=[folder / "luxembourg.rou.xml"],
        route_edges=route, depart_time_s=60, time_limit_s=120)
    config = entry.config(target_speed_mps=scenario.cruise_speed_mps(), lookahead_m=2.5,
                          lookahead_gain_s=0.35, max_lookahead_m=12.0)
    backend = SumoBackend()
    result = run_episode(backend, scenario, entry.cls(config))
    lanes = build_reference(net, route, "best", 0.0).path  # the lanes' line as chained
    cols = result.log.columns()
    ahead = scenario.ego.bumper_ahead_m  # the front bumper: SUMO's reference point
    fx = cols["x_m"] + ahead * np.cos(cols["yaw_rad"])
    fy = cols["y_m"] + ahead * np.sin(cols["yaw_rad"])
    off = max(lanes.project(x, y).distance_m for x, y in zip(fx, fy))
    on_lane = {}
    for s_m, lane_off in zip(cols["progress_m"], result.log.extras["lane_offset_m"]):
        lane = backend.reference.lane_at(s_m + ahead)
        on_lane[lane] = max(on_lane.get(lane, 0.0), abs(lane_off))
    print(json.dumps({"route": route, "status": result.status.value,
                      "collisions": result.metrics["collisions"], "front_off_m": off,
                      "lane_offset_m": result.metrics["max_abs_lane_offset_m"],
                      "on_lane_m": on_lane}))
"""


def _drive(routes: list[list[str]]) -> list[dict]:
    """`SLICE`'s line for each of `routes`, driven in a fresh interpreter."""
    results = city_episodes(SLICE, routes)
    assert [r["route"] for r in results] == routes
    return results


def test_the_sharpest_city_turns_are_driven_within_their_lanes() -> None:
    results = _drive(SHARP_ROUTES)
    for r in results:
        assert (r["status"], r["collisions"]) == ("goal", 0), r
        # The front bumper (SUMO's reference point) from the lanes' line: measured 0.44-0.77 m
        # (1.08 m on the first route with the rear axle tracking the rounded lanes, its front
        # swinging out); the front's line moves at most 0.7 m off the lanes on these 3.2 m lanes.
        assert r["front_off_m"] < 0.8, r


def test_a_fresh_clone_is_told_how_to_build_the_city(tmp_path) -> None:
    # The scenario folder as a clone has it: the build script, the scenario file, no network.
    import shutil

    scenarios = Path(__file__).resolve().parents[2] / "sumo_scenarios"
    folder = tmp_path / "sumo_scenarios" / "luxembourg"
    folder.mkdir(parents=True)
    shutil.copy(scenarios / "build.py", folder.parent)
    shutil.copy(scenarios / "luxembourg" / "luxembourg.yaml", folder)
    done = subprocess.run(
        [str(EXE), "run", "sumo_scenarios/luxembourg/luxembourg.yaml"],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=tmp_path,
    )
    assert done.returncode == 2, done.stderr
    (line,) = done.stderr.strip().splitlines()
    hint = "does not exist; build the scenario first: python sumo_scenarios/build.py luxembourg"
    assert line.endswith(hint), line


def test_a_lane_kink_tighter_than_the_front_turns_is_slowed_for_swung_out_and_kept_in_lane() -> (
    None
):
    # `--30832#0`'s polyline turns by 69° at one vertex (the front turns on 5.34 m at best).
    # Driven at the lane's 13.89 m/s, SUMO's lateral offset of the front reached 1.19 m there
    # (pure_pursuit's lookahead cut the bend at 13 m/s); slowed to the bend's turn speed
    # (√(5.5 m/s² × R), netconvert's rule: 5.6 m/s), 0.95 m, its rounded line bending on 3.24 m
    # all inside the kink, 0.57 m off the lane's line; swung out (on 4.83 m, 0.43 m off either
    # side), 0.69 m: within the 0.8 m the generated networks' junction turns are held to.
    (r,) = _drive([["--30832#1", "--30832#0"]])
    assert (r["status"], r["collisions"]) == ("goal", 0), r
    assert r["on_lane_m"]["--30832#0_0"] < 0.8, r
    assert r["lane_offset_m"] < 1.0, r  # the route's largest: junction -26830's turn, 0.90 m


# Runs in a fresh interpreter: the ego at 13.89 m/s on a straight through a junction whose
# right turn, from the same lane, SUMO's junction logic counts as a foe of the straight (as on
# 7,072 lane pairs of this network); a car 40 m ahead of it at the same speed turns right there.
TURNING_OFF = """
import json, sys
from pathlib import Path
import numpy as np
from localmotion.backends.sumo import SumoBackend, SumoScenario
from localmotion.interfaces import StopReason
from localmotion.plugins import controllers
from localmotion.run import run_episode

class TurningOff(SumoBackend):
    def reset(self, scenario, seed):
        obs = super().reset(scenario, seed)
        self.simulation.route.add("turn", ["--30270#3", "--31900#2"])
        self.simulation.vehicle.add("lead", "turn", depart="now", departPos="40",
                                    departSpeed="13.89")
        return obs

folder, (route,) = Path(sys.argv[1]), json.loads(sys.argv[2])
entry = controllers().get("pure_pursuit")
scenario = SumoScenario(net_file=folder / "luxembourg.net.xml", route_edges=route,
                        depart_speed_mps=13.89, time_limit_s=60)
result = run_episode(TurningOff(), scenario, entry.cls(entry.config(target_speed_mps=13.89)))
reasons = result.log.columns()["stop_reason"]
print(json.dumps({"status": result.status.value, "collisions": result.metrics["collisions"],
                  "hard_brakes": result.metrics["hard_brakes"],
                  "crossing_ticks": int(np.sum(reasons == StopReason.CROSSING.code))}))
"""


def test_a_car_turning_off_ahead_is_followed_not_stopped_for() -> None:
    (r,) = city_episodes(TURNING_OFF, [["--30270#3", "--30270#2"]])
    assert (r["status"], r["collisions"]) == ("goal", 0), r
    # Before, once SUMO no longer gave it as the ego's leader, the car on its turn, still in
    # the way, was a standing obstacle (`crossing` stop points) and the ego braked at 5.2 m/s²
    # (measured); now it is a leader at its speed along the path: 3.6 m/s² at most, where
    # SUMO's driver brakes at 1.2.
    assert (r["hard_brakes"], r["crossing_ticks"]) == (0, 0), r
