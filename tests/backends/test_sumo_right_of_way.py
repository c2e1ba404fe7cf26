"""Lights and routes as SUMO's drivers see them, on networks built here with fixed seeds.

A 4×4 grid with guessed traffic lights and a random network with guessed lights
(`netgenerate`), dense `randomTrips.py` traffic, ego routes drawn from seeds. A probe reads
SUMO's signal state at the ego's connection before each step and, when the ego's front crosses
that stop line during the step, counts a red pass; it also compares SUMO's route for the ego
with the route it was given, every step. libsumo runs one simulation per process, so each
network's episodes run in a fresh interpreter.
"""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

pytest.importorskip("libsumo")
from tests.backends.sumo_tools import BIN, CONTROLLERS, FOLLOWER_NEED, TIMEOUT_S, random_traffic

LIGHTS = ["--tls.guess", "true", "--tls.guess.threshold", "40"]
# Network -> (netgenerate options, {route seed: drivers}, seconds between trips, the ego's
# departure [s], the episodes' time limit [s]); a driver is a controller or SUMO's own ("sumo").
# With `keepRoute=2` SUMO rebuilt the ego's route on grid routes 4 and 9 and random-network
# route 5, and the ego crossed on red on grid route 9; on the two-lane network it changed lanes
# into the side of a car on route 5; on the spider, route 1, a left turn waiting at its internal
# junction drove into the ego's way (all measured before the fixes). Two-lane route 5's time
# limit is a cap that lets SUMO's driver (226 s) and the ego finish.
NETWORKS = {
    "grid": (["--grid", "--grid.number", "4", "--grid.length", "120", *LIGHTS],
             {4: ("pure_pursuit", "regulated_pure_pursuit"), 9: CONTROLLERS}, "0.6", 60, 200),
    "rand": (["--rand", "--seed", "11", "--rand.iterations", "40", *LIGHTS],
             {5: ("stanley", "pure_pursuit")}, "0.6", 60, 200),
    "two_lanes": (["--rand", "--seed", "12", "--rand.iterations", "40", "-L", "2", *LIGHTS],
                  {5: ("sumo", "pure_pursuit")}, "0.5", 100, 400),
    "spider": (["--spider", "--spider.arm-number", "5", "--spider.circle-number", "3",
                "--spider.space-radius", "80"], {1: ("pure_pursuit", "stanley")}, "0.6", 60, 200),
}

# Runs in a fresh interpreter; prints one JSON line per episode.
EPISODES = """
import json, sys
from pathlib import Path
from localmotion.backends.sumo import SumoBackend, SumoScenario
from localmotion.geometry import ProgressTracker
from localmotion.plugins import controllers
from localmotion.run import run_episode

net_file, routes, plan = Path(sys.argv[1]), Path(sys.argv[2]), json.loads(sys.argv[3])
depart_s, limit_s = float(sys.argv[4]), float(sys.argv[5])

class Probe(SumoBackend):
    def reset(self, scenario, seed):
        obs = super().reset(scenario, seed)
        self.given = tuple(self.simulation.vehicle.getRoute(scenario.ego_vehicle_id))
        self.front = ProgressTracker(self.reference.path)
        self.front_m = self.front.update(*self._front(obs.state)).s_m
        self.changed = self.light_crossings = 0
        self.red_passes, self.follower_need = [], 0.0
        return obs

    def _front(self, state):
        return state.pose.to_world(self._sc.ego.bumper_ahead_m, 0.0)

    def step(self, command):
        sim, ego = self.simulation, self._sc.ego_vehicle_id
        lights = [(c, sim.trafficlight.getRedYellowGreenState(c.tls_id)[c.tls_index])
                  for c in self.reference.crossings if c.tls_id]
        obs = super().step(command)
        if obs.status is None:
            self.changed += tuple(sim.vehicle.getRoute(ego)) != self.given
            before_m, self.front_m = self.front_m, self.front.update(*self._front(obs.state)).s_m
            for crossing, state in lights:
                if before_m < crossing.start_s_m <= self.front_m:
                    self.light_crossings += 1
                    if state in "ru":
                        self.red_passes.append([crossing.tls_id, obs.state.speed_mps])
            self.follower_need = max(self.follower_need, follower_need(sim.vehicle, ego))
        return obs

for seed, names in plan:
    drawn = {"min_length_m": 300.0, "max_length_m": 900.0, "seed": seed}
    scenario = SumoScenario(net_file=net_file, routes_files=[routes], random_route=drawn,
                            depart_time_s=depart_s, time_limit_s=limit_s).for_episode(0)
    for name in names:
        driver = "sumo" if name == "sumo" else "controller"
        entry = controllers().get("pure_pursuit" if name == "sumo" else name)
        backend = Probe()
        result = run_episode(backend, scenario.model_copy(update={"ego_driver": driver}),
                             entry.cls(entry.config(target_speed_mps=13.89)))
        print(json.dumps({
            "route": seed, "controller": name, "status": result.status.value,
            "time_s": result.metrics["duration_s"], "follower_need": backend.follower_need,
            "collisions": result.metrics["collisions"], "route_changes": backend.changed,
            "light_crossings": backend.light_crossings, "red_passes": backend.red_passes,
            "red_light_stops": result.metrics["red_light_stops"],
        }))
"""


