"""The SUMO backend on real SUMO (libsumo): bundled scenarios, a user's own network, bad input.

libsumo runs one simulation per process, so every episode runs in its own process: the
`localmotion` command (as a user runs it) or a short Python script.
"""

from __future__ import annotations

import csv
import json
import math
import os
import shutil
import subprocess
import sys
import textwrap
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest
from pydantic import ValidationError

from localmotion.backends.sumo import SumoScenario
from localmotion.backends.sumo.errors import SumoInputError
from localmotion.backends.sumo.network import build_reference, load_net
from localmotion.backends.sumo.right_of_way import (
    Approach,
    Window,
    gives_way,
    holds_crossing,
    must_yield,
)
from localmotion.control.traffic import allowed_speed

ROOT = Path(__file__).resolve().parents[2]
SCENARIOS = ROOT / "sumo_scenarios"
EXE = Path(sys.executable).with_name("localmotion")
CONTROLLERS = (
    "pure_pursuit",
    "pure_pursuit_circle",
    "adaptive_pure_pursuit",
    "regulated_pure_pursuit",
    "stanley",
)  # every built-in: 25 bundled episodes
# Bundled scenario -> (road speed limit [m/s], share of it the ego must reach, bound on
# |SUMO lateral lane offset| [m]). On the motorway the ego is held up behind trucks (~23 m/s).
# The grid's bound is wider: in its 10 m-radius turns the front bumper (SUMO's reference
# point, 3.6 m ahead of the tracked rear axle) swings out by about 3.6²/(2·10) ≈ 0.65 m.
# The merge changes lanes, so the offset to the lane SUMO maps it to passes half a lane width.
BUNDLED = {
    "ring/ring": (13.89, 0.95, 0.5),
    "rural/rural": (16.67, 0.95, 0.5),
    "grid/grid": (13.89, 0.95, 1.0),
    "motorway/motorway": (27.78, 0.75, 0.5),
    "motorway/motorway_merge": (27.78, 0.9, 1.7),
}
TIMEOUT_S = 120


