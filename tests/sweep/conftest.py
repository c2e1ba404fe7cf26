"""Helpers for the benchmark tests: small benchmark files and record loading."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from localmotion.sweep import Record, read_records

_RING = Path(__file__).resolve().parents[2] / "sumo_scenarios" / "ring"
SHORT_RING = {  # the bundled SUMO ring's first edge, 3 s of it
    "type": "sumo",
    "name": "ring",
    "net_file": str(_RING / "ring.net.xml"),
    "routes_files": [str(_RING / "ring.rou.xml")],
    "route_edges": ["e0"],
    "time_limit_s": 3.0,
}

# Short kinematic scenarios so a matrix of them runs in a few seconds.
SMALL_SCENARIOS = [
    {
        "type": "kinematic",
        "name": "short_curve",
        "time_limit_s": 20.0,
        "path": {"type": "s_curve", "radius_m": 3.0, "straight_m": 2.0},
    },
    {
        "type": "kinematic",
        "name": "short_lane_change",
        "time_limit_s": 20.0,
        "path": {"type": "lane_change", "lead_m": 3.0, "change_m": 8.0, "tail_m": 3.0},
    },
]


def write_benchmark(folder: Path, data: dict, name: str = "bench.yaml") -> Path:
    """Write a benchmark mapping as YAML and return the file."""
    file = folder / name
    file.write_text(yaml.safe_dump(data, sort_keys=False))
    return file


def records_by_key(folder: Path) -> dict[str, Record]:
    """The records of `folder/results.jsonl` by key."""
    return {r["key"]: r for r in read_records(folder / "results.jsonl")}


@pytest.fixture
def small_benchmark(tmp_path: Path) -> Path:
    """2 controllers x 2 short scenarios x 2 seeds, with a small perturbation."""
    return write_benchmark(
        tmp_path,
        {
            "name": "small",
            "controllers": ["pure_pursuit", {"type": "adaptive_pure_pursuit", "name": "adaptive"}],
            "scenarios": SMALL_SCENARIOS,
            "seeds": [0, 1],
            "perturbation": {"lateral_std_m": 0.1, "yaw_std_rad": 0.05},
        },
    )
