"""`localmotion compare A B`: episodes paired by (scenario, controller, seed), per cell the
change with a bootstrap interval and a test, Holm-corrected; unmatched episodes in one line."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from rich.console import Console
from typer.testing import CliRunner

from localmotion.cli.main import core_commands
from localmotion.cli.tables import comparison_table
from localmotion.errors import InputFileError
from localmotion.sweep import ProcessExecutor, compare_folders, load_benchmark, run_benchmark
from localmotion.sweep.compare import holm

from .conftest import SMALL_SCENARIOS, write_benchmark

PERTURBED = {"lateral_std_m": 0.15, "yaw_std_rad": 0.05}


def _run(folder: Path, name: str, data: dict) -> Path:
    out = folder / name
    bench = write_benchmark(folder, data, f"{name}.yaml")
    run_benchmark(load_benchmark(bench), out, ProcessExecutor(2), trace_ticks=0)
    return out


def _lookahead(lookahead_m: float, seeds: list[int]) -> dict:
    return {
        "controllers": [
            {
                "type": "pure_pursuit",
                "name": "pp",
                "lookahead_m": lookahead_m,
                "lookahead_gain_s": 0,
            }
        ],
        "scenarios": SMALL_SCENARIOS,
        "seeds": seeds,
        "perturbation": PERTURBED,
    }


@pytest.fixture(scope="module")
def folders(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("compare")
    seeds = {
        "controllers": ["pure_pursuit", {"type": "adaptive_pure_pursuit", "name": "adaptive"}],
        "scenarios": SMALL_SCENARIOS,
        "perturbation": PERTURBED,
    }
    return {
        "seeds_a": _run(root, "seeds_a", {**seeds, "seeds": list(range(0, 6))}),
        "seeds_b": _run(root, "seeds_b", {**seeds, "seeds": list(range(6, 12))}),
        "near": _run(root, "near", _lookahead(0.6, [0, 1, 2, 3, 4])),
        "far": _run(root, "far", _lookahead(1.5, [0, 1, 2, 3, 4])),
        "near_again": _run(root, "near_again", _lookahead(0.6, [0, 1, 2, 3, 4])),
    }


def test_other_seeds_of_the_same_benchmark_show_no_significant_change(
    folders: dict[str, Path],
) -> None:
    comparison = compare_folders(folders["seeds_a"], folders["seeds_b"])
    assert comparison.pairs == 0  # no seed in common: compared as independent samples
    assert comparison.only_a.count == comparison.only_b.count == 24
    assert comparison.only_a.seeds == frozenset(range(6))
    tested = [c for c in comparison.changes if c.tested]
    assert len(tested) >= 2 * 2 * 5  # cells x metrics with a spread to test
    assert all(c.pairs == 0 for c in tested)
    # the raw differences are not zero (other seeds, other starts) ...
    rms = [c for c in tested if c.metric == "rms_cross_track_m"]
    assert rms and all(c.change != 0 for c in rms)
    # ... but none is beyond what the spread over seeds explains
    assert comparison.significant == []
    assert all(c.low <= c.change <= c.high for c in tested)


def test_a_changed_lookahead_is_a_significant_change(folders: dict[str, Path]) -> None:
    comparison = compare_folders(folders["near"], folders["far"])
    assert comparison.pairs == 10 and comparison.only_a.count == comparison.only_b.count == 0
    assert comparison.changed_episodes == 10
    rms = {c.scenario: c for c in comparison.changes if c.metric == "rms_cross_track_m"}
    assert set(rms) == {s["name"] for s in SMALL_SCENARIOS}
    for change in rms.values():
        assert change.pairs == 5
        assert change.significant, change
        assert change.change > 0  # a longer lookahead cuts corners: larger error
        assert 0 < change.low <= change.change <= change.high  # the interval excludes 0
        assert change.change == pytest.approx(change.mean_b - change.mean_a)


def test_identical_folders_are_no_change(folders: dict[str, Path]) -> None:
    comparison = compare_folders(folders["near"], folders["near_again"])
    assert comparison.pairs == 10 and comparison.changed_episodes == 0
    assert comparison.significant == []
    assert all(c.change == 0 for c in comparison.changes)  # exactly, not 2.8e-17
    result = CliRunner().invoke(
        core_commands.app, ["compare", str(folders["near"]), str(folders["near_again"])]
    )
    assert result.exit_code == 0, result.output
    assert "No change: the 10 episodes in both folders are identical." in result.output


def test_the_cli_summarises_unmatched_episodes_in_one_line(folders: dict[str, Path]) -> None:
    result = CliRunner().invoke(
        core_commands.app, ["compare", str(folders["seeds_a"]), str(folders["seeds_b"])]
    )
    assert result.exit_code == 0, result.output
    lines = result.output.strip().splitlines()
    assert lines[0] == "Paired: 0 episodes in both folders (0 with a different outcome)."
    assert lines[1] == "Unmatched: 24 episodes only in A (seeds 0–5), 24 only in B (seeds 6–11)."
    assert lines[-1].startswith("No significant change: none of the ")


def test_the_cli_shows_significant_changes_at_80_columns(folders: dict[str, Path]) -> None:
    comparison = compare_folders(folders["near"], folders["far"])
    console = Console(width=80, color_system=None, record=True, file=open("/dev/null", "w"))  # noqa: SIM115
    console.print(comparison_table(comparison.changes, console))
    text = console.export_text()
    assert "…" not in text
    assert max(len(line) for line in text.splitlines()) <= 80
    for change in comparison.significant:
        assert change.controller in text
    assert "cross-track" in text and "[m]" in text


def test_holm_correction() -> None:
    assert holm([0.01, 0.04, 0.03, math.nan]) == pytest.approx(
        [0.03, 0.06, 0.06, math.nan], nan_ok=True
    )
    assert holm([]) == []


def test_compare_needs_result_folders(tmp_path: Path) -> None:
    with pytest.raises(InputFileError, match=r"no results\.jsonl"):
        compare_folders(tmp_path, tmp_path)