def _episodes(name: str, folder: Path) -> list[dict]:
    net, routes = random_traffic(folder, name, NETWORKS[name][0], float(NETWORKS[name][2]), 500)
    plan = json.dumps(list(NETWORKS[name][1].items()))
    done = subprocess.run(
        [sys.executable, "-c", FOLLOWER_NEED + textwrap.dedent(EPISODES), str(net), str(routes),
         plan, str(NETWORKS[name][3]), str(NETWORKS[name][4])],
        capture_output=True, text=True, timeout=TIMEOUT_S,
    )
    assert done.returncode == 0, done.stderr
    return [json.loads(line) for line in done.stdout.splitlines() if line.startswith("{")]


@pytest.fixture(scope="module")
def probed(tmp_path_factory: pytest.TempPathFactory) -> dict[str, list[dict]]:
    """Every planned episode on every network, two networks at once."""
    folder = tmp_path_factory.mktemp("lights")
    with ThreadPoolExecutor(max_workers=2) as pool:
        return dict(zip(NETWORKS, pool.map(lambda n: _episodes(n, folder), NETWORKS),
                        strict=True))


@pytest.mark.parametrize("network", list(NETWORKS))
def test_sumo_keeps_the_ego_route(probed: dict[str, list[dict]], network: str) -> None:
    episodes = probed[network]
    assert len(episodes) == sum(len(names) for names in NETWORKS[network][1].values())
    for episode in episodes:
        assert episode["route_changes"] == 0, episode


# Two-lane route 5 changes lanes twice into traffic: on edge 20 into a stream passing at 12 m/s,
# on edge 32 into a crawling queue. It was drawn again (its first draw holds a turn the ego
# cannot make); the new one ended in a collision: the ego changed lanes at 1.7 m/s in front of
# a car coming from behind on the target lane at 11.1 m/s. With a hold for such a car it was
# not hit, but it timed out (completion 0.55 at 200 s, 0.71 at 600 s): it held half-way into
# the queue on lane 32_1, which never left it a gap, as SUMO's drivers do not see a moveToXY
# ego's wish to change lanes. SUMO's own driver arrives after 226 s on this route.
@pytest.mark.parametrize("network", ["two_lanes", "spider"])
def test_reaches_the_goal_without_collision(probed: dict[str, list[dict]], network: str) -> None:
    episodes = probed[network]
    sumo = {e["route"]: e for e in episodes if e["controller"] == "sumo"}
    for episode in episodes:
        assert (episode["status"], episode["collisions"]) == ("goal", 0), episode
        if episode["route"] in sumo:  # measured: 231.5 s against SUMO's driver's 226.4 s
            assert episode["time_s"] <= 1.5 * sumo[episode["route"]]["time_s"], episode


def test_a_lane_change_never_makes_the_car_behind_brake_beyond_its_decel(
    probed: dict[str, list[dict]],
) -> None:
    for episode in probed["two_lanes"]:  # measured: 0.59 for the ego, 0.49 for SUMO's driver
        assert episode["follower_need"] <= 1.0, episode


