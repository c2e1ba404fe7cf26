"""A road's speed limit is the speed of a controller whose speed is not set, in `localmotion run`,
`bench` and `tune` alike; the command says which speed the controller drives at."""

from __future__ import annotations

import csv
import io
import json
import os
import sys
from collections.abc import Callable, Iterator
from contextlib import redirect_stderr, redirect_stdout
from pathlib import Path
from typing import Literal

import pytest
from localmotion_heading import HeadingPursuit

from localmotion import hookimpl
from localmotion.cli.main import main
from localmotion.plugins import register_plugin
from localmotion.plugins.manager import unregister_plugin
from localmotion.run.scenarios import BUNDLED_SUMO

RING = BUNDLED_SUMO / "ring"
RING_LIMIT_MPS = 13.89  # the ring's lanes: 50 km/h
TIME_LIMIT_S = 3.0  # at the controllers' own 1.5 m/s an ego covers at most 4.5 m in it


def cli(cwd: Path, *args: str) -> tuple[int, str]:
    """`localmotion ARGS` in this process (in `cwd`): its exit code and stderr."""
    previous = Path.cwd()
    os.chdir(cwd)
    try:
        with (
            pytest.MonkeyPatch.context() as patch,
            pytest.raises(SystemExit) as exit_info,
            redirect_stderr(io.StringIO()) as stderr,
            redirect_stdout(io.StringIO()),
        ):
            patch.setattr(sys, "argv", ["localmotion", *args])
            patch.setenv("COLUMNS", "200")
            main()
    finally:
        os.chdir(previous)
    return int(exit_info.value.code or 0), stderr.getvalue()


def ring_file(folder: Path, controller: str) -> Path:
    """A run file: half the bundled ring for `TIME_LIMIT_S`, with `controller` (YAML)."""
    file = folder / "ring.yaml"
    file.write_text(
        "scenario:\n  type: sumo\n"
        f"  net_file: {RING / 'ring.net.xml'}\n  routes_files: [{RING / 'ring.rou.xml'}]\n"
        f"  route_edges: [e0, e1]\n  time_limit_s: {TIME_LIMIT_S}\n"
        "  sumo: {step_length_s: 0.1}\n"
        f"controller: {controller}\n"
    )
    return file


def ran(folder: Path) -> tuple[dict[str, object], float]:
    """The controller config and the distance driven [m] of the run written to `folder`."""
    written = json.loads((folder / "metrics.json").read_text())
    return written["controller"], written["metrics"]["distance_m"]


@pytest.mark.parametrize(
    ("controller", "field", "speed_mps", "note"),
    [
        (
            "{type: pure_pursuit}",
            "target_speed_mps",
            RING_LIMIT_MPS,
            "pure_pursuit drives at the road's speed, target_speed_mps = 13.89 m/s",
        ),
        (  # a third-party controller's own speed field
            "{type: heading_pursuit}",
            "speed_mps",
            RING_LIMIT_MPS,
            "heading_pursuit drives at the road's speed, speed_mps = 13.89 m/s",
        ),
        (
            "{type: stanley, target_speed_mps: 5}",
            "target_speed_mps",
            5.0,
            "stanley drives at its set target_speed_mps = 5 m/s",
        ),
    ],
)
def test_run_drives_a_road_at_its_limit_unless_the_speed_is_set(
    tmp_path: Path, controller: str, field: str, speed_mps: float, note: str
) -> None:
    ring = ring_file(tmp_path, controller)
    code, stderr = cli(tmp_path, "run", str(ring), "-o", "out", "--no-plot")
    assert code == 0, stderr
    assert f"note: {note}" in stderr
    config, distance_m = ran(tmp_path / "out")
    assert config[field] == pytest.approx(speed_mps)
    assert distance_m > 1.5 * TIME_LIMIT_S  # faster than the controllers' own default


def test_run_on_highway_env_drives_at_the_lane_limit(tmp_path: Path) -> None:
    (tmp_path / "track.yaml").write_text(
        "scenario: {type: highway, env: {id: racetrack-v0}, time_limit_s: 0.5}\n"
        "controller: {type: regulated_pure_pursuit}\n"
    )
    code, stderr = cli(tmp_path, "run", "track.yaml", "-o", "out", "--no-plot")
    assert code == 0, stderr
    assert "target_speed_mps = 10 m/s" in stderr  # racetrack-v0's lanes: speed_limit 10 m/s
    assert ran(tmp_path / "out")[0]["target_speed_mps"] == 10.0


class _FixedSpeed(HeadingPursuit):
    """heading_pursuit without a declared speed field (test only)."""

    class Config(HeadingPursuit.Config):
        type: Literal["fixed_speed_pursuit"] = "fixed_speed_pursuit"

    speed_field = None


class _FixedSpeedPlugin:
    @hookimpl
    def localmotion_register_controllers(self, register: Callable[[type], None]) -> None:
        register(_FixedSpeed)


@pytest.fixture
def fixed_speed_controller() -> Iterator[None]:
    register_plugin(_FixedSpeedPlugin(), "test-fixed-speed")
    try:
        yield
    finally:
        unregister_plugin("test-fixed-speed")


@pytest.mark.usefixtures("fixed_speed_controller")
def test_a_controller_without_a_speed_field_keeps_its_speed_and_is_told(tmp_path: Path) -> None:
    ring = ring_file(tmp_path, "{type: fixed_speed_pursuit}")
    code, stderr = cli(tmp_path, "run", str(ring), "-o", "out", "--no-plot")
    assert code == 0, stderr
    assert (
        "note: fixed_speed_pursuit declares no speed field (`speed_field`), so it drives at its "
        "own speed, not the road's 13.89 m/s"
    ) in stderr
    config, distance_m = ran(tmp_path / "out")
    assert config["speed_mps"] == 1.0 and distance_m <= 1.0 * TIME_LIMIT_S + 0.1


def test_tune_trials_and_its_best_run_file_drive_at_the_road_speed(tmp_path: Path) -> None:
    ring_file(tmp_path, "{type: pure_pursuit}")
    (tmp_path / "tune.yaml").write_text(
        "controller: pure_pursuit\nscenarios: [ring.yaml]\nseeds: [0]\n"
        "parameters: {lookahead_m: {low: 2, high: 3}}\n"
        "objective: {metric: distance_m, aggregate: mean, direction: maximize}\n"
        "constraints: [{metric: collisions, aggregate: max, le: 0}]\ntrials: 1\n"
    )
    args = ("tune", "tune.yaml", "-o", "tuned", "--executor", "inline", "--no-plots")
    code, stderr = cli(tmp_path, *args)
    assert code == 0, stderr
    assert "drive at each scenario's cruise speed, a ceiling (the roads' top limit, at most the ego's top speed; a lane with a lower limit keeps its own): ring 13.9 m/s" in " ".join(stderr.split())
    with (tmp_path / "tuned" / "trials.csv").open() as rows:
        trials = list(csv.DictReader(rows))
    assert len(trials) == 1 and float(trials[0]["objective"]) > 1.5 * TIME_LIMIT_S
    code, stderr = cli(tmp_path, "run", "tuned/best.yaml", "-o", "best", "--no-plot")
    assert code == 0, stderr
    assert "pure_pursuit drives at the road's speed, target_speed_mps = 13.89 m/s" in stderr
    assert ran(tmp_path / "best")[1] > 1.5 * TIME_LIMIT_S
