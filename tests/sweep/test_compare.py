"""`localmotion compare A B`: episodes paired by (scenario, controller, seed), per cell the
change with a simultaneous t interval and the test it implies; unmatched episodes in one
line; a gate (`--fail-on`), JSON and CSV output, setup warnings, stale records left out."""

from __future__ import annotations

import csv
import importlib.util
import io
import json
import math
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from rich.console import Console
from typer.testing import CliRunner, Result

from localmotion.cli.main import core_commands, main
from localmotion.cli.tables import comparison_table
from localmotion.errors import InputFileError
from localmotion.plugins import backends
from localmotion.run.scenarios import bundled_sumo_scenarios
from localmotion.sweep import ProcessExecutor, compare_folders, load_benchmark, run_benchmark
from localmotion.sweep.compare import NO_CHANGE, NO_SPREAD, setup_differences
from localmotion.sweep.summary import MAIN_METRICS

from .conftest import SMALL_SCENARIOS, write_benchmark

HAS_SUMO = "sumo" in backends() and all(importlib.util.find_spec(m) for m in ("libsumo", "sumolib"))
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
        "near_plus": _run(root, "near_plus", _lookahead(0.6, list(range(10)))),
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
    assert "simultaneous 95% t intervals" in lines[-1]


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


def test_compare_needs_result_folders(tmp_path: Path) -> None:
    with pytest.raises(InputFileError, match=r"no results\.jsonl"):
        compare_folders(tmp_path, tmp_path)


def _compare(*args: str) -> Result:
    return CliRunner().invoke(core_commands.app, ["compare", *args])


def test_identical_reruns_pass_the_gate_as_no_change(folders: dict[str, Path]) -> None:
    result = _compare(
        str(folders["near"]), str(folders["near_again"]), "--fail-on", "rms_cross_track_m"
    )
    assert result.exit_code == 0, result.output
    assert "No change: the 10 episodes in both folders are identical." in result.output
    assert "regression" not in result.output and "warning" not in result.output


def test_a_worse_metric_fails_the_gate_and_a_better_one_passes(folders: dict[str, Path]) -> None:
    near, far = str(folders["near"]), str(folders["far"])
    worse = _compare(near, far, "--fail-on", "rms_cross_track_m,goal")
    assert worse.exit_code == 1, worse.output
    lines = [line for line in worse.stderr.splitlines() if line.startswith("regression: ")]
    assert len(lines) == 2  # both scenarios
    assert all("rms_cross_track_m of pp on short_" in line for line in lines)
    assert "worse; threshold 5%" in lines[0]
    better = _compare(far, near, "--fail-on", "rms_cross_track_m")
    assert better.exit_code == 0, better.output
    assert "better" in better.stdout
    # a threshold above the change lets it through
    percent = max(c.percent for c in compare_folders(folders["near"], folders["far"]).changes)
    above = _compare(near, far, "--fail-on", "rms_cross_track_m", "--threshold", f"{percent + 1}")
    assert above.exit_code == 0, above.output


def test_the_setups_are_checked_by_label(folders: dict[str, Path]) -> None:
    result = _compare(str(folders["near"]), str(folders["far"]))
    assert "warning: the two setups differ in 1 field: controller 'pp': lookahead_m 0.6 → 1.5" in (
        result.stderr
    )
    result = _compare(str(folders["seeds_a"]), str(folders["near"]))
    assert "warning" not in result.stderr  # no label in common: nothing to compare


def test_json_and_csv_hold_every_change(folders: dict[str, Path]) -> None:
    near, far = str(folders["near"]), str(folders["far"])
    comparison = compare_folders(folders["near"], folders["far"])
    result = _compare(near, far, "--format", "json", "--fail-on", "rms_cross_track_m")
    assert result.exit_code == 1
    document = json.loads(result.stdout)
    assert len(document["changes"]) == len(comparison.changes)
    assert document["tests"] == comparison.tests
    assert {r["metric"] for r in document["regressions"]} == {"rms_cross_track_m"}
    assert "Bonferroni" in document["method"]
    rms = next(c for c in document["changes"] if c["metric"] == "rms_cross_track_m")
    assert rms["verdict"] == "worse" and rms["percent"] > 0 and rms["low"] > 0
    rows = list(csv.DictReader(io.StringIO(_compare(near, far, "--format", "csv").stdout)))
    assert len(rows) == len(comparison.changes)
    assert float(rows[0]["mean_a"]) == comparison.changes[0].mean_a  # full precision