@pytest.mark.parametrize("network", ["grid", "rand"])
def test_no_red_passes_at_any_stop_line(probed: dict[str, list[dict]], network: str) -> None:
    episodes = probed[network]
    assert sum(e["light_crossings"] for e in episodes) >= 2 * len(episodes)  # lights on the way
    for episode in episodes:
        assert (episode["red_passes"], episode["collisions"]) == ([], 0), episode
    if network == "grid":
        assert any(e["red_light_stops"] for e in episodes)  # and some waited at a red


# A junction where the ego's road (west to east) has priority over the crossing one.
NODES = """<nodes>
  <node id="c" x="0" y="0" type="priority"/>
  <node id="w" x="-200" y="0"/> <node id="e" x="200" y="0"/>
  <node id="s" x="0" y="-200"/> <node id="n" x="0" y="200"/>
</nodes>"""
EDGES = """<edges>
  <edge id="wc" from="w" to="c" priority="2" numLanes="1" speed="13.89"/>
  <edge id="ce" from="c" to="e" priority="2" numLanes="1" speed="13.89"/>
  <edge id="sc" from="s" to="c" priority="1" numLanes="1" speed="13.89"/>
  <edge id="cn" from="c" to="n" priority="1" numLanes="1" speed="13.89"/>
</edges>"""
# Runs in a fresh interpreter: a car crosses against the ego's priority, stands inside the
# junction across the ego's way from 5 s to 40 s, then leaves; every controller in turn.
BLOCKED = """
import json, sys
from pathlib import Path
import numpy as np
from localmotion.backends.sumo import SumoBackend, SumoScenario
from localmotion.plugins import controllers
from localmotion.run import run_episode

net_file, names = Path(sys.argv[1]), sys.argv[2].split(",")
STOP_AT_M, RELEASE_S = 7.0, 40.0

class Blocked(SumoBackend):  # a car crosses against the ego's priority, stands in the junction
    def reset(self, scenario, seed):
        obs = super().reset(scenario, seed)
        self.simulation.route.add("across", ["sc", "cn"])
        self.simulation.vehicle.add("blocker", "across", departPos="150", departSpeed="10")
        self.phase = "coming"
        return obs

    def step(self, command):
        v, now = self.simulation.vehicle, self.simulation.simulation.getTime()
        if self.phase == "coming" and "blocker" in v.getIDList():
            v.setSpeedMode("blocker", 0)  # ignores the ego's right of way
            v.setSpeed("blocker", 10.0)
            self.phase = "crossing"
        if self.phase == "crossing" and v.getLaneID("blocker").startswith(":c"):
            if v.getLanePosition("blocker") >= STOP_AT_M:
                v.setSpeed("blocker", 0.0)
                self.phase, self.stood_at = "standing", now
        if self.phase == "standing" and now >= RELEASE_S:
            v.setSpeed("blocker", 10.0)
            self.phase = "gone"
        return super().step(command)

for name in names:
    entry = controllers().get(name)
    scenario = SumoScenario(net_file=net_file, route_edges=["wc", "ce"], time_limit_s=90)
    backend = Blocked()
    result = run_episode(backend, scenario, entry.cls(entry.config(target_speed_mps=13.89)))
    cols = result.log.columns()
    print(json.dumps({
        "controller": name, "status": result.status.value,
        "collisions": result.metrics["collisions"], "stood_at_s": backend.stood_at,
        "min_speed_mps": float(np.min(cols["speed_mps"][cols["time_s"] > backend.stood_at])),
    }))
"""


def plain_network(folder: Path, nodes: str, edges: str, connections: str = "",
                  *options: str) -> Path:
    """The network netconvert builds in `folder` from plain XML (`--no-turnarounds` and
    `options` given)."""
    files = {"n": ("x.nod.xml", nodes), "e": ("x.edg.xml", edges), "x": ("x.con.xml", connections)}
    args = []
    for flag, (name, text) in files.items():
        if text:
            (folder / name).write_text(text)
            args += [f"-{flag}", name]
    net = folder / "x.net.xml"
    subprocess.run([str(BIN / "netconvert"), *args, "-o", str(net), "--no-turnarounds", "true",
                    *options], check=True, capture_output=True, timeout=TIMEOUT_S, cwd=folder)
    return net


