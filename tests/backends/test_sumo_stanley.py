"""Stanley on a real city's junction turn: its front axle follows the front axle's own line."""

from __future__ import annotations

from tests.backends.luxembourg import city_episodes

# Through Luxembourg's junction -22036 (an 87° turn rounded on 5.03 m) in the city's traffic,
# departing at 200 s as the benchmark does: the ego waits at the junction and turns while it
# speeds up. One episode of `stanley` at its defaults and the road's speed, in a fresh
# interpreter (libsumo runs one simulation per process).
ROUTE = ["--32592#0", "-31734#2", "-32276#0"]
EPISODE = """
import json, sys
from pathlib import Path
from localmotion.backends.sumo import SumoBackend, SumoScenario
from localmotion.plugins import controllers
from localmotion.run import run_episode

folder = Path(sys.argv[1])
scenario = SumoScenario(
    net_file=folder / "luxembourg.net.xml", routes_files=[folder / "luxembourg.rou.xml"],
    route_edges=json.loads(sys.argv[2])[0], depart_time_s=200, time_limit_s=120)
entry = controllers().get("stanley")
controller = entry.cls(entry.config(target_speed_mps=scenario.cruise_speed_mps()))
result = run_episode(SumoBackend(), scenario, controller)
print(json.dumps({"status": result.status.value, "collisions": result.metrics["collisions"],
                  "lane_offset_m": result.metrics["max_abs_lane_offset_m"]}))
"""


def test_stanley_turns_through_a_city_junction_within_its_lane() -> None:
    (result,) = city_episodes(EPISODE, [ROUTE])
    assert (result["status"], result["collisions"]) == ("goal", 0), result
    # SUMO's lateral offset of the front bumper from its lane: measured 0.45 m; 1.11 m when the
    # front axle was steered onto the path itself (the rear axle's), the car pulled inside.
    assert result["lane_offset_m"] < 1.0, result
