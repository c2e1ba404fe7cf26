"""Stanley on a real city's junction turn: its front axle follows the front axle's own line."""

from __future__ import annotations

from tests.backends.luxembourg import city_episodes

# Through Luxembourg's junction -22036 (an 87° turn rounded on 5.03 m) in the city's traffic,
# departing at 200 s as the benchmark does: the ego waits at the junction and turns while it
# speeds up.
TURN = ["--32592#0", "-31734#2", "-32276#0"]
# Through junction -29524 (random route 15's first two edges): a lane S-jog, the path turning
# +0.43 then -0.43 rad within about 10 m, taken at 7.7-8.5 m/s; the steering must swing from
# +0.33 to -0.25 rad in about 0.65 s, near the ego's 1.2 rad/s steering-rate limit.
JOG = ["-32696#1", "-31918#0"]
# One episode of `stanley` each, at its defaults and the road's speed, in one fresh interpreter
# (libsumo runs one simulation per process).
EPISODE = """
import json, sys
from pathlib import Path
from localmotion.backends.sumo import SumoBackend, SumoScenario
from localmotion.plugins import controllers
from localmotion.run import run_episode

folder = Path(sys.argv[1])
backend, entry = SumoBackend(), controllers().get("stanley")
for route in json.loads(sys.argv[2]):
    scenario = SumoScenario(
        net_file=folder / "luxembourg.net.xml", routes_files=[folder / "luxembourg.rou.xml"],
        route_edges=route, depart_time_s=200, time_limit_s=120)
    controller = entry.cls(entry.config(target_speed_mps=scenario.cruise_speed_mps()))
    result = run_episode(backend, scenario, controller)
    print(json.dumps({"status": result.status.value, "collisions": result.metrics["collisions"],
                      "lane_offset_m": result.metrics["max_abs_lane_offset_m"]}))
backend.close()
"""


def test_stanley_turns_through_city_junctions_within_its_lane() -> None:
    turn, jog = city_episodes(EPISODE, [TURN, JOG])
    for result in (turn, jog):
        assert (result["status"], result["collisions"]) == ("goal", 0), result
    # SUMO's lateral offset of the front bumper from its lane. The turn: measured 0.54 m; 1.11 m
    # when the front axle was steered onto the path itself (the rear axle's), the car pulled
    # inside. The jog: measured 0.62 m; 1.32 m when the bend was read at the pose's projection,
    # the steering then trailing the swing by its lag.
    assert turn["lane_offset_m"] < 1.0, turn
    assert jog["lane_offset_m"] < 1.0, jog