def test_a_car_standing_inside_the_junction_is_never_hit(tmp_path: Path) -> None:
    net = plain_network(tmp_path, NODES, EDGES)
    done = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(BLOCKED), str(net), ",".join(CONTROLLERS)],
        capture_output=True, text=True, timeout=TIMEOUT_S,
    )
    assert done.returncode == 0, done.stderr
    results = [json.loads(line) for line in done.stdout.splitlines() if line.startswith("{")]
    assert [r["controller"] for r in results] == list(CONTROLLERS)
    for r in results:
        # Before: the ego did not see it (standing on another connection's internal lane,
        # slower than a vehicle that moves) and hit it at 13.8 m/s.
        assert (r["status"], r["collisions"]) == ("goal", 0), r
        assert r["min_speed_mps"] < 0.1, r  # it waited for the car to leave


# Two lanes west of the junction, one east of it: only the left lane goes on, so the ego,
# departing on the right lane, changes lanes on edge "a" (0.2–0.8 of its 300 m).
MERGE_NODES = """<nodes>
  <node id="w" x="0" y="0"/> <node id="m" x="300" y="0" type="priority"/>
  <node id="e" x="500" y="0"/>
</nodes>"""
MERGE_EDGES = """<edges>
  <edge id="a" from="w" to="m" numLanes="2" speed="13.89"/>
  <edge id="b" from="m" to="e" numLanes="1" speed="13.89"/>
</edges>"""
MERGE_CONNECTIONS = """<connections>
  <connection from="a" to="b" fromLane="1" toLane="0"/>
</connections>"""
# Runs in a fresh interpreter: the ego changes lanes at 5 m/s; on the lane it changes to, a car
# departs 8 s later 20 m from the start, too near and too fast to stay behind it (it is let
# pass), and one 20 s later at the start, both at 13.89 m/s (which, before the hold, hit it
# mid-change); the second can stay behind it and is asked to.
FROM_BEHIND = """
import json, sys
from pathlib import Path
import numpy as np
from localmotion.backends.sumo import SumoBackend, SumoScenario
from localmotion.interfaces import StopReason
from localmotion.plugins import controllers
from localmotion.run import run_episode

class FromBehind(SumoBackend):
    def reset(self, scenario, seed):
        obs = super().reset(scenario, seed)
        self.simulation.route.add("behind", ["a", "b"])
        for car, depart, pos in (("near", "8", "20"), ("far", "20", "0")):
            self.simulation.vehicle.add(car, "behind", depart=depart, departLane="1",
                                        departPos=pos, departSpeed="13.89")
        self.need, self.far_mps = 0.0, 13.89
        return obs

    def step(self, command):
        obs = super().step(command)
        vehicle = self.simulation.vehicle
        if obs.status is None:
            self.need = max(self.need, follower_need(vehicle, self._sc.ego_vehicle_id))
            if "far" in vehicle.getIDList():
                self.far_mps = min(self.far_mps, vehicle.getSpeed("far"))
        return obs

entry = controllers().get("pure_pursuit")
scenario = SumoScenario(net_file=Path(sys.argv[1]), route_edges=["a", "b"], depart_lane=0,
                        time_limit_s=120)
backend = FromBehind()
result = run_episode(backend, scenario, entry.cls(entry.config(target_speed_mps=5.0)))
reasons = result.log.columns()["stop_reason"]
print(json.dumps({
    "status": result.status.value, "collisions": result.metrics["collisions"],
    "held_ticks": int(np.sum(reasons == StopReason.LANE_CHANGE.code)),
    "follower_need": backend.need, "far_min_mps": backend.far_mps,
}))
"""


def test_a_lane_change_waits_for_a_car_coming_from_behind(tmp_path: Path) -> None:
    net = plain_network(tmp_path, MERGE_NODES, MERGE_EDGES, MERGE_CONNECTIONS)
    done = subprocess.run(
        [sys.executable, "-c", FOLLOWER_NEED + textwrap.dedent(FROM_BEHIND), str(net)],
        capture_output=True, text=True, timeout=TIMEOUT_S,
    )
    assert done.returncode == 0, done.stderr
    result = json.loads(done.stdout.splitlines()[-1])
    # Before: it changed lanes blind to the car behind and was hit (status `collision`).
    assert (result["status"], result["collisions"]) == ("goal", 0), result
    assert result["held_ticks"] > 0, result  # it let the near car pass, and the log says why
    assert result["far_min_mps"] < 5.5, result  # the far one fell in behind it (measured 1.48)
    assert result["follower_need"] <= 1.0, result  # within the decel of the car behind


