"""The built-in default suite end to end: the kinematic shapes and the bundled SUMO scenarios
(each controller at the road's speed); records, tables, figures and report agree."""

from __future__ import annotations

import csv
import importlib.util
import math
import re
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from localmotion.cli.main import core_commands
from localmotion.errors import MissingExtraError
from localmotion.plugins import backends
from localmotion.plugins.registry import BackendEntry
from localmotion.run.scenarios import bundled_sumo_scenarios
from localmotion.sweep import default_plan, spec
from localmotion.sweep.summary import episode_value
from localmotion.sweep.tables import REPORT_COLUMNS

from .conftest import records_by_key

pytestmark = pytest.mark.xdist_group("default-benchmark-and-speed-study")  # pyproject.toml

HAS_SUMO = "sumo" in backends() and all(importlib.util.find_spec(m) for m in ("libsumo", "sumolib"))


@pytest.fixture(scope="module")
def default_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, str]:
    out = tmp_path_factory.mktemp("default") / "out"
    result = CliRunner().invoke(core_commands.app, ["bench", "--out", str(out), "--workers", "2"])
    assert result.exit_code == 0, result.output
    return out, result.output


def test_the_default_suite_has_the_shapes_and_the_bundled_roads() -> None:
    plan = default_plan()
    kinematic = [s for s in plan.episodes.scenarios if s.config.type == "kinematic"]
    assert [s.label for s in kinematic] == list(spec.DEFAULT_SCENARIOS)
    assert all(len(s.seeds) == 3 and s.cruise_speed_mps is None for s in kinematic)
    roads = [s for s in plan.episodes.scenarios if s.config.type == "sumo"]
    if HAS_SUMO:
        assert [s.label for s in roads] == [p.stem for p in _suite_roads()]
        assert len(roads) >= 4
        speeds = plan.target_speeds()
        for road in roads:
            assert road.cruise_speed_mps is not None and road.cruise_speed_mps > 10  # m/s
            for controller in plan.controllers:  # every controller drives at the road's speed
                assert speeds[road.label, controller] == road.cruise_speed_mps
    assert len({s.key for s in plan.episodes}) == len(plan.episodes)
    # the seeded perturbation makes the kinematic seeds differ
    kinematic_specs = [s for s in plan.episodes if s.backend == "kinematic"]
    assert all(s.scenario["perturbation"]["lateral_std_m"] > 0 for s in kinematic_specs)