@pytest.mark.parametrize(
    ("option", "value", "message"),
    [
        ("--fail-on", "rms_crosstrack", "--fail-on: unknown metric 'rms_crosstrack'; choose from"),
        ("--threshold", "-3%", "--threshold: '-3%' is not a percentage >= 0"),
        ("--format", "xml", "--format: unknown 'xml'; choose one of table, json, csv"),
    ],
)
def test_bad_options_are_one_line(
    folders: dict[str, Path],
    option: str,
    value: str,
    message: str,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    argv = ["localmotion", "compare", str(folders["near"]), str(folders["far"]), option, value]
    monkeypatch.setattr(sys, "argv", argv)
    with pytest.raises(SystemExit) as exit_info:
        main()
    stderr = capsys.readouterr().err
    assert exit_info.value.code == 2
    assert stderr.count("\n") == 1 and stderr.startswith("error: ") and message in stderr


def _write_records(folder: Path, rows: list[tuple[str, int, dict[str, float]]]) -> Path:
    """A results folder of synthesised records: (controller, seed, metrics) on `road`."""
    folder.mkdir()
    with (folder / "results.jsonl").open("w") as handle:
        for controller, seed, metrics in rows:
            record = {
                "key": f"{controller}-{seed}",
                "scenario_label": "road",
                "controller_label": controller,
                "seed": seed,
                "status": "goal",
                "metrics": metrics,
            }
            handle.write(json.dumps(record) + "\n")
    return folder


def test_an_episode_whose_status_changed_is_listed_whatever_its_cell_s_test_says(
    tmp_path: Path,
) -> None:
    """One seed of six leaves the road in B: not significant in its cell (a paired t of 1.0
    over 6 seeds), and the table of changes shows nothing by default, so the episode is listed
    on a line of its own (the JSON holds every one)."""
    rows = [(c, s, {"rms_cross_track_m": 0.1}) for c in ("pp", "stanley") for s in range(6)]
    a = _write_records(tmp_path / "a", rows)
    b = _write_records(tmp_path / "b", rows)
    records = [json.loads(line) for line in (b / "results.jsonl").read_text().splitlines()]
    records[2]["status"] = "off_road"  # pp, seed 2
    (b / "results.jsonl").write_text("".join(json.dumps(r) + "\n" for r in records))
    comparison = compare_folders(a, b)
    assert comparison.status_changes == [("road", "pp", 2, "goal", "off_road")]
    assert not comparison.significant
    result = _compare(str(a), str(b))
    assert result.exit_code == 0, result.output
    assert "Status changed in 1 of the paired episodes:\n  road / pp seed 2: goal → off_road\n" in (
        result.output
    )
    document = json.loads(_compare(str(a), str(b), "--format", "json").output)
    assert document["status_changes"] == [
        {"scenario": "road", "controller": "pp", "seed": 2, "a": "goal", "b": "off_road"}
    ]
    assert "Status changed" not in _compare(str(a), str(a)).output


def test_harder_braking_in_traffic_is_a_change_and_can_fail_the_gate(tmp_path: Path) -> None:
    """The same tracking in B, but one or two hard brakes in each episode where A had none: a
    planner's change that makes the ego brake harder in traffic is shown, and gated on."""
    a = _write_records(
        tmp_path / "a", [("pp", s, {"rms_cross_track_m": 0.1, "hard_brakes": 0}) for s in range(6)]
    )
    b = _write_records(
        tmp_path / "b",
        [("pp", s, {"rms_cross_track_m": 0.1, "hard_brakes": 1 + s % 2}) for s in range(6)],
    )
    (change,) = [c for c in compare_folders(a, b).changes if c.metric == "hard_brakes"]
    assert change.change == pytest.approx(1.5) and change.significant and change.worse
    result = _compare(str(a), str(b), "--fail-on", "hard_brakes")
    assert result.exit_code == 1, result.output
    assert "regression: hard_brakes of pp on road: " in result.stderr
    assert "hard brakes" in result.stdout and "worse" in result.stdout


def test_constant_samples_are_not_an_exact_change(tmp_path: Path) -> None:
    """Time to goal 20.00 s on every seed of A and 20.02 s on every seed of B: no spread, so
    no test and no p = 0; the change is still shown and a threshold applies."""
    a = _write_records(tmp_path / "a", [("pp", s, {"time_to_goal_s": 20.0}) for s in range(3)])
    b = _write_records(tmp_path / "b", [("pp", s, {"time_to_goal_s": 20.02}) for s in range(3, 6)])
    (change,) = [c for c in compare_folders(a, b).changes if c.metric == "time_to_goal_s"]
    assert change.untested == NO_SPREAD and not change.tested and not change.significant
    assert math.isnan(change.p_value) and change.change == pytest.approx(0.02)
    args = [str(a), str(b), "--fail-on", "time_to_goal_s"]
    assert _compare(*args).exit_code == 0  # +0.1 %, below the default 5 %
    assert _compare(*args, "--threshold", "0.05%").exit_code == 1
    same = compare_folders(a, a)
    assert {c.untested for c in same.changes} == {NO_CHANGE} and same.identical


def test_other_seeds_are_called_significant_in_at_most_5_percent_of_cells(
    tmp_path: Path,
) -> None:
    """Six comparisons of one configuration with itself on other seeds (0-4 against 5-9,
    10-14 against 15-19, …): no real change, so at most 5 % of the tested cells may be
    called significant."""
    data = {
        "controllers": ["pure_pursuit", "stanley"],
        "scenarios": SMALL_SCENARIOS,
        "seeds": list(range(60)),
        "perturbation": {"lateral_std_m": 0.3, "yaw_std_rad": 0.1},
    }
    lines = (_run(tmp_path, "all", data) / "results.jsonl").read_text().splitlines(keepends=True)
    tested = significant = 0
    for first in range(0, 60, 10):
        for name, seeds in (("a", range(first, first + 5)), ("b", range(first + 5, first + 10))):
            folder = tmp_path / f"{name}{first}"
            folder.mkdir()
            mine = [line for line in lines if json.loads(line)["seed"] in seeds]
            (folder / "results.jsonl").write_text("".join(mine))
        comparison = compare_folders(tmp_path / f"a{first}", tmp_path / f"b{first}")
        tested += comparison.tests
        significant += len(comparison.significant)
    assert tested >= 6 * 2 * 2 * 5  # comparisons x scenarios x controllers x metrics
    assert significant <= 0.05 * tested


@pytest.mark.skipif(not HAS_SUMO, reason="needs libsumo and sumolib")
def test_a_single_seed_sumo_regression_fails_the_gate(tmp_path: Path) -> None:
    """Stanley on the bundled SUMO ring, one traffic seed: a weaker gain (the change made
    here) multiplies the cross-track error; with one seed there is no test, but the change
    is shown and fails `--fail-on rms_cross_track_m`. The same run twice is no change."""
    ring = next(p for p in bundled_sumo_scenarios() if p.stem == "ring")

    def ring_run(name: str, gain: float) -> str:
        data = {
            "controllers": [{"type": "stanley", "gain": gain}],
            "scenarios": [{"file": str(ring), "seeds": [0]}],
        }
        return str(_run(tmp_path, name, data))

    before, after, again = ring_run("before", 2.5), ring_run("after", 0.3), ring_run("again", 2.5)
    result = _compare(before, after, "--fail-on", "rms_cross_track_m")
    assert result.exit_code == 1, result.output
    assert "regression: rms_cross_track_m of stanley on ring: " in result.stderr
    assert "1 seed: no test" in result.stdout
    assert "controller 'stanley': gain 2.5 → 0.3" in result.stderr
    same = _compare(before, again, "--fail-on", "rms_cross_track_m")
    assert same.exit_code == 0, same.output
    assert "No change: the 1 episodes in both folders are identical." in same.stdout


def test_records_of_an_earlier_benchmark_file_are_left_out(
    folders: dict[str, Path], tmp_path: Path
) -> None:
    """A folder that ran lookahead 0.6 and then, after an edit, 1.5: its current records
    are the 1.5 ones, however the file orders them."""
    edited = tmp_path / "edited"
    shutil.copytree(folders["near"], edited)
    data = _lookahead(1.5, [0, 1, 2, 3, 4])
    run_benchmark(
        load_benchmark(write_benchmark(tmp_path, data)), edited, ProcessExecutor(2), trace_ticks=0
    )
    comparison = compare_folders(edited, folders["far"])
    assert comparison.identical and comparison.stale == (10, 0)
    result = _compare(str(edited), str(folders["far"]))
    assert "note: 10 records in A are not of its benchmark" in result.stderr


def _synthetic(folder: Path, episodes: int, shift: float) -> None:
    """`episodes` records: 100 controllers x 2 scenarios x seeds, metrics from the seed."""
    folder.mkdir()
    rng = np.random.default_rng(int(shift * 1000))
    noise = rng.normal(size=episodes)
    seeds = episodes // 200
    with (folder / "results.jsonl").open("w") as handle:
        for index in range(episodes):
            scenario, rest = divmod(index, 100 * seeds)
            controller, seed = divmod(rest, seeds)
            metrics = {m: 1.0 + shift + 0.1 * noise[index] for m in MAIN_METRICS}
            record = {
                "key": f"k{index}",
                "scenario_label": f"scenario{scenario}",
                "controller_label": f"controller{controller}",
                "seed": seed,
                "status": "goal",
                "metrics": {**metrics, "completion": 1.0},
            }
            handle.write(json.dumps(record) + "\n")


def test_compare_of_200000_episodes_stays_under_1_gb(tmp_path: Path) -> None:
    """Memory is linear in episodes and small per episode (peak RSS of a fresh process: its
    VmHWM, not `ru_maxrss`, which Linux carries over from the forking pytest worker)."""
    _synthetic(tmp_path / "a", 200_000, 0.0)
    _synthetic(tmp_path / "b", 200_000, 0.01)
    script = (
        "import sys\n"
        "from pathlib import Path\n"
        "from localmotion.sweep import compare_folders\n"
        "c = compare_folders(Path(sys.argv[1]), Path(sys.argv[2]))\n"
        "peak = next(line for line in open('/proc/self/status') if line.startswith('VmHWM'))\n"
        "print(c.pairs, c.tests, peak.split()[1])\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", script, str(tmp_path / "a"), str(tmp_path / "b")],
        capture_output=True,
        text=True,
        check=True,
    )
    pairs, tests, peak_kib = map(int, done.stdout.split())
    assert pairs == 200_000 and tests == 200 * 6  # cells x metrics with a spread
    assert peak_kib < 1024**2, f"peak RSS {peak_kib / 1024:.0f} MiB"
    assert done.stderr == ""  # no warning from SciPy either


