"""adaptive_pure_pursuit at a right-angle corner of a path sampled every 0.1 m.

    python bench/adaptive_corner.py
    PYTHONPATH=/tmp/prev:/tmp/prev/plugins python bench/adaptive_corner.py   # another tree

Prints which tree it imported, then two things. First, from each point of the 3.5 m before
the corner (its L_max), the curvature ahead that `Path.max_abs_curvature` reports over 3.5 m,
as a share of the corner's own curvature. Second, one episode of `adaptive_pure_pursuit` and
of `pure_pursuit` on the path with their defaults: the status, the RMS and the largest
cross-track error, and the shortest lookahead within 3 m of the corner.
"""

from __future__ import annotations

import json

import numpy as np

import localmotion
from localmotion.config.loading import load_run
from localmotion.geometry import Path
from localmotion.run.batch import run_task
from localmotion.run.tasks import EpisodeTask

EAST = [(round(0.1 * k, 10), 0.0) for k in range(101)]  # 10 m east, then 10 m north
NORTH = [(10.0, round(0.1 * k, 10)) for k in range(1, 101)]
CORNER_M, AHEAD_M = 10.0, 3.5


def corner_seen() -> dict[str, float]:
    """The curvature ahead over AHEAD_M from each cm of the AHEAD_M before the corner."""
    path = Path(EAST + NORTH)
    corner = max(abs(k) for k in path._vertex_curvature)
    starts = np.arange(CORNER_M - AHEAD_M, CORNER_M, 0.01)
    shares = np.array([path.max_abs_curvature(s, s + AHEAD_M) / corner for s in starts])
    return {
        "corner_curvature_1pm": round(corner, 3),
        "positions": len(starts),
        "share_below_half": round(float(np.mean(shares < 0.5)), 3),
        "median_share": round(float(np.median(shares)), 3),
    }


def episode(controller: str) -> dict[str, object]:
    """One episode of `controller` (its defaults) on the corner path."""
    waypoints = [list(p) for p in EAST + NORTH]
    config = load_run(
        {
            "scenario": {"type": "kinematic", "path": {"type": "waypoints", "points": waypoints}},
            "controller": {"type": controller},
        }
    )
    result = run_task(EpisodeTask(config.scenario, config.controller, 0))
    cols = result.log.columns()
    near = np.abs(cols["progress_m"] - CORNER_M) < 3.0
    return {
        "status": str(result.status),
        "rms_cross_track_m": round(float(result.metrics["rms_cross_track_m"]), 4),
        "max_abs_cross_track_m": round(float(np.abs(cols["cross_track_m"]).max()), 4),
        "shortest_lookahead_near_corner_m": round(float(cols["lookahead_m"][near].min()), 3),
    }


def main() -> None:
    print("tree:", localmotion.__file__)
    print("curvature ahead:", json.dumps(corner_seen()))
    for controller in ("adaptive_pure_pursuit", "pure_pursuit"):
        print(f"{controller}:", json.dumps(episode(controller)))


if __name__ == "__main__":
    main()
