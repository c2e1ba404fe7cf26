"""The SUMO ego in traffic on networks the project did not make: yield, follow, stop.

Networks come from `netgenerate` (random networks with priority and right-before-left
junctions, a grid with guessed traffic lights) and traffic from `randomTrips.py` flows, all
with fixed seeds; the ego's route is the one with the most left turns split at an internal
junction (across oncoming traffic). libsumo runs one simulation per process, so each network's
episodes run in a fresh interpreter, every built-in controller one after the other.
"""

from __future__ import annotations

import itertools
import json
import subprocess
import sys
import textwrap
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

pytest.importorskip("libsumo")
from tests.backends.sumo_tools import BIN, COMMON, CONTROLLERS, TIMEOUT_S, TOOLS

NETWORKS = {
    "rand11": ["--rand", "--seed", "11", "--rand.iterations", "40"],
    "rand12": ["--rand", "--seed", "12", "--rand.iterations", "40", "-j", "right_before_left"],
    "rand13": ["--rand", "--seed", "13", "--rand.iterations", "40"],
    "grid": ["--grid", "--grid.number", "4", "--grid.length", "120", "--tls.guess", "true",
             "--tls.guess.threshold", "40"],
}
JUNCTION_OFFSET_BOUND_M = 0.8
PERIOD_S = "1.0"  # one vehicle a second enters (30 flows); at 0.6 s the grid jams for minutes

# Runs in a fresh interpreter: every controller on one network; prints one JSON line each.
EPISODES = """
import json, sys
from pathlib import Path
import numpy as np
from localmotion.backends.sumo import SumoBackend, SumoScenario
from localmotion.backends.sumo.network import build_reference, load_net
from localmotion.plugins import controllers
from localmotion.run import run_episode

net_file, routes, controllers_csv = Path(sys.argv[1]), Path(sys.argv[2]), sys.argv[3]
route = json.loads(sys.argv[4])
net = load_net(net_file)

def junction_offsets(ref, log, ahead_m):
    # Distance of the front bumper (SUMO's reference point, which the path has follow the
    # lanes) from the centre of the junction lanes it is in, per tick inside a junction.
    cols = log.columns()
    front_m = cols["progress_m"] + ahead_m
    fx = cols["x_m"] + ahead_m * np.cos(cols["yaw_rad"])
    fy = cols["y_m"] + ahead_m * np.sin(cols["yaw_rad"])
    worst = 0.0
    for crossing in ref.crossings:
        shape = np.vstack([np.asarray(net.getLane(v).getShape()) for v in crossing.lanes])
        inside = (front_m > crossing.start_s_m) & (front_m < crossing.end_s_m)
        for x, y in zip(fx[inside], fy[inside]):
            a, b = shape[:-1], shape[1:]
            d = b - a
            t = np.clip(((x - a[:, 0]) * d[:, 0] + (y - a[:, 1]) * d[:, 1])
                        / np.maximum((d ** 2).sum(axis=1), 1e-12), 0.0, 1.0)
            near = a + t[:, None] * d
            worst = max(worst, float(np.min(np.hypot(near[:, 0] - x, near[:, 1] - y))))
    return worst

for name in controllers_csv.split(","):
    give_way = not name.endswith(":no_give_way")
    name = name.split(":")[0]
    entry = controllers().get(name)
    scenario = SumoScenario(net_file=net_file, routes_files=[routes], route_edges=route,
                            depart_time_s=40, time_limit_s=300, driver={"give_way": give_way})
    backend = SumoBackend()
    result = run_episode(backend, scenario, entry.cls(entry.config(target_speed_mps=13.89)))
    ref = build_reference(net, route, "best", scenario.ego.bumper_ahead_m + 0.5)
    print(json.dumps({
        "controller": name, "give_way": give_way, "status": result.status.value,
        "error": result.error, "collisions": result.metrics["collisions"],
        "min_gap_m": result.metrics["min_gap_m"], "split_turns":
        sum(len(c.lanes) > 1 for c in ref.crossings),
        "junction_offset_m": junction_offsets(
            backend.reference, result.log, scenario.ego.bumper_ahead_m),
        "yield_ticks": int(np.sum(result.log.columns()["stop_reason"] == 2)),
    }))
"""