def lm(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    """Run the `localmotion` command."""
    env = {k: v for k, v in os.environ.items() if k != "LOCALMOTION_BLOCK_PLUGINS"}
    return subprocess.run(
        [str(EXE), *args], capture_output=True, text=True, cwd=cwd, timeout=TIMEOUT_S, env=env
    )


def python(script: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    """Run a Python script in a fresh interpreter (one libsumo simulation per process)."""
    return subprocess.run(
        [sys.executable, "-c", textwrap.dedent(script)],
        capture_output=True,
        text=True,
        cwd=cwd,
        timeout=TIMEOUT_S,
    )


def read_log(folder: Path) -> dict[str, np.ndarray]:
    with (folder / "log.csv").open() as handle:
        rows = list(csv.reader(handle))
    table = np.asarray(rows[1:], dtype=float)
    return {name: table[:, k] for k, name in enumerate(rows[0])}


def run_cli(scenario: Path, controller: str, out: Path, *sets: str) -> tuple[dict, dict]:
    """(metrics.json, log columns) of `localmotion run` on `scenario`."""
    args = ["run", str(scenario), "--controller", controller, "--out", str(out), "--no-plot"]
    for item in sets:
        args += ["--set", item]
    done = lm(*args, cwd=out.parent)
    assert done.returncode == 0, done.stderr + done.stdout
    return json.loads((out / "metrics.json").read_text()), read_log(out)


@pytest.fixture(scope="module")
def bundled(tmp_path_factory: pytest.TempPathFactory) -> dict[tuple[str, str], tuple[dict, dict]]:
    """Every bundled scenario with both pure-pursuit controllers, two processes at a time."""
    base = tmp_path_factory.mktemp("bundled")
    jobs = [(name, ctrl) for name in BUNDLED for ctrl in CONTROLLERS]
    with ThreadPoolExecutor(max_workers=2) as pool:
        results = pool.map(
            lambda job: run_cli(
                SCENARIOS / f"{job[0]}.yaml", job[1], base / f"{job[0].replace('/', '-')}-{job[1]}"
            ),
            jobs,
        )
        return dict(zip(jobs, results, strict=True))


# --- bundled scenarios ----------------------------------------------------------------------


@pytest.mark.parametrize("controller", CONTROLLERS)
@pytest.mark.parametrize("name", list(BUNDLED))
def test_bundled_scenario_reaches_route_end_without_collision(
    bundled: dict, name: str, controller: str
) -> None:
    info, log = bundled[name, controller]
    metrics = info["metrics"]
    limit_mps, share, offset_bound_m = BUNDLED[name]
    assert metrics["status"] == "goal", info["error"]
    assert metrics["collisions"] == 0
    assert not any(event in ("collision", "teleport", "off_lane") for _, event in info["events"])
    assert metrics["completion"] > 0.99
    offset = log["lane_offset_m"][np.isfinite(log["lane_offset_m"])]
    assert len(offset) == len(log["time_s"])  # SUMO placed the ego on a lane every tick
    assert np.max(np.abs(offset)) < offset_bound_m
    assert metrics["max_cross_track_m"] < 0.5
    # Driven at the road's limit where traffic allows, never above it.
    assert np.max(log["speed_mps"]) > share * limit_mps
    assert np.max(log["speed_mps"]) <= limit_mps + 0.01


def test_ring_and_rural_follow_a_slower_leader(bundled: dict) -> None:
    for name in ("ring/ring", "rural/rural"):
        _, log = bundled[name, "pure_pursuit"]
        gap = log["leader_gap_m"]
        assert np.nanmin(gap) > 2.0  # IDM's standstill gap s0 = 2.5 m, cut-ins included
        assert np.any(np.isfinite(gap) & (gap < 40.0))  # it did catch up with someone


RED_LIGHT = 0  # the log's stop_reason code of a red light


def test_grid_stops_for_a_red_light(bundled: dict) -> None:
    info, log = bundled["grid/grid", "pure_pursuit"]
    tls, gap = log["stop_distance_m"], log["leader_gap_m"]
    light_first = np.isnan(gap) | (gap > tls)
    red = log["stop_reason"] == RED_LIGHT
    at_red = (log["speed_mps"] < 0.05) & red & (tls < 3.0) & light_first
    assert at_red.sum() * 0.1 > 3.0  # waited more than 3 s at the stop line
    assert np.all(tls[at_red] > 0.0)  # before the line, not in the junction
    assert info["metrics"]["red_light_stops"] >= 1


def test_grid_stops_behind_a_stopped_leader(bundled: dict) -> None:
    _, log = bundled["grid/grid", "pure_pursuit"]
    tls, gap = log["stop_distance_m"], log["leader_gap_m"]
    leader_first = np.isfinite(gap) & (np.isnan(tls) | (gap < tls))
    queued = (log["speed_mps"] < 0.05) & (log["leader_speed_mps"] < 0.05) & leader_first
    assert queued.sum() * 0.1 > 3.0
    assert np.all((gap[queued] > 2.0) & (gap[queued] < 4.0))  # s0 = 2.5 m behind its bumper
    assert np.nanmin(gap) > 2.0


# --- a user's own network -------------------------------------------------------------------


def _connected_route(net_file: Path) -> list[str]:
    """A deterministic route of at least 3 edges and 250–600 m on a generated network."""
    net = load_net(net_file)
    edges = sorted((e for e in net.getEdges() if not e.isSpecial()), key=lambda e: e.getID())
    for start in edges:
        for goal in edges:
            path, _ = net.getShortestPath(start, goal)
            if path and len(path) >= 3 and 250.0 < sum(e.getLength() for e in path) < 600.0:
                return [e.getID() for e in path]
    raise AssertionError("no suitable route on the generated network")


@pytest.fixture(scope="module")
def user_net(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, list[str]]:
    """A random network made by netgenerate (fixed seed) in a user's folder, and a route."""
    folder = tmp_path_factory.mktemp("user")
    netgenerate = Path(sys.executable).with_name("netgenerate")
    done = subprocess.run(
        [
            str(netgenerate),
            "--rand",
            "--seed",
            "11",
            "--rand.iterations",
            "40",
            "--default.speed",
            "13.89",
            "--no-turnarounds",
            "true",
            "--default.junctions.radius",
            "6",
            "-o",
            "rand.net.xml",
        ],
        capture_output=True,
        text=True,
        cwd=folder,
        timeout=TIMEOUT_S,
    )
    assert done.returncode == 0, done.stderr
    return folder / "rand.net.xml", _connected_route(folder / "rand.net.xml")


CONTROLLER_YAML = """
controller:
  type: pure_pursuit
  target_speed_mps: 13.89
  lookahead_m: 2.5
  lookahead_gain_s: 0.35
  max_lookahead_m: 12.0
"""


def test_generated_network_runs_through_the_cli(
    user_net: tuple[Path, list[str]], tmp_path: Path
) -> None:
    net_file, route = user_net
    scenario = net_file.parent / "mine.yaml"
    edges = ", ".join(f'"{e}"' for e in route)
    scenario.write_text(
        f"scenario:\n  type: sumo\n  net_file: {net_file.name}\n  route_edges: [{edges}]\n"
        f"  time_limit_s: 120\n{CONTROLLER_YAML}"
    )
    # Run from another folder: the net file is found next to the scenario file.
    info, log = run_cli(scenario, "pure_pursuit", tmp_path / "out")
    assert info["metrics"]["status"] == "goal", info["error"]
    assert info["metrics"]["collisions"] == 0
    assert info["metrics"]["completion"] > 0.99
    assert np.all(np.isfinite(log["x_m"]))


def test_the_ego_stays_on_sumo_s_lanes_where_a_junction_splits_its_straight_lanes(
    tmp_path: Path,
) -> None:
    """A 3 x 3 two-lane grid re-imported with `netconvert --lefthand` gives the straight
    connections of each lane their own internal edge (lane 1 straight on through :B0_7 here,
    lane 0 through :B0_5). SUMO maps a moveToXY ego on its route only onto the first of them,
    so an ego crossing on lane 1 was off every lane, unseen by the traffic, for the whole
    junction: before the reference path kept to the lanes SUMO maps, this episode ended
    `off_road` at the junction."""
    grid, left = tmp_path / "grid.net.xml", tmp_path / "left.net.xml"
    for tool, args in (
        ("netgenerate", ["--grid", "--grid.number", "3", "--grid.length", "120",
                         "--default.lanenumber", "2", "--default.speed", "13.89",
                         "--no-turnarounds", "true", "--default.junctions.radius", "6",
                         "-o", str(grid)]),
        ("netconvert", ["-s", str(grid), "--lefthand", "true", "-o", str(left)]),
    ):
        exe = Path(sys.executable).with_name(tool)
        done = subprocess.run([str(exe), *args], capture_output=True, text=True,
                              timeout=TIMEOUT_S)
        assert done.returncode == 0, done.stderr
    net = load_net(left)
    straight = {
        c.getFromLane().getIndex(): c.getViaLaneID()
        for c in net.getEdge("A0B0").getOutgoing()[net.getEdge("B0C0")]
    }
    assert straight[0].rsplit("_", 1)[0] != straight[1].rsplit("_", 1)[0]  # split, as said
    (tmp_path / "run.yaml").write_text(
        "scenario:\n  type: sumo\n  net_file: left.net.xml\n  route_edges: [A0B0, B0C0]\n"
        "  depart_lane: 1\n  time_limit_s: 60\n" + CONTROLLER_YAML
    )
    info, _ = run_cli(tmp_path / "run.yaml", "pure_pursuit", tmp_path / "out")
    assert info["metrics"]["status"] == "goal", info["error"]
    assert "off_lane" not in {name for _, name in info["events"]}


def test_a_walker_may_share_a_vehicle_s_id(tmp_path: Path) -> None:
    """SUMO keeps persons' ids apart from vehicles' (randomTrips.py numbers both from 0), so a
    routes file with a person 'ring0' beside the vehicle 'ring0' runs. Before, the check of
    repeated ids refused it ("defines vehicle 'ring0' twice")."""
    for name in ("ring.net.xml", "ring.yaml"):
        shutil.copy(SCENARIOS / "ring" / name, tmp_path)
    walker = '    <person id="ring0" depart="0"><walk edges="e0 e1"/></person>\n</routes>'
    routes = (SCENARIOS / "ring" / "ring.rou.xml").read_text().replace("</routes>", walker)
    (tmp_path / "ring.rou.xml").write_text(routes)
    metrics, _ = run_cli(tmp_path / "ring.yaml", "pure_pursuit", tmp_path / "out")
    assert (metrics["metrics"]["status"], metrics["metrics"]["collisions"]) == ("goal", 0)


def test_sumocfg_with_an_ego_vehicle_of_its_routes(
    user_net: tuple[Path, list[str]], tmp_path: Path
) -> None:
    net_file, route = user_net
    (tmp_path / "traffic.rou.xml").write_text(
        f'<routes>\n  <route id="r" edges="{" ".join(route)}"/>\n'
        '  <vehicle id="lead" route="r" depart="0" departPos="60"/>\n'
        '  <vehicle id="me" route="r" depart="2" departPos="8"/>\n</routes>\n'
    )
    (tmp_path / "my.sumocfg").write_text(
        f'<configuration><input><net-file value="{net_file}"/>'
        '<route-files value="traffic.rou.xml"/></input></configuration>\n'
    )
    (tmp_path / "run.yaml").write_text(
        "scenario:\n  type: sumo\n  sumocfg: my.sumocfg\n  ego_id: me\n  time_limit_s: 120\n"
        + CONTROLLER_YAML
    )
    info, log = run_cli(tmp_path / "run.yaml", "pure_pursuit", tmp_path / "out")
    assert info["metrics"]["status"] == "goal", info["error"]
    assert info["metrics"]["collisions"] == 0
    assert np.nanmin(log["leader_gap_m"]) > 2.0  # followed `lead` along the same route


# --- bad input: one line, the field and value, exit code 2, nothing left running -----------


def _bad_case(tmp_path: Path, case: str) -> tuple[str, str]:
    """Write the scenario of a bad-input case; (its file name, text the error must hold)."""
    grid = SCENARIOS / "grid" / "grid.net.xml"
    scenario = {
        "missing_net": ("net_file: nowhere.net.xml\nroute_edges: [a, b]", "net_file"),
        "corrupt_net": ("net_file: broken.net.xml\nroute_edges: [a, b]", "net_file"),
        "not_connected": (f"net_file: {grid}\nroute_edges: [bottom1B0, C1C2]", "route_edges"),
        "unknown_edge": (f"net_file: {grid}\nroute_edges: [bottom1B0, B0B9]", "route_edges"),
        "unknown_vehicle": ("sumocfg: my.sumocfg\nego_id: ghost", "ego_id"),
        # The three faults SUMO itself raised at reset (issue 10), now one line each.
        "ego_taken": (
            f"net_file: {grid}\nroutes_files: [{GRID_ROUTES}]\n"
            "route_edges: [bottom1B0, B0B1]\nego_id: van",
            "ego_id",
        ),
        "unroutable": ("sumocfg: trip.sumocfg\nego_id: me", "ego_id"),
        "too_fast": (
            f"net_file: {grid}\nroute_edges: [bottom1B0, B0B1]\ndepart_speed_mps: 20",
            "depart_speed_mps",
        ),
    }[case]
    # bottom1B0 only enters the grid: nothing leads to it, so SUMO cannot route `me` there.
    (tmp_path / "trip.rou.xml").write_text(
        '<routes><trip id="me" depart="1" from="B0B1" to="bottom1B0"/></routes>'
    )
    (tmp_path / "trip.sumocfg").write_text(
        f'<configuration><input><net-file value="{grid}"/>'
        '<route-files value="trip.rou.xml"/></input></configuration>'
    )
    (tmp_path / "broken.net.xml").write_text("<net version='1.20'><edge id='a' from=")
    (tmp_path / "bg.rou.xml").write_text(
        '<routes><vehicle id="car7" route="r" depart="0"/>'
        '<route id="r" edges="bottom1B0"/></routes>'
    )
    (tmp_path / "my.sumocfg").write_text(
        f'<configuration><input><net-file value="{grid}"/><route-files value="bg.rou.xml"/>'
        "</input></configuration>"
    )
    (tmp_path / f"{case}.yaml").write_text("type: sumo\n" + scenario[0] + "\n")
    return f"{case}.yaml", scenario[1]


BAD_VALUES = {
    "missing_net": "nowhere.net.xml",
    "corrupt_net": "broken.net.xml",
    "not_connected": "bottom1B0 -> C1C2",
    "unknown_edge": "B0B9",
    "unknown_vehicle": "ghost",
    "ego_taken": "van",
    "unroutable": "me",
    "too_fast": "20.0",
}
GRID_ROUTES = SCENARIOS / "grid" / "grid.rou.xml"


@pytest.mark.parametrize("case", list(BAD_VALUES))
def test_bad_input_is_one_clear_line(tmp_path: Path, case: str) -> None:
    file, field = _bad_case(tmp_path, case)
    done = lm("run", file, "--out", "out", "--no-plot", cwd=tmp_path)
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1, done.stderr
    assert "Traceback" not in done.stderr
    assert f"{field}:" in lines[0] and BAD_VALUES[case] in lines[0]
    assert not (tmp_path / "out").exists()
    assert _sumo_processes_with(str(tmp_path)) == []


def test_unconnected_route_error_names_the_choices() -> None:
    net = load_net(SCENARIOS / "grid" / "grid.net.xml")
    with pytest.raises(SumoInputError) as info:
        build_reference(net, ["bottom1B0", "C1C2"], "best", 4.0)
    assert info.value.field == "route_edges"
    assert "B0A0" in str(info.value) and "B0B1" in str(info.value)  # where one can go instead
    with pytest.raises(SumoInputError, match="Did you mean 'B0B1'"):
        build_reference(net, ["bottom1B0", "B0B11"], "best", 4.0)


def _sumo_processes_with(marker: str) -> list[int]:
    found = []
    for pid in os.listdir("/proc"):
        try:
            cmdline = Path(f"/proc/{pid}/cmdline").read_bytes().decode(errors="replace")
        except OSError:
            continue
        if marker in cmdline and "sumo" in cmdline and pid.isdigit():
            found.append(int(pid))
    return found


def test_failed_start_closes_sumo_and_the_process_can_start_again(tmp_path: Path) -> None:
    # libsumo: a bad option fails inside the process; SUMO is closed and a new run works.
    # traci: the SUMO subprocess that refused the option is gone afterwards.
    script = f"""
    from pathlib import Path
    from localmotion.backends.sumo import SumoBackend, SumoScenario, SumoStartError
    from localmotion.backends.sumo import backend as module
    ring = Path({str(SCENARIOS / "ring")!r})
    good = dict(net_file=ring / "ring.net.xml", route_edges=["e0", "e1"])
    for interface in ("libsumo", "traci"):
        bad = SumoScenario(**good, sumo=dict(interface=interface,
                           extra_args=["--lateral-resolution", "0.8",
                                       "--lateral-resolution", "0.9"]))
        backend = SumoBackend()
        try:
            backend.reset(bad, 0)
        except SumoStartError as exc:
            assert "lateral-resolution' was already set" in str(exc), exc
        else:
            raise AssertionError("started with a bad option")
        assert module._open_backend is None
    backend = SumoBackend()
    obs = backend.reset(SumoScenario(**good), 0)
    assert obs.state.speed_mps == 0.0
    try:  # a second libsumo simulation in the same process would silently replace the first
        SumoBackend().reset(SumoScenario(**good), 0)
    except RuntimeError as exc:
        assert "one simulation per process" in str(exc), exc
    else:
        raise AssertionError("two libsumo simulations in one process")
    backend.close()
    backend.close()
    print("ok")
    """
    done = python(script, tmp_path)
    assert done.returncode == 0 and done.stdout.strip() == "ok", done.stderr
    assert _sumo_processes_with(str(tmp_path)) == []


def test_traci_runs_the_same_episode_as_libsumo_and_leaves_nothing_running(
    tmp_path: Path,
) -> None:
    for name in ("ring.net.xml", "ring.rou.xml", "ring.yaml"):
        (tmp_path / name).write_bytes((SCENARIOS / "ring" / name).read_bytes())
    logs = {}
    for interface in ("libsumo", "traci"):
        _, logs[interface] = run_cli(
            tmp_path / "ring.yaml",
            "pure_pursuit",
            tmp_path / interface,
            f"scenario.sumo.interface={interface}",
            "scenario.time_limit_s=15",
        )
    assert len(logs["traci"]["x_m"]) == len(logs["libsumo"]["x_m"]) == 151
    for column in ("x_m", "y_m", "speed_mps", "lane_offset_m"):
        np.testing.assert_allclose(logs["traci"][column], logs["libsumo"][column], atol=1e-6)
    assert _sumo_processes_with(str(tmp_path)) == []


def test_sumo_can_drive_the_ego_itself_as_a_baseline(tmp_path: Path) -> None:
    info, log = run_cli(
        SCENARIOS / "ring" / "ring.yaml",
        "pure_pursuit",
        tmp_path / "out",
        "scenario.ego_driver=sumo",
    )
    assert info["metrics"]["status"] == "goal", info["error"]
    assert np.max(log["speed_mps"]) > 10.0
    # SUMO keeps it on the lane centre (NaN once SUMO has taken it out at the end of its route)
    assert np.nanmax(np.abs(log["lane_offset_m"])) < 0.05


# --- events -----------------------------------------------------------------------------------

EPISODE_SCRIPT = """
import math
from pathlib import Path
from localmotion.backends.sumo import SumoBackend, SumoScenario
from localmotion.control import Command
from localmotion.plugins import controllers
from localmotion.run import run_episode
ring = Path({ring!r})
scenario = SumoScenario(net_file=ring / "ring.net.xml", route_edges=["e0", "e1", "e2", "e3"],
                        time_limit_s=60)
pursuit = controllers().get("pure_pursuit")
controller = pursuit.cls(pursuit.config(target_speed_mps=13.89, max_lookahead_m=12.0))
"""


def test_sumo_sees_the_front_bumper_and_the_heading_of_the_model(tmp_path: Path) -> None:
    script = (
        EPISODE_SCRIPT.format(ring=str(SCENARIOS / "ring"))
        + """
backend = SumoBackend()
obs = backend.reset(scenario, 0)
sim, worst_m, worst_deg = backend.simulation, 0.0, 0.0
for k in range(100):
    obs = backend.step(Command(10.0, 0.02 * math.sin(0.1 * k)))
    pose = obs.state.pose
    fx, fy = pose.to_world(scenario.ego.bumper_ahead_m, 0.0)
    x, y = sim.vehicle.getPosition("ego")
    worst_m = max(worst_m, math.hypot(x - fx, y - fy))
    angle = (90.0 - math.degrees(pose.yaw_rad)) % 360.0
    worst_deg = max(worst_deg, abs((sim.vehicle.getAngle("ego") - angle + 180.0) % 360.0 - 180.0))
speed = sim.vehicle.getSpeed("ego")
backend.close()
print(worst_m, worst_deg, abs(speed - obs.state.speed_mps))
"""
    )
    done = python(script, tmp_path)
    assert done.returncode == 0, done.stderr
    position_m, angle_deg, speed_mps = map(float, done.stdout.split())
    assert position_m < 1e-6 and angle_deg < 1e-6  # exactly where the model put it
    assert speed_mps < 1e-6  # SUMO reports the model's speed to the other drivers


def test_ego_removed_mid_run_ends_the_episode(tmp_path: Path) -> None:
    script = (
        EPISODE_SCRIPT.format(ring=str(SCENARIOS / "ring"))
        + """
class Removing(SumoBackend):
    ticks = 0
    def step(self, command):
        self.ticks += 1
        if self.ticks == 50:
            self.simulation.vehicle.remove("ego")
        return super().step(command)
result = run_episode(Removing(), scenario, controller)
print(result.status.value, result.error, len(result.log.rows),
      [e for _, e in result.log.events])
"""
    )
    done = python(script, tmp_path)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split()[:3] == ["removed", "None", "51"]
    assert "'removed'" in done.stdout


def test_ego_removed_by_a_step_listener_is_removed_never_goal(tmp_path: Path) -> None:
    # SUMO removes the ego *during* its step (a step listener runs inside simulationStep):
    # the ego then shows in SUMO's arrived list, which once made this a false `goal`.
    script = (
        EPISODE_SCRIPT.format(ring=str(SCENARIOS / "ring"))
        + """
import libsumo
class Remover(libsumo.StepListener):
    def step(self, t):
        if libsumo.simulation.getTime() >= 20.0 and "ego" in libsumo.vehicle.getIDList():
            libsumo.vehicle.remove("ego")
        return True
class Listening(SumoBackend):
    def reset(self, scenario, seed):
        obs = super().reset(scenario, seed)
        libsumo.addStepListener(Remover())
        return obs
result = run_episode(Listening(), scenario, controller)
print(result.status.value, round(result.metrics["completion"], 2),
      [e for _, e in result.log.events])
"""
    )
    done = python(script, tmp_path)
    assert done.returncode == 0, done.stderr
    status, completion, events = done.stdout.split(maxsplit=2)
    assert status == "removed"
    assert 0.1 < float(completion) < 0.9  # mid-run, far from the end of the route
    assert "'removed'" in events and "'goal'" not in events and "'arrived'" not in events


def test_leaving_the_road_ends_the_episode_off_road(tmp_path: Path) -> None:
    script = (
        EPISODE_SCRIPT.format(ring=str(SCENARIOS / "ring"))
        + """
class Outward:
    def reset(self, path, vehicle): pass
    def compute(self, state): return Command(8.0, -0.05)  # turns right, off the ring
result = run_episode(SumoBackend(), scenario, Outward())
print(result.status.value, [e for _, e in result.log.events].count("off_lane"))
"""
    )
    done = python(script, tmp_path)
    assert done.returncode == 0, done.stderr
    status, off_lane_ticks = done.stdout.split()
    assert status == "off_road"
    assert int(off_lane_ticks) >= 10  # max_off_lane_s = 1 s at 0.1 s steps


def test_teleport_is_reported_and_ends_the_episode(tmp_path: Path) -> None:
    # SUMO teleports vehicles that wait longer than --time-to-teleport: the ego at a red light.
    done = lm(
        "run",
        str(SCENARIOS / "grid" / "grid.yaml"),
        "--out",
        "out",
        "--no-plot",
        "--set",
        'scenario.sumo.extra_args=["--time-to-teleport", "2"]',
        cwd=tmp_path,
    )
    assert done.returncode == 0, done.stderr
    info = json.loads((tmp_path / "out" / "metrics.json").read_text())
    assert info["metrics"]["status"] == "removed"
    assert [event for _, event in info["events"]] == ["teleport"]


def test_collision_is_reported_and_ends_the_episode(tmp_path: Path) -> None:
    # A car parked on the ego's lane and a controller that claims to handle traffic but
    # ignores it, so the traffic law does not bound its speed.
    script = (
        EPISODE_SCRIPT.format(ring=str(SCENARIOS / "ring"))
        + """
class Parked(SumoBackend):
    def reset(self, scenario, seed):
        obs = super().reset(scenario, seed)
        sim = self.simulation
        sim.vehicle.add("parked", "ego@localmotion", departPos="60", departLane="0")
        sim.simulationStep()
        sim.vehicle.setSpeed("parked", 0.0)
        return obs
class Reckless(type(controller)):
    handles_traffic = True
    def compute(self, state, surroundings):
        return super().compute(state)
reckless = Reckless(controller.config)
result = run_episode(Parked(), scenario, reckless)
careful = run_episode(Parked(), scenario, controller)
print(result.status.value, result.metrics["collisions"], careful.status.value,
      careful.metrics["collisions"], round(careful.metrics["min_gap_m"], 2))
"""
    )
    done = python(script, tmp_path)
    assert done.returncode == 0, done.stderr
    status, collisions, careful_status, careful_collisions, gap_m = done.stdout.split()
    assert (status, collisions) == ("collision", "1")
    # The same controller bounded by the traffic law waits behind the parked car.
    assert (careful_status, careful_collisions) == ("time_limit", "0")
    assert float(gap_m) > 2.0


# --- in-process parts (no simulation) ---------------------------------------------------------


def test_reference_path_is_in_sumo_coordinates_despite_the_net_offset() -> None:
    net = load_net(SCENARIOS / "ring" / "ring.net.xml")
    assert net.getLocationOffset() != (0.0, 0.0)  # the plain XML sits at (5000, 3000)
    ref = build_reference(net, ["e0", "e1", "e2", "e3"], "best", 4.0)
    radius = np.hypot(ref.path.points[:, 0] - 100.0, ref.path.points[:, 1] - 100.0)
    # right lane (0) of a two-lane ring laid out right of its edge line of radius 100 m
    assert np.all(np.abs(radius - 104.8) < 0.1)
    assert ref.lanes[0] == "e0_0" and ref.first_lane_index == 0


def test_lane_choice_changes_lanes_where_the_route_needs_it() -> None:
    net = load_net(SCENARIOS / "motorway" / "motorway.net.xml")
    ref = build_reference(net, ["ramp", "merge", "main_out"], "best", 4.0)
    assert ref.lanes[0] == "ramp_0" and "merge_1" in ref.lanes  # left the ending lane 0
    main = build_reference(net, ["main_in", "merge", "main_out"], 1, 4.0)
    assert "merge_2" in main.lanes and main.lanes[-1] == "main_out_1"
    with pytest.raises(SumoInputError, match="depart_lane"):
        build_reference(net, ["ramp", "merge"], 3, 4.0)


def test_speed_limits_ahead_brake_comfortably_for_the_hairpin() -> None:
    net = load_net(SCENARIOS / "rural" / "rural.net.xml")
    ref = build_reference(net, ["approach", "sbend1", "straight", "hairpin"], "best", 4.0)
    hairpin_s = ref.limit_s_m[ref.lanes.index("hairpin_0")]

    def allowed(s_m: float) -> float:
        limits = ref.limits_ahead(s_m, 200.0)
        return allowed_speed(((x.distance_m, x.speed_mps) for x in limits), 2.5)

    assert allowed(hairpin_s + 1.0) == pytest.approx(6.94)
    assert allowed(hairpin_s - 40.0) < 16.67
    assert allowed(0.0) == pytest.approx(16.67)


def test_sumo_right_of_way_rules() -> None:
    assert gives_way("g") and gives_way("m") and gives_way("=")
    assert not gives_way("G") and not gives_way("M") and not gives_way("O")
    ego = Window(arrival_s=0.5, leave_s=2.0)

    def car(distance_m: float, speed_mps: float, light: str = "") -> Approach:
        return Approach(distance_m, speed_mps, light, clear_m=20.0, decel_mps2=4.5)

    coming = car(30.0, 10.0)  # at the junction in 3 s, gone 2 s later
    assert must_yield([coming], ego, gap_s=1.0)
    assert not must_yield([coming], Window(0.5, 1.5), gap_s=1.0)  # the ego is gone by then
    assert not must_yield([car(30.0, 10.0, "r")], ego, 1.0)  # stops at its red
    assert must_yield([car(5.0, 10.0, "r")], ego, 1.0)  # too close to stop for it
    assert not must_yield([car(5.0, 0.0)], ego, 1.0)  # waiting
    assert must_yield([car(0.0, 3.0)], ego, 1.0)  # in the junction, moving
    assert not must_yield([car(0.0, 10.0)], Window(2.5, 5.0), 1.0)  # gone before the ego comes
    # Impatient (SUMO's impatience), the ego counts on a foe braking that can stop in time,
    # never on one that cannot.
    assert not must_yield([coming], ego, 1.0, impatience=0.1)  # 3 s + 0.1 × 30 s later
    assert must_yield([car(8.0, 10.0)], ego, 1.0, impatience=1.0)  # needs 11 m to stop
    assert holds_crossing([car(0.0, 0.0)], ego, 1.0)  # standing in the junction
    assert not holds_crossing([car(0.0, 12.0)], Window(2.0, 4.0), 1.0)  # leaves before


def test_scenario_paths_resolve_against_the_scenario_folder(tmp_path: Path) -> None:
    sc = SumoScenario.model_validate(
        {"net_file": "n.net.xml", "route_edges": [-7, "a"], "routes_files": ["t.rou.xml"]},
        context={"base_dir": tmp_path},
    )
    assert sc.net_file == tmp_path / "n.net.xml"
    assert sc.routes_files == (tmp_path / "t.rou.xml",)
    assert sc.route_edges == ("-7", "a")


@pytest.mark.parametrize(
    ("data", "message"),
    [
        ({"route_edges": ["a"]}, "exactly one of net_file"),
        ({"net_file": "n.net.xml"}, "net_file needs route_edges"),
        ({"sumocfg": "x.sumocfg"}, "ego_id"),
        (
            {
                "net_file": "n.net.xml",
                "route_edges": ["a"],
                "sumo": {"extra_args": ["--seed", "3"]},
            },
            "set by the backend",
        ),
        (
            {"net_file": "n.net.xml", "route_edges": ["a"], "sumo": {"step_length_s": 0}},
            "greater than 0",
        ),
        ({"net_file": "n.net.xml", "route_edges": ["a"], "sumo": {"step": 0.1}}, "Extra inputs"),
    ],
)
def test_scenario_validation(data: dict, message: str) -> None:
    with pytest.raises(ValidationError, match=message):
        SumoScenario.model_validate(data)


def test_sumo_is_not_imported_until_used() -> None:
    done = subprocess.run(
        [
            sys.executable,
            "-c",
            "import sys, localmotion_plugins.sumo_backend, "
            "localmotion.backends.sumo as s; s.SumoScenario(net_file='x', route_edges=['a']); "
            "print(any(m in sys.modules for m in ('libsumo', 'traci', 'sumolib')))",
        ],
        capture_output=True,
        text=True,
        timeout=TIMEOUT_S,
    )
    assert done.stdout.strip() == "False", done.stderr


def test_gui_without_a_display_is_a_clear_error(monkeypatch: pytest.MonkeyPatch) -> None:
    from localmotion.backends.sumo import SumoBackend

    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    scenario = SumoScenario(
        net_file=SCENARIOS / "ring" / "ring.net.xml", route_edges=["e0"], gui=True
    )
    with pytest.raises(SumoInputError, match="gui: True needs a display"):
        SumoBackend().reset(scenario, 0)  # fails before SUMO starts


def test_ego_geometry_must_fit() -> None:
    with pytest.raises(ValidationError, match="shorter than length_m"):
        SumoScenario.model_validate(
            {"net_file": "n", "route_edges": ["a"], "ego": {"length_m": 3.0, "wheelbase_m": 2.7}}
        )
    assert math.isclose(SumoScenario(net_file="n", route_edges=["a"]).ego.bumper_ahead_m, 3.6)
