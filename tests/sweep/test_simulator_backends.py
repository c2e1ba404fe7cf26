"""SUMO and highway-env scenarios in a benchmark (skipped where the extra is missing)."""

from __future__ import annotations

import dataclasses
import importlib.util
import os
from pathlib import Path

import pytest

from localmotion.plugins import backends
from localmotion.sweep import InlineExecutor, load_benchmark, run_benchmark
from localmotion.sweep.episodes import (
    close_own_process,
    compared_part,
    run_in_fresh_process,
    run_spec,
)

from .conftest import SHORT_RING, write_benchmark

REPO = Path(__file__).resolve().parents[2]


def _available(backend: str, *modules: str) -> bool:
    return backend in backends() and all(importlib.util.find_spec(m) for m in modules)


@pytest.mark.skipif(
    not _available("sumo", "libsumo", "sumolib") or not _available("highway", "highway_env"),
    reason="needs the sumo and highway extras",
)
def test_sumo_and_highway_scenarios_run_and_sumo_episodes_share_a_child_interpreter(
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
    assert run.statuses.get("error", 0) == 0
    assert all(r["status"] != "error" for r in run.records), [r["error"] for r in run.records]
    sumo = [r for r in run.records if r["backend"] == "sumo"]
    highway = [r for r in run.records if r["backend"] == "highway"]
    assert all(r["metrics"]["rms_cross_track_m"] < 0.5 for r in sumo)
    sumo_pids = {r["timing"]["pid"] for r in sumo}
    assert len(sumo_pids) == 1 and os.getpid() not in sumo_pids  # one child, kept
    assert {r["timing"]["pid"] for r in highway} == {os.getpid()}  # highway runs in place


@pytest.mark.skipif(not _available("sumo", "libsumo", "sumolib"), reason="needs the sumo extra")
def test_the_readme_benchmark_drives_the_ring_at_the_roads_speed(tmp_path: Path) -> None:
    # the README's example: controllers without a speed follow each scenario's cruise speed
    bench = write_benchmark(
        tmp_path,
        {
            "name": "lookahead-sweep",
            "controllers": [
                {"type": "pure_pursuit", "lookahead_m": [0.5, 1.0, 2.0]},
                "adaptive_pure_pursuit",
            ],
            "scenarios": ["lesson", "hairpin", str(REPO / "sumo_scenarios" / "ring" / "ring.yaml")],
            "seeds": [0],
            "perturbation": {"lateral_std_m": 0.2, "yaw_std_rad": 0.05},
        },
    )
    plan = load_benchmark(bench)
    ring = next(s for s in plan.episodes.scenarios if s.label == "ring")
    assert ring.cruise_speed_mps == pytest.approx(13.89)  # the ring's 50 km/h lanes
    speeds = plan.target_speeds()
    assert {speeds["ring", c] for c in plan.controllers} == {ring.cruise_speed_mps}
    assert {speeds["lesson", c] for c in plan.controllers} == {1.5}  # kinematic: their own
    assert any("drive at each scenario's cruise speed, a ceiling (the roads' top limit, at most the ego's top speed; a lane with a lower limit keeps its own): ring 13.9 m/s" in n for n in plan.notes)
    run = run_benchmark(plan, tmp_path / "out", InlineExecutor(), trace_ticks=0)
    laps = [r for r in run.records if r["scenario_label"] == "ring"]
    assert len(laps) == 4
    for lap in laps:  # real laps: the goal, the whole route, at road speed
        assert lap["status"] == "goal", lap["error"]
        assert lap["metrics"]["completion"] > 0.98
        assert lap["metrics"]["distance_m"] / lap["metrics"]["duration_s"] > 8.0  # m/s


@pytest.mark.skipif(not _available("highway", "highway_env"), reason="needs the highway extra")
def test_a_highway_env_scenario_declares_its_lanes_speed(tmp_path: Path) -> None:
    bench = write_benchmark(
        tmp_path,
        {
            "controllers": ["pure_pursuit", {"type": "stanley", "target_speed_mps": 4.0}],
            "scenarios": [{"type": "highway", "name": "track", "env": "racetrack-v1"}],
        },
    )
    plan = load_benchmark(bench)
    (track,) = plan.episodes.scenarios
    assert track.cruise_speed_mps == 10.0  # highway-env's racetrack lanes: speed_limit 10 m/s
    speeds = plan.target_speeds()
    assert speeds["track", "pure_pursuit"] == 10.0  # follows the track
    assert speeds["track", "stanley"] == 4.0  # set in its entry: kept


@pytest.mark.skipif(not _available("sumo", "libsumo", "sumolib"), reason="needs the sumo extra")
def test_a_kept_child_interpreter_gives_a_fresh_ones_records_and_a_failure_ends_it(
    tmp_path: Path,
) -> None:
    short_ring = {**SHORT_RING, "sumo": {"step_length_s": 0.1}}
    bench = write_benchmark(
        tmp_path, {"controllers": ["pure_pursuit"], "scenarios": [short_ring], "seeds": [0, 1]}
    )
    first, second = load_benchmark(bench).episodes
    broken = dataclasses.replace(second, controller={**second.controller, "lookahead_m": -1.0})
    try:
        kept = [run_spec(spec) for spec in (first, second, first, broken, first)]
    finally:
        close_own_process()
    assert compared_part(kept[1]) == compared_part(run_in_fresh_process(second))
    assert compared_part(kept[2]) == compared_part(kept[0])  # kept[0]: a new child's first
    assert kept[0]["metrics"] != kept[1]["metrics"]  # SUMO's traffic seeded per episode
    pids = [record["timing"]["pid"] for record in kept]
    assert pids[0] == pids[1] == pids[2] == pids[3] != os.getpid()  # one child, kept
    assert kept[3]["status"] == "error" and "lookahead_m" in kept[3]["error"]
    assert kept[4]["status"] != "error" and pids[4] != pids[3]  # the failure ended it