def _routes_with_left_turns(net_file: Path) -> list[str]:
    """A deterministic route of 3–5 edges and 250–600 m with the most left turns split at an
    internal junction, then the most left turns."""
    import sumolib

    net = sumolib.net.readNet(str(net_file), withInternal=True)
    edges = sorted((e for e in net.getEdges() if not e.isSpecial()), key=lambda e: e.getID())
    best: tuple[tuple[int, int], list[str]] | None = None

    def score(path: list) -> tuple[int, int]:
        split = lefts = 0
        for a, b in itertools.pairwise(path):
            for conn in a.getOutgoing().get(b, []):
                if conn.getDirection() == "l":
                    lefts += 1
                    via = net.getLane(conn.getViaLaneID()) if conn.getViaLaneID() else None
                    split += bool(via and any(c.getViaLaneID() for c in via.getOutgoing()))
                    break
        return split, lefts

    def walk(path: list, length_m: float) -> None:
        nonlocal best
        if len(path) >= 3 and 250.0 < length_m < 600.0:
            key = score(path)
            if best is None or key > best[0]:
                best = (key, [e.getID() for e in path])
        if len(path) == 5 or length_m >= 600.0:
            return
        for nxt in sorted(path[-1].getOutgoing(), key=lambda e: e.getID()):
            if nxt not in path and nxt.allows("passenger"):
                walk([*path, nxt], length_m + nxt.getLength())

    for start in edges:
        walk([start], start.getLength())
    assert best is not None, "no route of 3–5 edges and 250–600 m"
    return best[1]


def _make(name: str, folder: Path) -> tuple[Path, Path, list[str]]:
    net = folder / f"{name}.net.xml"
    subprocess.run([str(BIN / "netgenerate"), *NETWORKS[name], *COMMON, "-o", str(net)],
                   check=True, capture_output=True, timeout=TIMEOUT_S)
    trips, routes = folder / f"{name}.trips.xml", folder / f"{name}.rou.xml"
    subprocess.run([sys.executable, str(TOOLS / "randomTrips.py"), "-n", str(net), "-o",
                    str(trips), "-r", str(routes), "--seed", "5", "--period", PERIOD_S,
                    "--end", "300", "--flows", "30", "--fringe-factor", "5", "--validate",
                    "--min-distance", "150"],
                   check=True, capture_output=True, timeout=TIMEOUT_S, cwd=folder)
    return net, routes, _routes_with_left_turns(net)


def _episodes(net: Path, routes: Path, route: list[str], names: list[str]) -> list[dict]:
    done = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(EPISODES), str(net), str(routes),
         ",".join(names), json.dumps(route)],
        capture_output=True, text=True, timeout=TIMEOUT_S,
    )
    assert done.returncode == 0, done.stderr
    return [json.loads(line) for line in done.stdout.splitlines() if line.startswith("{")]


@pytest.fixture(scope="module")
def networks(tmp_path_factory: pytest.TempPathFactory) -> dict[str, tuple[Path, Path, list[str]]]:
    """Every generated network: (network file, routes file, the ego's route)."""
    folder = tmp_path_factory.mktemp("generated")
    return {name: _make(name, folder) for name in NETWORKS}


@pytest.fixture(scope="module")
def generated(networks: dict[str, tuple[Path, Path, list[str]]]) -> dict[str, list[dict]]:
    """Every built-in controller on every generated network (the grid also without giving
    way), two networks at a time."""

    def run(name: str) -> tuple[str, list[dict]]:
        names = list(CONTROLLERS)
        if name == "grid":
            names.append("pure_pursuit:no_give_way")
        return name, _episodes(*networks[name], names)

    with ThreadPoolExecutor(max_workers=2) as pool:
        return dict(pool.map(run, NETWORKS))


def test_reference_path_runs_through_every_internal_lane_of_a_split_turn(
    networks: dict[str, tuple[Path, Path, list[str]]],
) -> None:
    import numpy as np

    from localmotion.backends.sumo.network import build_reference, load_net

    net_file, _, route = networks["grid"]
    net = load_net(net_file)
    ref = build_reference(net, route, "best", 4.0)
    split = [c for c in ref.crossings if len(c.lanes) > 1]
    assert split, "the grid route crosses no split left turn"
    points, s = ref.path.points, ref.path.s_m
    for crossing in split:
        assert all(lane in ref.lanes for lane in crossing.lanes)
        shape = np.vstack([np.asarray(net.getLane(v).getShape()) for v in crossing.lanes])
        inside = points[(s > crossing.start_s_m) & (s < crossing.end_s_m)]
        # Every vertex of the internal lanes is on the path (a chord would skip the internal
        # junction between them), and the path has no point off them.
        assert max(np.min(np.hypot(*(points - p).T)) for p in shape) < 1e-6
        assert max(np.min(np.hypot(*(shape - p).T)) for p in inside) < 1e-6


