"""`localmotion profile CONTROLLER`: the episode `localmotion run` makes, timed per tick."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from localmotion.errors import UsageError
from localmotion.run import prepare_run
from localmotion.run.profile import profile_run

EXE = Path(sys.executable).with_name("localmotion")


def test_the_profile_times_the_episode_localmotion_run_makes() -> None:
    run = prepare_run("s_curve", controller="stanley")
    cost = profile_run(run, repeats=2)
    episode = run.execute()
    assert (cost.controller, cost.scenario, cost.repeats) == ("stanley", "s_curve", 2)
    assert (cost.status, cost.ticks) == (episode.status.value, int(episode.metrics["ticks"]))
    assert cost.episode_us > 0.0 and cost.compute_us > 0.0


def test_no_repeats_is_a_usage_error() -> None:
    with pytest.raises(UsageError, match="--repeats: 0; give at least 1"):
        profile_run(prepare_run("lesson"), repeats=0)


def test_the_command_prints_json_and_names_a_bad_controller() -> None:
    done = subprocess.run(
        [str(EXE), "profile", "pure_pursuit", "--json", "--repeats", "1"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    figures = json.loads(done.stdout)
    assert figures["controller"] == "pure_pursuit" and figures["scenario"] == "lesson"
    assert figures["status"] == "goal" and figures["ticks"] > 0
    bad = subprocess.run([str(EXE), "profile", "pure_pursit"], capture_output=True, text=True)
    assert bad.returncode == 2
    assert bad.stderr.strip().count("\n") == 0
    assert "Unknown controller 'pure_pursit'. Did you mean 'pure_pursuit'?" in bad.stderr
