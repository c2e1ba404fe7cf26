"""Honest ranking: failed episodes rank below every success and are counted; a scenario
that nobody finishes is flagged at the top; error and smoothness both count (Pareto)."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import pytest
from typer.testing import CliRunner

from localmotion.cli.main import core_commands
from localmotion.sweep import load_benchmark
from localmotion.sweep.matrix import EpisodeMatrix
from localmotion.sweep.report import scenario_flags
from localmotion.sweep.summary import Summary, pareto_fronts, summarize
from localmotion.sweep.tables import markdown_table

from .conftest import SMALL_SCENARIOS, write_benchmark


def _record(controller: str, seed: int, status: str, rms: float, rate: float) -> dict:
    metrics = {
        "rms_cross_track_m": rms,
        "rms_steer_rate_radps": rate,
        "completion": 1.0 if status == "goal" else 0.3,
        "time_to_goal_s": 10.0 if status == "goal" else None,
    }
    return {
        "key": f"{controller}-{seed}",
        "scenario_label": "road",
        "controller_label": controller,
        "seed": seed,
        "status": status,
        "metrics": metrics,
        "timing": {},
    }


def test_failed_episodes_rank_below_every_success() -> None:
    records = [
        # crawls to the time limit with a tiny error: must not win
        *(_record("crawler", s, "time_limit", 0.001, 0.01) for s in range(3)),
        # reaches the goal every time, with the largest error
        *(_record("steady", s, "goal", 0.30, 0.10) for s in range(3)),
        # better tracking, but one collision in three
        *(_record("reckless", s, "collision" if s == 0 else "goal", 0.05, 0.05) for s in range(3)),
        # the same goal rate as steady, dominated by it on both axes
        *(_record("sloppy", s, "goal", 0.40, 0.20) for s in range(3)),
    ]
    cells = summarize(records, ["crawler", "steady", "reckless", "sloppy"], ["road"])
    order = [(c.controller, c.rank, c.goals, c.failed) for c in cells]
    assert order == [
        ("steady", 1, 3, 0),
        ("sloppy", 2, 3, 0),
        ("reckless", 3, 2, 1),
        ("crawler", None, 0, 3),
    ]
    table = markdown_table(cells)
    # the failures are counted in the table; the unranked controller is last, rank "–"
    assert "| 3 | reckless | 2/3 |" in table
    assert table.rstrip().splitlines()[-1].startswith("| – | crawler | 0/3 |")


def test_smoothness_counts_on_the_pareto_front() -> None:
    records = [
        _record("accurate_but_twitchy", 0, "goal", 0.01, 5.0),
        _record("smooth_but_loose", 0, "goal", 0.10, 0.05),
        _record("balanced", 0, "goal", 0.02, 0.08),
        _record("worse_than_balanced", 0, "goal", 0.03, 0.09),
    ]
    cells = summarize(records, [r["controller_label"] for r in records], ["road"])
    ranks = {c.controller: c.rank for c in cells}
    assert ranks == {
        "accurate_but_twitchy": 1,
        "smooth_but_loose": 1,
        "balanced": 1,
        "worse_than_balanced": 2,
    }
    # within the front, by error x rate: the twitchy one is listed last of the three
    assert [c.controller for c in cells][:3] == [
        "balanced",
        "smooth_but_loose",
        "accurate_but_twitchy",
    ]


def test_pareto_fronts() -> None:
    fronts = pareto_fronts(
        {
            "a": (1.0, 4.0),
            "b": (2.0, 2.0),
            "c": (4.0, 1.0),
            "d": (3.0, 3.0),
            "e": (5.0, 5.0),
            "f": (math.nan, 1.0),
        }
    )
    assert fronts == {"a": 1, "b": 1, "c": 1, "d": 2, "e": 3, "f": 4}
    assert pareto_fronts({"x": (1.0, 1.0), "y": (1.0, 1.0)}) == {"x": 1, "y": 1}


def test_a_summary_holds_cells_not_records() -> None:
    summary = Summary()
    for seed in range(1000):
        summary.add(_record("steady", seed, "goal", 0.1 + seed * 1e-4, 0.1))
    (cell,) = summary.cells(["steady"], ["road"])
    assert cell.episodes == 1000
    expected = sum(0.1 + s * 1e-4 for s in range(1000)) / 1000
    assert cell.stats["rms_cross_track_m"].mean == pytest.approx(expected, rel=1e-12)
    assert len(summary._tallies) == 1  # one running tally per cell, whatever the episodes


def test_an_all_time_out_scenario_is_flagged_at_the_top(tmp_path: Path) -> None:
    hopeless = {**SMALL_SCENARIOS[0], "name": "hopeless", "time_limit_s": 1.0}
    bench = write_benchmark(
        tmp_path,
        {
            "controllers": ["pure_pursuit", "stanley"],
            "scenarios": [SMALL_SCENARIOS[1], hopeless],
            "seeds": [0, 1],
        },
    )
    out = tmp_path / "out"
    result = CliRunner().invoke(
        core_commands.app, ["bench", str(bench), "--out", str(out), "--no-plots"]
    )
    assert result.exit_code == 0, result.output  # time-outs are results, not errors
    flag = "hopeless: no controller reached the goal (4 time_limit); it is not ranked"
    assert f"warning: {flag}" in result.output
    assert result.output.index(flag) < result.output.index("Benchmark summary")
    assert "4 did not reach the goal" in result.output
    report = (out / "report.md").read_text()
    assert flag in report and report.index(flag) < report.index("## Ranking")
    assert "| – | pure_pursuit | 0/2 |" in report and "| – | stanley | 0/2 |" in report
    assert "## Episodes that did not reach the goal" in report


def test_controllers_far_below_the_cruise_speed_are_flagged(tmp_path: Path) -> None:
    bench = write_benchmark(
        tmp_path,
        {
            "controllers": [
                {"type": "pure_pursuit", "name": "slow", "target_speed_mps": 1.0},
                {"type": "pure_pursuit", "name": "brisk", "target_speed_mps": 4.0},
            ],
            "scenarios": [SMALL_SCENARIOS[0]],
        },
    )
    plan = load_benchmark(bench)
    road = dataclasses.replace(plan.episodes.scenarios[0], cruise_speed_mps=5.0)
    plan = dataclasses.replace(plan, episodes=EpisodeMatrix(plan.episodes.controllers, (road,)))
    records = [
        _record("slow", 0, "goal", 0.1, 0.1) | {"scenario_label": "short_curve"},
        _record("brisk", 0, "goal", 0.1, 0.1) | {"scenario_label": "short_curve"},
    ]
    flags = scenario_flags(plan, summarize(records, ["slow", "brisk"], ["short_curve"]))
    assert flags == [
        "short_curve: controllers set far below its cruise speed of 5 m/s (slow 1 m/s)"
    ]