@pytest.mark.parametrize("network", list(NETWORKS))
def test_every_controller_reaches_the_goal_without_collision(
    generated: dict[str, list[dict]], network: str
) -> None:
    results = [r for r in generated[network] if r["give_way"]]
    assert [r["controller"] for r in results] == list(CONTROLLERS)
    for r in results:
        assert (r["controller"], r["status"], r["collisions"]) == (r["controller"], "goal", 0), r
        # The front bumper off its junction lanes, measured: 0.21–0.79 m (stanley widest, on
        # rand13); 0.95–1.45 m for pure_pursuit with the rear axle tracking the lanes' rounded
        # line (its front swinging out); a chord across a split left turn was 2–5 m.
        assert r["junction_offset_m"] < JUNCTION_OFFSET_BOUND_M, r


def test_routes_cross_left_turns_split_at_internal_junctions(
    generated: dict[str, list[dict]],
) -> None:
    splits = {name: results[0]["split_turns"] for name, results in generated.items()}
    assert splits["grid"] >= 2 and sum(splits.values()) >= 6, splits


def test_the_ego_gives_way_and_without_it_collides(generated: dict[str, list[dict]]) -> None:
    grid = {(r["controller"], r["give_way"]): r for r in generated["grid"]}
    assert grid["pure_pursuit", True]["yield_ticks"] > 0  # it did wait for someone
    reckless = grid["pure_pursuit", False]
    assert (reckless["status"], reckless["collisions"]) == ("collision", 1)


# Runs in a fresh interpreter: the bundled grid (a light at every junction) driven by
# pure_pursuit obeying its lights, then ignoring them; prints one JSON line each.
LIGHTS = """
import json, sys
from pathlib import Path
import yaml
from localmotion.backends.sumo import SumoBackend, SumoScenario
from localmotion.plugins import controllers
from localmotion.run import run_episode

file = Path(sys.argv[1])
data = yaml.safe_load(file.read_text())
entry = controllers().get("pure_pursuit")
config = {k: v for k, v in data["controller"].items() if k != "type"}
for obey in (True, False):
    scenario = SumoScenario.model_validate(
        {**data["scenario"], "driver": {"obey_traffic_lights": obey}},
        context={"base_dir": file.parent})
    backend = SumoBackend()
    result = run_episode(backend, scenario, entry.cls(entry.config(**config)))
    front_m = result.log.columns()["progress_m"] + scenario.ego.bumper_ahead_m
    lines = [c.start_s_m for c in backend.reference.crossings if c.tls_id]
    print(json.dumps({
        "obey": obey, "status": result.status.value,
        "stop_lines_crossed": sum(bool(front_m.max() >= m) for m in lines),
        "red_passes": result.metrics["red_passes"],
        "red_pass_events": sum(1 for _, e in result.log.events if e == "red_pass"),
    }))
"""


def test_a_red_pass_is_counted_when_the_ego_runs_a_red_and_only_then() -> None:
    grid = Path(__file__).resolve().parents[2] / "sumo_scenarios" / "grid" / "grid.yaml"
    done = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(LIGHTS), str(grid)],
        capture_output=True, text=True, timeout=TIMEOUT_S,
    )
    assert done.returncode == 0, done.stderr
    obeying, ignoring = (json.loads(line) for line in done.stdout.splitlines())
    # Obeying, it crosses the route's four signalised stop lines, none on red (it waits at
    # one); ignoring the lights, it meets that red and drives through it.
    assert (obeying["status"], obeying["stop_lines_crossed"]) == ("goal", 4), obeying
    assert (obeying["red_passes"], obeying["red_pass_events"]) == (0, 0), obeying
    assert ignoring["red_passes"] == ignoring["red_pass_events"] >= 1, ignoring