def test_setup_differences_name_the_perturbation_and_the_input_files() -> None:
    """The README's pitfall: two folders whose scenarios share a label but not the start
    perturbation, or whose network file changed, are named field by field; the same files
    in another checkout (another folder) are the same setup."""

    def plan(std_m: float, folder: str, network: str) -> dict:
        scenario = {"type": "sumo", "perturbation": {"lateral_std_m": std_m}}
        return {
            "scenarios": [
                {
                    "label": "ring",
                    "config": scenario,
                    "files": {f"{folder}/ring.net.xml": network, f"{folder}/ring.rou.xml": "r1"},
                }
            ],
            "controllers": [{"label": "pp", "config": {"type": "pure_pursuit"}}],
        }

    assert setup_differences(plan(0.15, "/a", "n1"), plan(0.15, "/b", "n1")) == []
    assert setup_differences(plan(0.15, "/a", "n1"), plan(0.2, "/b", "n2")) == [
        "scenario 'ring': files.ring.net.xml n1 → n2",
        "scenario 'ring': perturbation.lateral_std_m 0.15 → 0.2",
    ]


@pytest.mark.parametrize("missing", ["scenario_label", "controller_label", "status", "seed"])
def test_a_record_without_a_field_is_one_line(tmp_path: Path, missing: str) -> None:
    folder = _write_records(tmp_path / "a", [("pp", 0, {"rms_cross_track_m": 0.1})])
    record = json.loads((folder / "results.jsonl").read_text())
    if missing == "status":  # a line without a status is no record at all (the store's rule)
        record[missing] = 3
    else:
        del record[missing]
    (folder / "results.jsonl").write_text(json.dumps(record) + "\n")
    with pytest.raises(InputFileError, match=f"record 'pp-0' has no {missing}"):
        compare_folders(folder, folder)


def test_identical_pairs_with_extra_seeds_are_no_change(folders: dict[str, Path]) -> None:
    """B repeats A's seeds 0–4 and adds 5 more: what pairs did not change."""
    result = _compare(str(folders["near"]), str(folders["near_plus"]))
    assert result.exit_code == 0, result.output
    assert (
        "No change: the 10 episodes in both folders are identical (10 more are in one folder only)."
        in " ".join(result.output.split())
    )