# What the scripts below that run an episode in a fresh interpreter start with.
EPISODE_SCRIPT = """
import json, sys
from pathlib import Path
from localmotion.backends.sumo import SumoBackend, SumoScenario
from localmotion.plugins import controllers
from localmotion.run import run_episode
"""
# A side road joins the ego's road at 45° from the right, 300 m from the ego's start.
CUT_IN_NODES = """<nodes>
  <node id="w" x="0" y="0"/> <node id="m" x="300" y="0" type="priority"/>
  <node id="e" x="600" y="0"/> <node id="s" x="200" y="-100"/>
</nodes>"""
CUT_IN_EDGES = """<edges>
  <edge id="a" from="w" to="m" speed="13.89" priority="2"/>
  <edge id="side" from="s" to="m" speed="13.89" priority="1"/>
  <edge id="b" from="m" to="e" speed="13.89" priority="2"/>
</edges>"""
# Runs in a fresh interpreter: the ego departs at 13.89 m/s; a car from the side road, at
# 7 m/s, enters the ego's road ahead of it (it does not give way: speed mode 55), at departure
# `t` [s] from 100 m along the side road; the ego, then SUMO's driver in its place, for each t.
CUT_IN = EPISODE_SCRIPT + """
import numpy as np

class CutIn(SumoBackend):
    def __init__(self, depart_s):
        super().__init__()
        self.depart_s = depart_s

    def reset(self, scenario, seed):
        obs = super().reset(scenario, seed)
        vehicle = self.simulation.vehicle
        self.simulation.route.add("in", ["side", "b"])
        vehicle.add("cut", "in", depart=str(self.depart_s), departPos="100", departSpeed="7")
        vehicle.setSpeedMode("cut", 55)
        vehicle.setMaxSpeed("cut", 7.0)
        return obs

entry = controllers().get("pure_pursuit")
for depart_s in (12.5, 13.0, 13.5):
    for driver in ("controller", "sumo"):
        scenario = SumoScenario(net_file=Path(sys.argv[1]), route_edges=["a", "b"],
                                depart_speed_mps=13.89, time_limit_s=120, ego_driver=driver)
        result = run_episode(CutIn(depart_s), scenario,
                             entry.cls(entry.config(target_speed_mps=13.89)))
        cols = result.log.columns()
        decel = -np.diff(cols["speed_mps"]) / np.diff(cols["time_s"])
        print(json.dumps({"depart_s": depart_s, "driver": driver, "status": result.status.value,
                          "collisions": result.metrics["collisions"],
                          "hard_brakes": result.metrics["hard_brakes"],
                          "max_decel_mps2": float(decel.max())}))
"""


def test_a_car_entering_ahead_from_a_side_road_is_followed_not_stopped_for(
    tmp_path: Path,
) -> None:
    """It is SUMO's leader of the ego while still on its junction lane, which merges into the
    ego's next lane, so it is followed at its speed, as SUMO's driver follows it."""
    net = plain_network(tmp_path, CUT_IN_NODES, CUT_IN_EDGES)
    done = subprocess.run([sys.executable, "-c", textwrap.dedent(CUT_IN), str(net)],
                          capture_output=True, text=True, timeout=TIMEOUT_S)
    assert done.returncode == 0, done.stderr
    runs = [json.loads(line) for line in done.stdout.splitlines() if line.startswith("{")]
    assert len(runs) == 6
    sumo = {r["depart_s"]: r for r in runs if r["driver"] == "sumo"}
    for r in (r for r in runs if r["driver"] == "controller"):
        assert (r["status"], r["collisions"], r["hard_brakes"]) == ("goal", 0, 0), r
        # Before, it stopped for the car as for one standing where its way met the ego's
        # (a `crossing` stop point) and braked at 2.73, 4.19 and 5.97 m/s²; now 1.55, 1.52
        # and 3.85, where SUMO's driver brakes at 2.5, 2.5 and 3.61 (measured).
        assert r["max_decel_mps2"] <= sumo[r["depart_s"]]["max_decel_mps2"] + 0.5, (r, sumo)


