"""Bad benchmark files fail before any episode runs, with one clear line and no traceback."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Literal

import pytest
from pydantic import Field

from localmotion import ControllerConfig, hookimpl
from localmotion.config.loading import ConfigError
from localmotion.plugins import ControllerEntry, PluginError, register_plugin
from localmotion.plugins.manager import unregister_plugin
from localmotion.sweep import load_benchmark
from localmotion.sweep.plots import file_slug

from .conftest import SHORT_RING, write_benchmark

GOOD = {"controllers": ["pure_pursuit"], "scenarios": ["lesson"]}

CASES = [
    (
        {**GOOD, "controllers": ["pure_pursiut"]},
        "controllers[0].type: Unknown controller 'pure_pursiut'. Did you mean 'pure_pursuit'?",
    ),
    (
        {**GOOD, "scenarios": ["figure_8"]},
        "scenarios[0]: 'figure_8' is neither a scenario file nor a built-in scenario.",
    ),
    (
        {**GOOD, "scenarios": [{"type": "kinematc"}]},
        "scenarios[0].type: Unknown backend 'kinematc'. Did you mean 'kinematic'?",
    ),
    ({**GOOD, "scenarios": ["missing.yaml"]}, "missing.yaml: no such file"),
    (
        {**GOOD, "controllers": [{"type": "pure_pursuit", "lookahead_m": []}]},
        "controllers[0].lookahead_m: empty grid; give one or more values",
    ),
    (
        {**GOOD, "controllers": [{"type": "pure_pursuit", "lookahead_m": [1, -2]}]},
        "controllers[0].lookahead_m: Input should be greater than 0 (got -2)",
    ),
    (
        {**GOOD, "controllers": [{"type": "pure_pursuit", "lookahead_m": [1, 1]}]},
        "controllers[0].lookahead_m: repeated value(s) 1",
    ),
    (
        {**GOOD, "controllers": [{"type": "pure_pursuit", "lookahed_m": [1, 2]}]},
        "controllers[0].lookahed_m: unknown key. Did you mean 'lookahead_m'?",
    ),
    (
        {**GOOD, "controllers": [{"type": ["pure_pursuit", "heading_pursuit"]}]},
        "controllers[0].type: expected one controller name",
    ),
    ({**GOOD, "seeds": [0, "one"]}, "seeds.1: Input should be a valid integer"),
    ({**GOOD, "controllers": [5]}, "controllers[0]: expected a controller name or a mapping"),
    ({**GOOD, "scenarios": [[1, 2]]}, "scenarios[0]: expected a built-in scenario name"),
    ({**GOOD, "seed": [0]}, "seed: unknown key. Did you mean 'seeds'?"),
    ({**GOOD, "controllers": []}, "controllers: List should have at least 1 item"),
    ({**GOOD, "speeds_mps": [1.0, -1.0]}, "speeds_mps: every speed must be > 0"),
    (
        {
            **GOOD,
            "controllers": [{"type": "pure_pursuit", "target_speed_mps": 2}],
            "speeds_mps": [1.0],
        },
        "controllers[0].target_speed_mps: also set by speeds_mps",
    ),
    (
        {**GOOD, "controllers": ["pure_pursuit", "pure_pursuit"]},
        "controllers: two entries are both called 'pure_pursuit'",
    ),
    (
        {**GOOD, "perturbation": {"lateral_std_m": -1}},
        "scenarios[0].perturbation.lateral_std_m: Input should be greater than or equal to 0",
    ),
    (
        {**GOOD, "controllers": [{"type": "pure_pursuit", "name": "=HYPERLINK(1)"}]},
        "controllers: the label '=HYPERLINK(1)' starts with '=', which a spreadsheet reads as "
        "a formula; give it another `name`",
    ),
    (
        {**GOOD, "controllers": [{"type": "pure_pursuit", "name": "@SUM(A1)"}]},
        "starts with '@', which a spreadsheet reads as a formula",
    ),
    (
        {**GOOD, "scenarios": [{"type": "kinematic", "name": "<img src=x>"}]},
        "scenarios: the label '<img src=x>' holds a control character or one of <>|`\\",
    ),
    (
        {**GOOD, "controllers": [{"type": "pure_pursuit", "name": "two\nlines"}]},
        "the label 'two\\nlines' holds a control character",
    ),
    (
        {**GOOD, "controllers": [{"type": "pure_pursuit", "name": "a|b"}]},
        "the label 'a|b' holds a control character or one of",
    ),
    (
        {**GOOD, "scenarios": [{"type": "kinematic", "name": "x" * 300}]},
        "is 300 characters long; at most 120 are allowed; give it another `name`",
    ),
    (
        {**GOOD, "scenarios": [{"file": "lesson", "set": ["vehicle.type=unicycle"]}]},
        "scenarios[0].set: expected a mapping of dotted keys to values (got [",
    ),
    (
        {**GOOD, "scenarios": [{"file": "lesson", "set": {"vehicle.wheelbse_m": 1.0}}]},
        "scenarios[0].vehicle.wheelbse_m: unknown key. Did you mean 'wheelbase_m'?",
    ),
    (
        {**GOOD, "scenarios": [{"file": "lesson", "sett": {}}]},
        "scenarios[0].sett: unknown key. Allowed with 'file': file, name, seeds, set",
    ),
]


@pytest.mark.parametrize(("data", "message"), CASES, ids=[m[:40] for _, m in CASES])
def test_a_bad_benchmark_is_a_config_error(tmp_path: Path, data: dict, message: str) -> None:
    bench = write_benchmark(tmp_path, data)
    with pytest.raises(ConfigError) as info:
        load_benchmark(bench)
    text = str(info.value)
    assert message in text
    assert "\n" not in text and text.startswith(str(bench))


def test_a_file_entry_sets_fields_of_its_scenario_as_set_does(tmp_path: Path) -> None:
    car = {"vehicle.parameters": "bmw_320i", "vehicle.type": "single_track"}
    data = {**GOOD, "scenarios": ["lesson", {"file": "lesson", "name": "car", "set": car}]}
    plan = load_benchmark(write_benchmark(tmp_path, data))
    robot, bmw = (s.config.vehicle for s in plan.episodes.scenarios)
    assert robot.type == "bicycle" and robot.wheelbase_m == 0.33
    assert bmw.type == "single_track" and bmw.parameters == "bmw_320i"
    assert bmw.max_steer_rad == robot.max_steer_rad  # kept: single_track has it too
    assert plan.notes[0] == (
        "scenario 'car': scenario.vehicle is now single_track: it keeps max_curvature_1pm, "
        "max_steer_rad; single_track has no wheelbase_m, not used"
    )


def test_the_cli_prints_one_line_exits_2_and_runs_nothing(tmp_path: Path) -> None:
    bench = write_benchmark(
        tmp_path, {"controllers": ["stanly"], "scenarios": ["lesson", "figure_eight"]}
    )
    out = tmp_path / "out"
    done = subprocess.run(
        [sys.executable, "-m", "localmotion", "bench", str(bench), "--out", str(out)],
        capture_output=True,
        text=True,
        check=False,
    )
    assert done.returncode == 2
    assert "Traceback" not in done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error:")
    assert "Unknown controller 'stanly'" in lines[0] and "Installed:" in lines[0]
    assert not out.exists()


def test_speeds_need_a_speed_field() -> None:
    class NoSpeed:
        class Config(ControllerConfig):
            type: Literal["no_speed"] = "no_speed"
            gain: float = Field(1.0, description="A gain [1].")

    class TwoSpeeds(NoSpeed):
        class Config(ControllerConfig):
            type: Literal["two_speeds"] = "two_speeds"
            cruise_speed_mps: float = Field(1.0, description="[m/s].")
            creep_speed_mps: float = Field(0.2, description="[m/s].")

    class Cruise(TwoSpeeds):
        speed_field = "cruise_speed_mps"

    class Misnamed(TwoSpeeds):
        speed_field = "cruise_speed"

    assert ControllerEntry.of(NoSpeed).speed_field is None
    assert ControllerEntry.of(TwoSpeeds).speed_field is None  # a field name alone says nothing
    assert ControllerEntry.of(Cruise).speed_field == "cruise_speed_mps"
    with pytest.raises(PluginError, match=r"'cruise_speed' is not a field.*'cruise_speed_mps'"):
        ControllerEntry.of(Misnamed)


class _NoSpeedController:
    """Steers straight ahead at a fixed speed (test only)."""

    class Config(ControllerConfig):
        """Configuration of `no_speed_field`."""

        type: Literal["no_speed_field"] = "no_speed_field"

    def __init__(self, config: ControllerConfig) -> None:
        self.config = config


class _NoSpeedPlugin:
    @hookimpl
    def localmotion_register_controllers(self, register: Callable[[type], None]) -> None:
        register(_NoSpeedController)


def test_speeds_for_a_controller_without_a_speed_field_fail_clearly(tmp_path: Path) -> None:
    register_plugin(_NoSpeedPlugin(), "test-no-speed")
    try:
        bench = write_benchmark(
            tmp_path,
            {"controllers": ["no_speed_field"], "scenarios": ["lesson"], "speeds_mps": [1.0]},
        )
        with pytest.raises(ConfigError, match=r"controller .no_speed_field.*has no speed field"):
            load_benchmark(bench)
    finally:
        unregister_plugin("test-no-speed")


def _bench_cli(tmp_path: Path, *args: str) -> subprocess.CompletedProcess[str]:
    """`localmotion bench ARGS` as `_python` runs it."""
    return _python(tmp_path, "-m", "localmotion", "bench", *args)


def _snapshot(root: Path, leave_out: Path) -> dict[str, tuple[int, int] | None]:
    """Every file (its size and mtime in ns) and folder (None) under `root`, but those under
    `leave_out`."""
    seen: dict[str, tuple[int, int] | None] = {}
    for path in root.rglob("*"):
        if path != leave_out and leave_out not in path.parents:
            stat = path.lstat()
            kept = None if path.is_dir() else (stat.st_size, stat.st_mtime_ns)
            seen[str(path.relative_to(root))] = kept
    return seen


def _python(tmp_path: Path, *args: str) -> subprocess.CompletedProcess[str]:
    """`python ARGS` in `tmp_path/cwd`, with HOME and TMPDIR under `tmp_path`."""
    for name in ("cwd", "home", "tmp"):
        (tmp_path / name).mkdir(exist_ok=True)
    env = {**os.environ, "HOME": str(tmp_path / "home"), "TMPDIR": str(tmp_path / "tmp")}
    return subprocess.run(
        [sys.executable, *args],
        capture_output=True,
        text=True,
        cwd=tmp_path / "cwd",
        env=env,
        timeout=300,
        check=False,
    )


def test_a_benchmark_writes_nothing_outside_its_output_folder(tmp_path: Path) -> None:
    bench = write_benchmark(
        tmp_path, {"controllers": ["pure_pursuit"], "scenarios": ["lesson", SHORT_RING]}
    )
    out = tmp_path / "cwd" / "out"
    # matplotlib's font cache, in the user's cache folder, is there before any run
    _python(tmp_path, "-c", "import matplotlib.font_manager")
    before = _snapshot(tmp_path, out)
    done = _bench_cli(tmp_path, str(bench), "-o", str(out), "--workers", "2")
    assert done.returncode == 0, done.stderr
    assert _snapshot(tmp_path, out) == before
    assert (out / "report.md").is_file() and (out / "results.jsonl").is_file()


SUMO_WRITES = {
    "fcd_output": (
        {"sumo": {"extra_args": ["--fcd-output", "{target}"]}},
        "scenarios[1].sumo.extra_args: --fcd-output writes a file, and a run "
        "writes only into its output folder",
    ),
    "log_in_one_argument": (
        {"sumo": {"extra_args": ["--log={target}"]}},
        "--log writes a file",
    ),
    "short_log": ({"sumo": {"extra_args": ["-l", "{target}"]}}, "--log writes a file"),
    "detector_file": (
        {"additional_files": ["{detectors}"]},
        "has <inductionLoop file='{target}'>, a file SUMO would write; a run writes only "
        "into its output folder: remove it",
    ),
}


@pytest.mark.parametrize("case", list(SUMO_WRITES))
def test_sumo_is_never_asked_to_write_outside_the_output_folder(tmp_path: Path, case: str) -> None:
    target = tmp_path / "elsewhere.xml"
    target.write_text("precious\n")
    detectors = tmp_path / "detectors.add.xml"
    detectors.write_text(
        f'<additional><inductionLoop id="d0" lane="e0_0" pos="10" period="1" file="{target}"/>'
        "</additional>\n"
    )
    fields, message = SUMO_WRITES[case]
    text = json.dumps(fields).replace("{target}", str(target))
    scenario = {**SHORT_RING, **json.loads(text.replace("{detectors}", str(detectors)))}
    bench = write_benchmark(
        tmp_path, {"controllers": ["pure_pursuit"], "scenarios": ["lesson", scenario]}
    )
    with pytest.raises(ConfigError) as error:
        load_benchmark(bench)
    assert message.replace("{target}", str(target)) in str(error.value)
    assert target.read_text() == "precious\n"


@pytest.mark.parametrize(
    "args", [["--lateral-resolution"], ["--lateral-resolution", "--no-warnings"]]
)
def test_an_extra_arg_without_its_value_is_named(args: list[str]) -> None:
    from localmotion.backends.sumo import SumoScenario

    with pytest.raises(ValueError, match=r"extra_args\n.*--lateral-resolution needs a value"):
        SumoScenario(**{**SHORT_RING, "sumo": {"extra_args": args}})


@pytest.mark.parametrize("name", ["results.jsonl", "report.md", "benchmark.json"])
def test_a_symbolic_link_in_the_output_folder_is_refused_not_followed(
    tmp_path: Path, name: str
) -> None:
    target = tmp_path / "precious.txt"
    target.write_text("precious\n")
    out = tmp_path / "cwd" / "out"
    out.mkdir(parents=True)
    (out / name).symlink_to(target)
    bench = write_benchmark(tmp_path, GOOD)
    done = _bench_cli(tmp_path, str(bench), "-o", str(out))
    assert done.returncode == 2, done.stderr
    assert done.stderr.strip() == (
        f"error: {out / name}: is a symbolic link in the output folder, and a run never "
        "writes through one; remove it or use another output folder"
    )
    assert target.read_text() == "precious\n"


def test_a_results_file_that_is_a_folder_is_one_line(tmp_path: Path) -> None:
    out = tmp_path / "cwd" / "out"
    (out / "results.jsonl").mkdir(parents=True)
    done = _bench_cli(tmp_path, str(write_benchmark(tmp_path, GOOD)), "-o", str(out))
    assert done.returncode == 2, done.stderr
    assert done.stderr.strip() == (
        f"error: {out / 'results.jsonl'}: is not a regular file; remove it or use another --out"
    )


def test_labels_that_share_a_slug_get_figure_files_of_their_own() -> None:
    labels = ["a b", "a_b", "a/b", "a  b", "a_b_"]
    slugs = [file_slug(label) for label in labels]
    assert len(set(slugs)) == len(labels)
    assert slugs[1] == "a_b"  # a label safe as it is keeps its name
    assert all(re.fullmatch(r"[A-Za-z0-9_.-]+", slug) for slug in slugs)
    assert len(file_slug("x" * 120 + "/")) < 100
