"""SUMO and highway-env scenarios in a benchmark (skipped where the extra is missing)."""

from __future__ import annotations

import importlib.util
import os
from pathlib import Path

import pytest

from localmotion.plugins import backends
from localmotion.sweep import InlineExecutor, load_benchmark, run_benchmark

from .conftest import write_benchmark

REPO = Path(__file__).resolve().parents[2]


def _available(backend: str, *modules: str) -> bool:
    return backend in backends() and all(importlib.util.find_spec(m) for m in modules)


@pytest.mark.skipif(
    not _available("sumo", "libsumo", "sumolib") or not _available("highway", "highway_env"),
    reason="needs the sumo and highway extras",
)
def test_sumo_and_highway_scenarios_run_and_each_sumo_episode_gets_a_fresh_process(
    tmp_path: Path,
) -> None:
    ring = REPO / "sumo_scenarios" / "ring" / "ring.yaml"
    bench = write_benchmark(
        tmp_path,
        {
            "controllers": [{"type": "pure_pursuit", "lookahead_m": 2.5, "max_lookahead_m": 8.0}],
            "speeds_mps": [8.0],
            "scenarios": [
                {"file": str(ring), "name": "ring"},
                {"type": "highway", "name": "racetrack", "env": "racetrack-v1", "time_limit_s": 3},
            ],
            "seeds": [0, 1],
        },
    )
    run = run_benchmark(load_benchmark(bench), tmp_path / "out", InlineExecutor())
    assert len(run.records) == 4
    assert all(r["status"] != "error" for r in run.records), [r["error"] for r in run.records]
    sumo = [r for r in run.records if r["backend"] == "sumo"]
    highway = [r for r in run.records if r["backend"] == "highway"]
    assert all(r["metrics"]["rms_cross_track_m"] < 0.5 for r in sumo)
    sumo_pids = {r["timing"]["pid"] for r in sumo}
    assert len(sumo_pids) == 2 and os.getpid() not in sumo_pids  # one fresh process each
    assert {r["timing"]["pid"] for r in highway} == {os.getpid()}  # highway runs in place