# A crossroads with a sidewalk along each road and a pedestrian crossing over each of its
# four roads: the crossings and the walking areas between them lead round the junction.
CROSSWALK_NODES = """<nodes>
  <node id="w" x="0" y="0"/> <node id="m" x="200" y="0" type="priority"/>
  <node id="e" x="400" y="0"/> <node id="n" x="200" y="200"/> <node id="s" x="200" y="-200"/>
</nodes>"""
CROSSWALK_EDGES = """<edges>
  <edge id="a" from="w" to="m" speed="13.89" priority="2"/>
  <edge id="b" from="m" to="e" speed="13.89" priority="2"/>
  <edge id="up" from="m" to="n" speed="13.89" priority="1"/>
  <edge id="down" from="s" to="m" speed="13.89" priority="1"/>
</edges>"""
CROSSWALK_CONNECTIONS = """<connections>
  <crossing node="m" edges="a"/> <crossing node="m" edges="b"/>
  <crossing node="m" edges="up"/> <crossing node="m" edges="down"/>
</connections>"""
# Runs in a fresh interpreter: the ego drives straight over the crossroads.
OVER_CROSSWALKS = EPISODE_SCRIPT + """

entry = controllers().get("pure_pursuit")
scenario = SumoScenario(net_file=Path(sys.argv[1]), route_edges=["a", "b"], time_limit_s=60)
result = run_episode(SumoBackend(), scenario, entry.cls(entry.config(target_speed_mps=13.89)))
print(json.dumps({"status": result.status.value, "collisions": result.metrics["collisions"]}))
"""


def test_a_junction_with_pedestrian_crossings_is_driven_through(tmp_path: Path) -> None:
    """The crossings' lanes are foes of the ego's way through the junction, and each leads
    to a walking area that leads to the next crossing; the ego's look at the lanes through the
    junction must not follow them round for ever. Before (a user's town with sidewalks, Bad
    Hersfeld; 3,192 such lanes), the first step never ended: 9.8 GB after 4 min."""
    net = plain_network(tmp_path, CROSSWALK_NODES, CROSSWALK_EDGES, CROSSWALK_CONNECTIONS,
                        "--sidewalks.guess", "true")
    assert net.read_text().count('function="crossing"') == 4
    done = subprocess.run([sys.executable, "-c", textwrap.dedent(OVER_CROSSWALKS), str(net)],
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout.splitlines()[-1]) == {"status": "goal", "collisions": 0}


# The same crossroads with zebra crossings: walkers have priority over the cars.
ZEBRA_CONNECTIONS = CROSSWALK_CONNECTIONS.replace('"/>', '" priority="true"/>')
# Runs in a fresh interpreter: the ego drives straight over the crossroads while a walker
# goes from the sidewalk of "up" to that of "down", over the zebra crossing "b" leaves by
# (departing at 10.5 s, 5 m from the junction); the nearest the ego's body (its rectangle)
# comes to the walker's position; the ego, then SUMO's driver in its place.
ZEBRA = EPISODE_SCRIPT + """
import math
import numpy as np

class Walker(SumoBackend):
    def reset(self, scenario, seed):
        obs = super().reset(scenario, seed)
        self.simulation.person.add("walker", "up", 5.0, depart=10.5)
        self.simulation.person.appendWalkingStage("walker", ["up", "down"], arrivalPos=20.0)
        self.nearest_m = math.inf
        return obs

    def step(self, command):
        obs = super().step(command)
        sim, ego = self.simulation, self._sc.ego_vehicle_id
        if "walker" in sim.person.getIDList() and ego in sim.vehicle.getIDList():
            front = np.array(sim.vehicle.getPosition(ego))
            yaw = math.radians(90.0 - sim.vehicle.getAngle(ego))
            along = np.array([math.cos(yaw), math.sin(yaw)])
            rel = np.array(sim.person.getPosition("walker")) - front
            ahead = min(max(float(rel @ along), -sim.vehicle.getLength(ego)), 0.0)
            off = float(np.linalg.norm(rel - ahead * along)) - 0.5 * sim.vehicle.getWidth(ego)
            self.nearest_m = min(self.nearest_m, off)
        return obs

entry = controllers().get("pure_pursuit")
for driver in ("controller", "sumo"):
    scenario = SumoScenario(net_file=Path(sys.argv[1]), route_edges=["a", "b"], time_limit_s=60,
                            ego_driver=driver)
    backend = Walker()
    result = run_episode(backend, scenario, entry.cls(entry.config(target_speed_mps=13.89)))
    print(json.dumps({"driver": driver, "status": result.status.value,
                      "collisions": result.metrics["collisions"],
                      "nearest_m": backend.nearest_m}))
"""


