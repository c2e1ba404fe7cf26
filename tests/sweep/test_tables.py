"""The benchmark's terminal tables fit the console: at 80 columns no cell is cut, wider
consoles get more columns, and piped output claims no colour."""

from __future__ import annotations

import io
from pathlib import Path

import pytest
from rich.console import Console
from typer.testing import CliRunner

from localmotion.cli.main import core_commands
from localmotion.cli.tables import comparison_table, summary_table
from localmotion.sweep.compare import Change
from localmotion.sweep.summary import format_value, summarize

from .conftest import SMALL_SCENARIOS, write_benchmark

LABELS = [
    "pure_pursuit(lookahead_m=0.5, target_speed_mps=13.89)",
    "adaptive_pure_pursuit",
    "regulated_pure_pursuit",
    "stanley",
]


def _records() -> list[dict]:
    records = []
    for k, label in enumerate(LABELS):
        for seed in range(3):
            records.append(
                {
                    "key": f"{k}-{seed}",
                    "scenario_label": "motorway_merge",
                    "controller_label": label,
                    "seed": seed,
                    "status": "goal" if k or seed else "collision",
                    "metrics": {
                        "rms_cross_track_m": 0.012345 * (k + 1),
                        "max_cross_track_m": 0.98765 * (k + 1),
                        "rms_heading_error_rad": 0.0012 * (seed + 1),
                        "rms_steer_rate_radps": 5.2 / (k + 1),
                        "steer_rate_reversals_per_s": 12.5 / (k + 1),
                        "time_to_goal_s": 123.456 + seed,
                        "completion": 0.999,
                        "distance_m": 1234.5,
                        "duration_s": 123.4,
                        "collisions": 0,
                    },
                    "timing": {"mean_compute_us": 12345.6},
                }
            )
    return records


def _render(table_of, width: int, colour: bool) -> str:  # type: ignore[no-untyped-def]
    file = io.StringIO()
    console = Console(
        width=width, file=file, color_system="truecolor" if colour else None, force_terminal=colour
    )
    console.print(table_of(console))
    return file.getvalue()


@pytest.mark.parametrize("width", [80, 100, 140])
def test_the_summary_fits_without_cut_cells(width: int) -> None:
    cells = summarize(_records(), LABELS, ["motorway_merge"])
    text = _render(lambda console: summary_table(cells, console), width, colour=False)
    assert "…" not in text
    assert max(len(line) for line in text.splitlines()) <= width
    for cell in cells:
        assert format_value(cell.stats["rms_cross_track_m"].mean) in text
    assert "1/3" not in text and "2/3" in text  # the collision is counted
    for word in ("adaptive_pure_pursuit", "regulated_pure_pursuit", "[m]", "[rad/s]"):
        assert word in text
    # a grid label wraps between its words, never within one
    for word in ("pure_pursuit(", "lookahead_m=0.5,", "target_speed_mps=13.89)"):
        assert word in text


def test_a_wider_console_gets_more_columns() -> None:
    cells = summarize(_records(), LABELS, ["motorway_merge"])
    narrow = _render(lambda console: summary_table(cells, console), 80, colour=False)
    wide = _render(lambda console: summary_table(cells, console), 160, colour=False)
    assert "compute" not in narrow and "compute" in wide
    assert "12346" in wide  # compute time per tick, µs (4 digits, plain)


def test_colour_is_claimed_only_with_colour() -> None:
    cells = summarize(_records(), LABELS, ["motorway_merge"])
    piped = _render(lambda console: summary_table(cells, console), 100, colour=False)
    coloured = _render(lambda console: summary_table(cells, console), 100, colour=True)
    assert "green" not in piped and "\x1b[" not in piped
    assert "best per scenario in green" in coloured and "\x1b[" in coloured


def test_the_comparison_fits_without_cut_cells() -> None:
    changes = [
        Change(
            "motorway_merge",
            label,
            metric,
            0.0123,
            0.0456,
            0.0333,
            0.00123,
            0.0678,
            1e-4,
            3.2e-3,
            10,
        )
        for label in LABELS
        for metric in ("rms_cross_track_m", "rms_steer_rate_radps", "goal")
    ]
    for width in (80, 120):
        text = _render(lambda console: comparison_table(changes, console), width, colour=False)
        assert "…" not in text
        assert max(len(line) for line in text.splitlines()) <= width
        row = next(line for line in text.splitlines() if "goal share" in line).split()
        at = row.index("0.01230")
        assert row[at : at + 4] == ["0.01230", "0.04560", "+271%", "better"]  # A, B kept at 80
        assert ("0.0012 to 0.068" in text and "0.0032" in text) == (width == 120)


def test_numbers_are_compact_and_missing_values_are_one_mark() -> None:
    assert [format_value(v) for v in (0.0612345, 1.3149, 57.44, 1234.5, 0.00012, 2.5e6)] == [
        "0.06123",
        "1.315",
        "57.44",
        "1234",
        "1.20e-4",
        "2.50e6",
    ]
    assert format_value(0.0612345, 2) == "0.061"
    assert {format_value(v) for v in (None, float("nan"), float("inf"))} == {"–"}


def test_a_large_sweep_prints_a_bounded_summary(tmp_path: Path) -> None:
    """30 lookahead values on one scenario: the terminal shows the best 12, and says where
    the other 18 are."""
    bench = write_benchmark(
        tmp_path,
        {
            "controllers": [
                {"type": "pure_pursuit", "lookahead_m": [0.3 + 0.05 * k for k in range(30)]}
            ],
            "scenarios": [SMALL_SCENARIOS[0]],
            "seeds": [0, 1],
        },
    )
    result = CliRunner().invoke(
        core_commands.app, ["bench", str(bench), "--out", str(tmp_path / "out"), "--no-plots"]
    )
    assert result.exit_code == 0, result.output
    rows = [line for line in result.output.splitlines() if line.startswith("pure_pursuit(")]
    assert len(rows) == 12
    assert "… and 18 more controller x scenario rows in " in " ".join(result.output.split())
    assert len((tmp_path / "out" / "summary.csv").read_text().splitlines()) == 1 + 30