def test_without_the_sumo_extra_the_roads_are_skipped_with_a_message(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    def missing(entry: BackendEntry) -> MissingExtraError | None:  # as if libsumo were absent
        return (
            MissingExtraError("backend 'sumo'", "sumo", "libsumo") if entry.name == "sumo" else None
        )

    monkeypatch.setattr(BackendEntry, "missing", missing)
    plan = default_plan()
    assert {s.backend for s in plan.episodes} == {"kinematic"}
    skipped = " ".join(plan.skipped)
    for path in _suite_roads():
        assert f"scenario '{path.stem}' skipped" in skipped
    assert "pip install 'localmotion[sumo]'" in skipped


def test_every_episode_is_recorded_and_the_files_exist(default_run: tuple[Path, str]) -> None:
    out, output = default_run
    records = records_by_key(out)
    plan = default_plan()
    assert set(records) == {s.key for s in plan.episodes}
    assert all(r["status"] == "goal" for r in records.values()), [
        (r["scenario_label"], r["controller_label"], r["status"]) for r in records.values()
    ]
    for name in ("report.md", "summary.md", "summary.csv", "benchmark.json"):
        assert (out / name).stat().st_size > 0
    assert list((out / "traces").glob("part-*.parquet"))
    pngs = sorted(p.name for p in (out / "plots").glob("*.png"))
    expected = ["metrics.png", "pareto.png", *(f"scenario-{s}.png" for s in plan.scenarios)]
    assert pngs == sorted(expected)
    assert all((out / "plots" / p).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for p in pngs)
    report = (out / "report.md").read_text()
    for png in pngs:
        assert f"(plots/{png})" in report
    assert "Benchmark summary" in output and f"{len(records)} episodes run" in output


def _expected(records: list[dict], controller: str, scenario: str, column: str) -> float:
    values = [
        episode_value(r, column)
        for r in records
        if r["controller_label"] == controller and r["scenario_label"] == scenario
    ]
    finite = [v for v in values if math.isfinite(v)]
    return float(np.mean(finite)) if finite else math.nan


def test_csv_and_report_numbers_equal_the_records(default_run: tuple[Path, str]) -> None:
    out, _ = default_run
    records = list(records_by_key(out).values())
    plan = default_plan()
    with (out / "summary.csv").open() as handle:
        rows = list(csv.DictReader(handle))
    assert len(rows) == len(plan.controllers) * len(plan.scenarios)
    report = (out / "report.md").read_text()
    checked = 0
    for row in rows:
        for column in REPORT_COLUMNS:
            expected = _expected(records, row["controller"], row["scenario"], column)
            cell = row[f"{column}_mean"]
            if math.isnan(expected):
                assert cell == ""
                continue
            assert float(cell) == pytest.approx(expected, rel=1e-12, abs=1e-12)
            checked += 1
        section = report.split(f"### {row['scenario']}\n", 1)[1].split("###", 1)[0]
        line = next(
            ln
            for ln in section.splitlines()
            if ln.startswith("|") and f"| {row['controller']} |" in ln
        )
        cells = [c.strip().strip("*") for c in line.strip("|").split("|")][3:]
        for column, text in zip(REPORT_COLUMNS, cells, strict=True):
            expected = _expected(records, row["controller"], row["scenario"], column)
            if math.isnan(expected):
                assert text == "–"
                continue
            mean = float(re.match(r"^(\S+) ±", text).group(1))
            assert mean == pytest.approx(expected, rel=5e-4, abs=1e-12)  # 4 digits shown
    assert checked >= len(rows) * 5


def test_best_marks_and_ranks_follow_the_numbers(default_run: tuple[Path, str]) -> None:
    out, _ = default_run
    with (out / "summary.csv").open() as handle:
        rows = list(csv.DictReader(handle))
    for scenario in {r["scenario"] for r in rows}:
        mine = [r for r in rows if r["scenario"] == scenario]
        values = [float(r["rms_cross_track_m_mean"]) for r in mine]
        best_rows = [r for r in mine if "rms_cross_track_m" in r["best"].split()]
        assert best_rows and all(
            float(r["rms_cross_track_m_mean"]) == min(values) for r in best_rows
        )

        # every controller reached the goal every time: the ranks follow chatter, then the
        # product of error, steering per speed, time to goal and lateral jerk per speed³ (each
        # at the 3 digits compared); equal keys share a rank
        def key(row: dict) -> tuple[bool, float]:
            speed = float(row["mean_speed_mps_mean"])
            factors = (
                float(row["rms_cross_track_m_mean"]),
                float(row["rms_steer_rate_radps_mean"]) / speed,
                float(row["time_to_goal_s_mean"]),
                float(row["rms_lateral_jerk_mps3_mean"]) / speed**3,
            )
            score = math.prod(float(f"{f:.3g}") for f in factors)
            chatter = float(row["steer_rate_reversals_per_s_mean"]) >= 2.0
            return chatter, float(f"{score:.3g}")

        for a in mine:
            for b in mine:
                assert (key(a) < key(b)) == (int(a["rank"]) < int(b["rank"])), (
                    scenario,
                    a["controller"],
                    b["controller"],
                )


def _suite_roads() -> list[Path]:
    """The bundled SUMO scenarios of the default suite: all but those with a benchmark of
    their own (the city)."""
    return [
        p for p in bundled_sumo_scenarios() if p.parent.name not in spec.OWN_BENCHMARK_FOLDERS
    ]
