"""The built-in default suite end to end: records, table, plots and report agree."""

from __future__ import annotations

import csv
import math
import re
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from localmotion.cli.main import core_commands
from localmotion.sweep import default_plan
from localmotion.sweep.summary import COLUMNS, episode_value

from .conftest import records_by_key


@pytest.fixture(scope="module")
def default_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, str]:
    out = tmp_path_factory.mktemp("default") / "out"
    result = CliRunner().invoke(core_commands.app, ["bench", "--out", str(out), "--workers", "2"])
    assert result.exit_code == 0, result.output
    return out, result.output


def test_default_suite_is_kinematic_and_small() -> None:
    plan = default_plan()
    assert {spec.backend for spec in plan.episodes} == {"kinematic"}
    assert len(plan.controllers) >= 2 and len(plan.scenarios) >= 2 and len(plan.seeds) >= 2
    assert len(plan.episodes) == len(plan.controllers) * len(plan.scenarios) * len(plan.seeds)
    assert len({spec.key for spec in plan.episodes}) == len(plan.episodes)
    # the seeded perturbation makes the seeds differ
    assert all(spec.scenario["perturbation"]["lateral_std_m"] > 0 for spec in plan.episodes)


def test_every_episode_is_recorded_and_the_files_exist(default_run: tuple[Path, str]) -> None:
    out, output = default_run
    records = records_by_key(out)
    plan = default_plan()
    assert set(records) == {spec.key for spec in plan.episodes}
    assert all(r["status"] == "goal" for r in records.values())
    seeds_differ = {r["metrics"]["rms_cross_track_m"] for r in records.values()}
    assert len(seeds_differ) == len(records)
    for name in ("report.md", "summary.md", "summary.csv", "benchmark.json"):
        assert (out / name).stat().st_size > 0
    pngs = sorted(p.name for p in (out / "plots").glob("*.png"))
    assert pngs == sorted(["metrics.png", *(f"scenario-{s}.png" for s in plan.scenarios)])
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
        for column in COLUMNS:
            expected = _expected(records, row["controller"], row["scenario"], column.name)
            cell = row[f"{column.name}_mean"]
            if math.isnan(expected):
                assert cell == ""
                continue
            assert float(cell) == pytest.approx(expected, rel=1e-12, abs=1e-12)
            checked += 1
        # the report's table row for this controller on this scenario
        section = report.split(f"### {row['scenario']}\n", 1)[1].split("###", 1)[0]
        line = next(
            ln
            for ln in section.splitlines()
            if ln.startswith("|") and f"| {row['controller']} |" in ln
        )
        cells = [c.strip().strip("*") for c in line.strip("|").split("|")][3:]
        for column, text in zip(COLUMNS, cells, strict=True):
            expected = _expected(records, row["controller"], row["scenario"], column.name)
            if math.isnan(expected):
                assert text == "–"
                continue
            mean = float(re.match(r"^(\S+) ±", text).group(1))
            assert mean == pytest.approx(expected, rel=1e-3, abs=1e-12)
    assert checked >= len(rows) * (len(COLUMNS) - 1)


def test_best_per_column_is_marked_on_the_best_value(default_run: tuple[Path, str]) -> None:
    out, _ = default_run
    with (out / "summary.csv").open() as handle:
        rows = list(csv.DictReader(handle))
    for scenario in {r["scenario"] for r in rows}:
        mine = [r for r in rows if r["scenario"] == scenario]
        values = [float(r["rms_cross_track_m_mean"]) for r in mine]
        best_rows = [r for r in mine if "rms_cross_track_m" in r["best"].split()]
        assert len(best_rows) == 1
        assert float(best_rows[0]["rms_cross_track_m_mean"]) == min(values)
        # ranking: goal rates are all 1, so rank follows the RMS cross-track error
        ranked = sorted(mine, key=lambda r: int(r["rank"]))
        assert [float(r["rms_cross_track_m_mean"]) for r in ranked] == sorted(values)