def test_the_ego_gives_way_to_a_walker_on_a_zebra_crossing(tmp_path: Path) -> None:
    """Before, the ego saw vehicles only, drove on over the crossing and hit the walker at
    17.3 s (SUMO's `collision`), where SUMO's driver waited 1.88 m from them."""
    net = plain_network(tmp_path, CROSSWALK_NODES, CROSSWALK_EDGES, ZEBRA_CONNECTIONS,
                        "--sidewalks.guess", "true")
    assert net.read_text().count('function="crossing"') == 4
    done = subprocess.run([sys.executable, "-c", textwrap.dedent(ZEBRA), str(net)],
                          capture_output=True, text=True, timeout=TIMEOUT_S)
    assert done.returncode == 0, done.stderr
    ego, sumo = (json.loads(line) for line in done.stdout.splitlines() if line.startswith("{"))
    assert (sumo["status"], sumo["collisions"]) == ("goal", 0), sumo
    assert (ego["status"], ego["collisions"]) == ("goal", 0), ego
    # It waited before the crossing while the walker was on it or stepping onto it (measured:
    # 2.1 m from them at the nearest).
    assert ego["nearest_m"] >= 1.0, ego


# A street of two bidirectional edges ("a" east, "b" west, `bidi`): each lane shares its
# space with the other edge's lane on the same side of the centre line.
BIDI_NODES = """<nodes>
  <node id="w" x="0" y="0"/> <node id="m" x="150" y="0"/> <node id="e" x="400" y="0"/>
</nodes>"""
BIDI_EDGES = """<edges>
  <edge id="in" from="w" to="m" speed="13.89"/>
  <edge id="a" from="m" to="e" speed="13.89" numLanes="2" spreadType="center" bidi="b"/>
  <edge id="b" from="e" to="m" speed="13.89" numLanes="2" spreadType="center"/>
  <edge id="out" from="m" to="w" speed="13.89"/>
</edges>"""
# Runs in a fresh interpreter: the ego drives east on lane a_0; a car halted on b_1 (the same
# space) faces it 100 m before the street's end.
ONCOMING = EPISODE_SCRIPT + """

class Halted(SumoBackend):
    def reset(self, scenario, seed):
        obs = super().reset(scenario, seed)
        vehicle = self.simulation.vehicle
        self.simulation.route.add("back", ["b", "out"])
        vehicle.add("halted", "back", depart="now", departLane="1", departPos="100",
                    departSpeed="0")
        vehicle.setSpeed("halted", 0.0)
        vehicle.setLaneChangeMode("halted", 0)
        return obs

entry = controllers().get("pure_pursuit")
scenario = SumoScenario(net_file=Path(sys.argv[1]), route_edges=["in", "a"], time_limit_s=40)
result = run_episode(Halted(), scenario, entry.cls(entry.config(target_speed_mps=13.89)))
print(json.dumps({"status": result.status.value, "collisions": result.metrics["collisions"],
                  "min_gap_m": result.metrics["min_gap_m"]}))
"""


