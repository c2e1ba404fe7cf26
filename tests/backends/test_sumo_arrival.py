"""SUMO's own driver (`ego_driver: sumo`) arrives where SUMO says it arrives.

On a two-lane `netgenerate --rand` network with `randomTrips.py` traffic, random route 4 ends
at speed: SUMO takes the ego out during the step in which its front passes the route's end,
when the last position read lies 1.05 m before the reference path's end (more than the goal
tolerance). Measured before the fix: `missed_goal` at completion 0.9989. Then the backend moved
that last pose on by one step at its speed, a guess written into the log; now the episode takes
SUMO's arrival as it is, and the last pose logged is the last one SUMO reported.
"""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

pytest.importorskip("libsumo")
from tests.backends.sumo_tools import TIMEOUT_S, random_traffic

NETWORK = ["--rand", "--seed", "12", "--rand.iterations", "40", "-L", "2",
           "--tls.guess", "true", "--tls.guess.threshold", "40"]
EPISODE = """
import json, sys
from pathlib import Path
from localmotion.backends.sumo import SumoBackend, SumoScenario
from localmotion.plugins import controllers
from localmotion.run import run_episode

drawn = {"min_length_m": 300.0, "max_length_m": 900.0, "seed": 4}
scenario = SumoScenario(net_file=Path(sys.argv[1]), routes_files=[Path(sys.argv[2])],
                        random_route=drawn, depart_time_s=100, time_limit_s=200,
                        ego_driver="sumo").for_episode(0)
class Reading(SumoBackend):  # remembers the last pose SUMO reported
    def step(self, command):
        obs = super().step(command)
        if obs.status is None:
            self.read = (obs.state.pose.x_m, obs.state.pose.y_m)
        return obs

backend = Reading()
entry = controllers().get("pure_pursuit")
result = run_episode(backend, scenario, entry.cls(entry.config(target_speed_mps=13.89)))
cols = result.log.columns()
print(json.dumps({"status": result.status.value, "completion": result.metrics["completion"],
                  "events": [name for _, name in result.log.events],
                  "logged": [float(cols["x_m"][-1]), float(cols["y_m"][-1])],
                  "read": backend.read}))
"""


def test_sumo_driver_arriving_at_speed_is_the_goal(tmp_path: Path) -> None:
    net, routes = random_traffic(tmp_path, "n", NETWORK, period_s=0.5, end_s=500)
    done = subprocess.run([sys.executable, "-c", textwrap.dedent(EPISODE), str(net), str(routes)],
                          capture_output=True, text=True, timeout=TIMEOUT_S)
    assert done.returncode == 0, done.stderr
    episode = json.loads(done.stdout.splitlines()[-1])
    assert episode["status"] == "goal" and "arrived" in episode["events"], episode
    assert episode["completion"] > 0.99, episode
    assert episode["logged"] == episode["read"], episode  # no pose made up after SUMO's last
