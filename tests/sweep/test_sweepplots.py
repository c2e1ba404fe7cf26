"""Metrics against the swept fields: which fields are swept, which cells each line takes."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from localmotion.sweep.summary import Cell, Stat
from localmotion.sweep.sweepplots import series_points, swept_scenario_fields

BASE = {"type": "kinematic", "vehicle": {"type": "bicycle", "actuators": {"steer_delay_s": 0.0}}}
DELAYED = {"type": "kinematic", "vehicle": {"type": "bicycle", "actuators": {"steer_delay_s": 0.1}}}
NOISY = {
    "type": "kinematic",
    "vehicle": {"type": "bicycle", "sensing": {"position_std_m": 0.1, "yaw_std_rad": 0.01}},
}
SCENARIOS = {"base": BASE, "delayed": DELAYED, "noisy": NOISY}


def test_fields_that_vary_are_swept_and_fields_that_vary_together_are_one() -> None:
    swept = swept_scenario_fields(SCENARIOS)
    assert set(swept) == {"vehicle.actuators.steer_delay_s", "vehicle.sensing.position_std_m"}
    assert swept["vehicle.actuators.steer_delay_s"] == {"base": 0.0, "delayed": 0.1}
    assert swept["vehicle.sensing.position_std_m"] == {"base": 0.0, "noisy": 0.1}


def test_scenarios_that_differ_in_more_than_numbers_are_no_sweep() -> None:
    other_road = {**BASE, "path": {"type": "circle", "radius_m": 4.0}}
    assert swept_scenario_fields({"base": BASE, "circle": other_road}) == {}


def _cell(controller: str, scenario: str, rms_m: float) -> Cell:
    stats = {"rms_cross_track_m": Stat(rms_m, 0.0, 1)}
    return Cell(controller, scenario, {"goal": 1}, stats, frozenset(), 1)


def test_each_field_takes_the_cells_with_the_other_fields_at_their_baseline() -> None:
    cells, speeds = [], {}
    for speed in (5.0, 10.0, 20.0):
        for scenario in SCENARIOS:
            label = f"pp({speed:g})"
            cells.append(_cell(label, scenario, speed / 100))
            speeds[scenario, label] = speed
    series = {f"pp({s:g})": "pp" for s in (5.0, 10.0, 20.0)}
    points = series_points(cells, speeds, series, SCENARIOS)
    assert [(x, c.scenario) for x, c in points["speed [m/s]"]["pp"]] == [
        (5.0, "base"),
        (10.0, "base"),
        (20.0, "base"),
    ]
    delay = points["vehicle.actuators.steer_delay_s"]["pp"]
    assert [(x, c.scenario, c.controller) for x, c in delay] == [
        (0.0, "base", "pp(10)"),
        (0.1, "delayed", "pp(10)"),
    ]


def test_a_bench_run_writes_and_links_a_figure_per_swept_field(tmp_path: Path) -> None:
    file = tmp_path / "study.yaml"
    file.write_text(
        "controllers: [pure_pursuit]\n"
        "speeds_mps: [1.0, 1.5]\n"
        "scenarios:\n"
        "  - {name: ideal, type: kinematic, path: {type: s_curve}}\n"
        "  - {name: late, type: kinematic, path: {type: s_curve},\n"
        "     vehicle: {actuators: {steer_delay_s: 0.1}}}\n"
    )
    out = tmp_path / "out"
    command = [sys.executable, "-m", "localmotion", "bench", str(file), "-o", str(out)]
    subprocess.run([*command, "--executor", "inline"], check=True, capture_output=True)
    pngs = sorted(p.name for p in (out / "plots").glob("swept-*.png"))
    assert pngs == ["swept-speed.png", "swept-vehicle-actuators-steer_delay_s.png"]
    report = (out / "report.md").read_text()
    assert all(f"plots/{name}" in report for name in pngs)
