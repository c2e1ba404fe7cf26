"""`localmotion compare A B`: metric deltas per controller x scenario, episodes only in one."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from typer.testing import CliRunner

from localmotion.cli.main import core_commands
from localmotion.config.loading import ConfigError
from localmotion.sweep import InlineExecutor, compare_folders, load_benchmark, run_benchmark

from .conftest import SMALL_SCENARIOS, write_benchmark


def _run(folder: Path, out: Path, data: dict) -> None:
    run_benchmark(load_benchmark(write_benchmark(folder, data)), out, InlineExecutor())


def test_compare_shows_deltas_and_episodes_only_in_one(tmp_path: Path) -> None:
    base = {
        "controllers": ["pure_pursuit"],
        "scenarios": [SMALL_SCENARIOS[0]],
        "seeds": [0, 1],
        "perturbation": {"lateral_std_m": 0.2},
    }
    _run(tmp_path, tmp_path / "a", base)
    _run(tmp_path, tmp_path / "b", {**base, "seeds": [1, 2]})
    _run(tmp_path, tmp_path / "a2", base)

    same = compare_folders(tmp_path / "a", tmp_path / "a2")
    assert not same.only_a and not same.only_b
    assert [d.changed_episodes for d in same.deltas] == [0]
    (delta,) = same.deltas
    for column in delta.means:
        if column != "compute_us_per_tick":  # timing differs between runs; the rest must not
            assert delta.change(column) == 0.0 or math.isnan(delta.change(column)), column

    changed = compare_folders(tmp_path / "a", tmp_path / "b")
    assert [r["seed"] for r in changed.only_a] == [0]
    assert [r["seed"] for r in changed.only_b] == [2]
    (delta,) = changed.deltas
    a_mean, b_mean = delta.means["rms_cross_track_m"]
    assert delta.change("rms_cross_track_m") == pytest.approx(b_mean - a_mean)
    assert delta.change("rms_cross_track_m") != 0.0  # seed 0 vs seed 2 differ
    assert delta.changed_episodes == 0  # seed 1 is the same episode in both

    result = CliRunner().invoke(
        core_commands.app, ["compare", str(tmp_path / "a"), str(tmp_path / "b")]
    )
    assert result.exit_code == 0, result.output
    assert "1 episodes only in A" in result.output and "1 episodes only in B" in result.output
    assert "pure_pursuit" in result.output


def test_compare_needs_result_folders(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match=r"no results\.jsonl"):
        compare_folders(tmp_path, tmp_path)