def test_a_car_facing_the_ego_on_a_shared_lane_is_stopped_for_at_its_front(tmp_path: Path) -> None:
    """SUMO's `getLeader` gives it with the gap to its back, which faces away. Before (a
    user's street with a shared tram track, Dörpfeldstraße), the ego braked for a car 5 m
    farther off than it was and hit it head-on."""
    net = plain_network(tmp_path, BIDI_NODES, BIDI_EDGES)
    assert 'bidi="a"' in net.read_text()
    done = subprocess.run([sys.executable, "-c", textwrap.dedent(ONCOMING), str(net)],
                          capture_output=True, text=True, timeout=TIMEOUT_S)
    assert done.returncode == 0, done.stderr
    result = json.loads(done.stdout.splitlines()[-1])
    # It waits, the car standing in its way (measured: 2.50 m from its front; before, a
    # collision with 7.5 m believed left).
    assert (result["status"], result["collisions"]) == ("time_limit", 0), result
    assert result["min_gap_m"] >= 2.0, result


# A two-lane random network of priority junctions (no lights) and dense traffic; on route 1 the
# ego waits on a minor road at a junction of five major approaches. Before: it alternated
# `yield` and `crossing` stops there for 115 s (every car on a crossing internal lane held it,
# whatever its window), then stood 140 s at a lane change, and ended `time_limit` at 300 s at
# completion 0.56; SUMO's driver on the same route, departure and traffic arrived after 145 s.
STARVED = ["--rand", "--seed", "12", "--rand.iterations", "40", "-L", "2"]
# Runs in a fresh interpreter: SUMO's driver, then the controller, on the same route.
AGAINST_SUMO = """
import json, sys
from pathlib import Path
from localmotion.backends.sumo import SumoBackend, SumoScenario
from localmotion.plugins import controllers
from localmotion.run import run_episode

drawn = {"min_length_m": 300.0, "max_length_m": 900.0, "seed": 1}
scenario = SumoScenario(net_file=Path(sys.argv[1]), routes_files=[Path(sys.argv[2])],
                        random_route=drawn, depart_time_s=100, time_limit_s=300).for_episode(0)
entry = controllers().get("pure_pursuit")
for driver in ("sumo", "controller"):
    result = run_episode(SumoBackend(), scenario.model_copy(update={"ego_driver": driver}),
                         entry.cls(entry.config(target_speed_mps=13.89)))
    print(json.dumps({"driver": driver, "status": result.status.value,
                      "time_s": result.metrics["duration_s"],
                      "collisions": result.metrics["collisions"]}))
"""


def test_a_minor_road_in_dense_traffic_is_not_starved(tmp_path: Path) -> None:
    net, routes = random_traffic(tmp_path, "p", STARVED, period_s=1.0, end_s=600)
    done = subprocess.run([sys.executable, "-c", textwrap.dedent(AGAINST_SUMO), str(net),
                           str(routes)], capture_output=True, text=True, timeout=TIMEOUT_S)
    assert done.returncode == 0, done.stderr
    sumo, ego = (json.loads(line) for line in done.stdout.splitlines() if line.startswith("{"))
    assert sumo["status"] == "goal", sumo  # measured: 149.8 s
    assert (ego["status"], ego["collisions"]) == ("goal", 0), ego  # measured: 142.3 s
    assert ego["time_s"] <= 1.5 * sumo["time_s"], (ego, sumo)


# Runs in a fresh interpreter: the ego on the bundled ring with an impatient driver.
IMPATIENT = """
import sys
from pathlib import Path
import yaml
from localmotion.backends.sumo import SumoBackend, SumoScenario

file = Path(sys.argv[1])
data = yaml.safe_load(file.read_text())["scenario"]
data["driver"] = {"impatience": 0.4}
backend = SumoBackend()
backend.reset(SumoScenario.model_validate(data, context={"base_dir": file.parent}), 0)
print(backend.simulation.vehicle.getImpatience("ego"))
backend.close()
"""


def test_the_ego_driver_impatience_is_the_one_sumo_judges_by() -> None:
    ring = Path(__file__).parents[2] / "sumo_scenarios" / "ring" / "ring.yaml"
    done = subprocess.run([sys.executable, "-c", IMPATIENT, str(ring)],
                          capture_output=True, text=True, timeout=TIMEOUT_S)
    assert done.returncode == 0, done.stderr
    assert float(done.stdout.splitlines()[-1]) >= 0.4  # SUMO's own, growing with its wait
