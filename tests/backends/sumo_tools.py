"""SUMO's tools and the options shared by the tests that build networks with `netgenerate`."""

from __future__ import annotations

from pathlib import Path

import sumo  # the eclipse-sumo wheel, installed with libsumo

BIN = Path(sumo.SUMO_HOME) / "bin"
TOOLS = Path(sumo.SUMO_HOME) / "tools"
TIMEOUT_S = 300
CONTROLLERS = ("pure_pursuit", "pure_pursuit_circle", "adaptive_pure_pursuit",
               "regulated_pure_pursuit", "stanley")
COMMON = ["--default.speed", "13.89", "--no-turnarounds", "true",
          "--default.junctions.radius", "6"]
