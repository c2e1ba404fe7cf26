"""SUMO's tools and the options shared by the tests that build networks with `netgenerate`."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import sumo  # the eclipse-sumo wheel, installed with libsumo

BIN = Path(sumo.SUMO_HOME) / "bin"
TOOLS = Path(sumo.SUMO_HOME) / "tools"
TIMEOUT_S = 300
CONTROLLERS = ("pure_pursuit", "pure_pursuit_circle", "adaptive_pure_pursuit",
               "regulated_pure_pursuit", "stanley")
COMMON = ["--default.speed", "13.89", "--no-turnarounds", "true",
          "--default.junctions.radius", "6"]


def random_traffic(folder: Path, name: str, network: list[str], period_s: float,
                   end_s: float) -> tuple[Path, Path]:
    """(network, routes): a `netgenerate` network with `network`'s options and `COMMON`'s, and
    `randomTrips.py` traffic on it (seed 5, a trip every `period_s` until `end_s`, trips from
    the fringe, of 150 m at least)."""
    net, trips, routes = (folder / f"{name}.{kind}.xml" for kind in ("net", "trips", "rou"))
    subprocess.run([str(BIN / "netgenerate"), *network, *COMMON, "-o", str(net)],
                   check=True, capture_output=True, timeout=TIMEOUT_S)
    subprocess.run([sys.executable, str(TOOLS / "randomTrips.py"), "-n", str(net), "-o",
                    str(trips), "-r", str(routes), "--seed", "5", "--period", f"{period_s:g}",
                    "--end", f"{end_s:g}", "--fringe-factor", "5", "--validate",
                    "--min-distance", "150"],
                   check=True, capture_output=True, timeout=TIMEOUT_S, cwd=folder)
    return net, routes


# Source put before the scripts the tests run in fresh interpreters (libsumo: one simulation
# per process).
FOLLOWER_NEED = '''
def follower_need(vehicle, ego):
    # The braking the car behind the ego needs to stay behind it, were the ego to brake at
    # its decel from now, over that car's own decel (0 without a car behind).
    follower, gap_m = vehicle.getFollower(ego)
    if not follower:
        return 0.0
    ego_mps = vehicle.getSpeed(ego)
    room_m = gap_m + vehicle.getMinGap(follower) + ego_mps**2 / (2.0 * vehicle.getDecel(ego))
    if room_m <= 0.0:
        return float("inf")
    return vehicle.getSpeed(follower)**2 / (2.0 * room_m) / vehicle.getDecel(follower)
'''
