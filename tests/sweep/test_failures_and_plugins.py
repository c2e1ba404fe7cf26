"""Failing episodes are recorded and do not stop the rest; third-party controllers and
optional backends behave as a user of the benchmark expects."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from pathlib import Path
from typing import ClassVar, Literal

import pytest
from typer.testing import CliRunner

from localmotion import (
    Command,
    ControllerConfig,
    VehicleSpec,
    VehicleState,
    hookimpl,
)
from localmotion import Path as RefPath
from localmotion.cli.main import core_commands
from localmotion.config.loading import ConfigError
from localmotion.errors import LocalmotionError
from localmotion.interfaces import ScenarioConfig
from localmotion.plugins import register_plugin
from localmotion.plugins.manager import unregister_plugin
from localmotion.sweep import InlineExecutor, load_benchmark, run_benchmark

from .conftest import SMALL_SCENARIOS, records_by_key, write_benchmark


class _Crashing:
    """Drives straight on, then raises 0.5 s into the episode (test only)."""

    class Config(ControllerConfig):
        """Configuration of `crashing`."""

        type: Literal["crashing"] = "crashing"

    def __init__(self, config: ControllerConfig) -> None:
        self.config = config

    def reset(self, path: RefPath, vehicle: VehicleSpec) -> None:
        """Nothing to remember."""

    def compute(self, state: VehicleState) -> Command:
        if state.time_s >= 0.5:
            raise RuntimeError("the crashing controller gave up")
        return Command(1.0, 0.0)


class _CrashingPlugin:
    @hookimpl
    def localmotion_register_controllers(self, register: Callable[[type], None]) -> None:
        register(_Crashing)


@pytest.fixture
def crashing_controller() -> Iterator[None]:
    """The `crashing` controller, registered in this process."""
    register_plugin(_CrashingPlugin(), "test-crashing")
    yield
    unregister_plugin("test-crashing")


@pytest.mark.usefixtures("crashing_controller")
def test_a_failing_episode_is_recorded_and_the_others_complete(tmp_path: Path) -> None:
    bench = write_benchmark(
        tmp_path,
        {
            "controllers": ["pure_pursuit", "crashing"],
            "scenarios": SMALL_SCENARIOS,
            "seeds": [0, 1],
        },
    )
    out = tmp_path / "out"
    args = ["bench", str(bench), "--out", str(out), "--executor", "inline"]  # sees the plugin
    result = CliRunner().invoke(core_commands.app, args)
    assert result.exit_code == 1, result.output  # failures are reported in the exit code
    records = list(records_by_key(out).values())
    assert len(records) == 8
    failed = [r for r in records if r["controller_label"] == "crashing"]
    assert len(failed) == 4
    assert all(r["status"] == "error" for r in failed)
    message = "controller 'crashing' compute: raised RuntimeError: the crashing controller gave up"
    assert all(r["error"] == message for r in failed)
    assert all(r["status"] == "goal" for r in records if r["controller_label"] != "crashing")
    report = (out / "report.md").read_text()
    assert "## Errors" in report and f"4× {failed[0]['error']}" in report
    assert "4 failed" in result.output
    # the crashing controller reached no goal: it is not ranked, and listed last
    assert "| – | crashing | 0/2 |" in report


def test_a_controller_of_another_distribution_is_benchmarked_by_name(tmp_path: Path) -> None:
    bench = write_benchmark(
        tmp_path,
        {
            "controllers": ["heading_pursuit", "pure_pursuit"],
            "scenarios": [SMALL_SCENARIOS[0]],
            "speeds_mps": [0.8, 1.2],
        },
    )
    plan = load_benchmark(bench)
    assert plan.controllers == (
        "heading_pursuit(speed_mps=0.8)",
        "heading_pursuit(speed_mps=1.2)",
        "pure_pursuit(target_speed_mps=0.8)",
        "pure_pursuit(target_speed_mps=1.2)",
    )
    run = run_benchmark(plan, tmp_path / "out", InlineExecutor())
    by_label = {r["controller_label"]: r for r in run.records}
    assert all(r["status"] == "goal" for r in run.records)
    slow, fast = (
        by_label["heading_pursuit(speed_mps=0.8)"],
        by_label["heading_pursuit(speed_mps=1.2)"],
    )
    assert slow["metrics"]["time_to_goal_s"] > fast["metrics"]["time_to_goal_s"]
    speeds = {spec.controller_label: spec.controller.get("speed_mps") for spec in plan.episodes}
    assert speeds["heading_pursuit(speed_mps=0.8)"] == 0.8


def test_a_parameter_grid_expands_to_one_controller_per_value(tmp_path: Path) -> None:
    bench = write_benchmark(
        tmp_path,
        {
            "controllers": [
                {"type": "pure_pursuit", "lookahead_m": [0.5, 1.0, 2.0], "max_lookahead_m": 3.0}
            ],
            "scenarios": ["lesson", "figure_eight"],
            "seeds": [0, 1],
        },
    )
    plan = load_benchmark(bench)
    assert plan.controllers == tuple(f"pure_pursuit(lookahead_m={v})" for v in (0.5, 1, 2))
    assert len(plan.episodes) == 3 * 2 * 2
    assert sorted({e.controller["lookahead_m"] for e in plan.episodes}) == [0.5, 1.0, 2.0]
    assert {e.controller["max_lookahead_m"] for e in plan.episodes} == {3.0}


def test_a_scenario_file_relative_to_the_benchmark_file(tmp_path: Path) -> None:
    (tmp_path / "scenarios").mkdir()
    (tmp_path / "scenarios" / "lane.yaml").write_text(
        "scenario:\n  type: kinematic\n  path: {type: lane_change, lead_m: 2.0}\n"
    )
    bench = write_benchmark(
        tmp_path, {"controllers": ["pure_pursuit"], "scenarios": ["scenarios/lane.yaml"]}
    )
    plan = load_benchmark(bench)
    assert plan.scenarios == ("lane",)
    assert plan.episodes[0].scenario["path"]["lead_m"] == 2.0


class _FancySim:
    """A backend whose simulator module is not installed (test only)."""

    class Scenario(ScenarioConfig):
        type: Literal["fancy_sim"] = "fancy_sim"

    extra: ClassVar[str] = "fancy"
    requires: ClassVar[tuple[str, ...]] = ("no_such_mod",)


class _FancyPlugin:
    @hookimpl
    def localmotion_register_backends(self, register: Callable[[type], None]) -> None:
        register(_FancySim)


@pytest.fixture
def fancy_sim() -> Iterator[None]:
    """Registers `fancy_sim`, a backend that declares a module this machine lacks."""
    register_plugin(_FancyPlugin(), "test-fancy-sim")
    yield
    unregister_plugin("test-fancy-sim")


@pytest.mark.usefixtures("fancy_sim")
def test_a_backend_whose_extra_is_missing_is_skipped_with_a_message(tmp_path: Path) -> None:
    bench = write_benchmark(
        tmp_path,
        {
            "controllers": ["pure_pursuit"],
            "scenarios": ["lesson", {"type": "fancy_sim", "name": "road"}],
        },
    )
    plan = load_benchmark(bench)
    assert plan.scenarios == ("lesson",)
    assert len(plan.skipped) == 1
    assert "'road' skipped" in plan.skipped[0]
    assert "pip install 'localmotion[fancy]'" in plan.skipped[0]
    run = run_benchmark(plan, tmp_path / "out", InlineExecutor())
    assert len(run.records) == 1


@pytest.mark.usefixtures("fancy_sim")
def test_only_unavailable_backends_is_an_error(tmp_path: Path) -> None:
    bench = write_benchmark(
        tmp_path, {"controllers": ["pure_pursuit"], "scenarios": [{"type": "fancy_sim"}]}
    )
    with pytest.raises(ConfigError, match="no scenario can run here: scenario 'fancy_sim_0'"):
        load_benchmark(bench)


def test_a_toml_benchmark_equals_its_yaml_twin(tmp_path: Path) -> None:
    yaml_file = write_benchmark(
        tmp_path,
        {
            "controllers": [{"type": "pure_pursuit", "lookahead_m": [0.5, 1.0]}],
            "scenarios": ["lesson", {"type": "kinematic", "path": {"type": "circle"}}],
            "seeds": [3, 4],
        },
    )
    toml_file = tmp_path / "bench.toml"
    toml_file.write_text(
        'seeds = [3, 4]\nscenarios = ["lesson", {type = "kinematic", path = {type = "circle"}}]\n'
        '[[controllers]]\ntype = "pure_pursuit"\nlookahead_m = [0.5, 1.0]\n'
    )
    keys = [spec.key for spec in load_benchmark(yaml_file).episodes]
    assert [spec.key for spec in load_benchmark(toml_file).episodes] == keys
    assert len(keys) == 8


class _Wrong:
    """Fails in the method and the way `Config.how` names (test only)."""

    class Config(ControllerConfig):
        """Configuration of `wrong`."""

        type: Literal["wrong"] = "wrong"
        how: str = "none"

    def __init__(self, config: ControllerConfig) -> None:
        self.config = config
        if self.config.how == "init":  # type: ignore[attr-defined]
            raise ValueError("no such gain")

    def reset(self, path: RefPath, vehicle: VehicleSpec) -> None:
        if self.config.how == "reset":  # type: ignore[attr-defined]
            raise KeyError("path")
        if self.config.how == "exit_in_reset":  # type: ignore[attr-defined]
            raise SystemExit("bye")

    def compute(self, state: VehicleState) -> Command:
        how = self.config.how  # type: ignore[attr-defined]
        returned = {"none": None, "tuple": (1.0, 0.0), "string": "go"}
        if how == "exit":
            raise SystemExit(3)
        return returned.get(how, Command(1.0, 0.0))  # type: ignore[return-value]


class _WrongPlugin:
    @hookimpl
    def localmotion_register_controllers(self, register: Callable[[type], None]) -> None:
        register(_Wrong)


WRONG_CASES = {
    "none": "controller 'wrong' compute: returned NoneType None; a Command was expected",
    "tuple": "controller 'wrong' compute: returned tuple (1.0, 0.0); a Command was expected",
    "string": "controller 'wrong' compute: returned str 'go'; a Command was expected",
    "reset": "controller 'wrong' reset: raised KeyError: 'path'",
    "init": "controller 'wrong' __init__: raised ValueError: no such gain",
    "exit": "controller 'wrong' compute: raised SystemExit: 3",
    "exit_in_reset": "controller 'wrong' reset: raised SystemExit: bye",
}


@pytest.fixture
def wrong_controller() -> Iterator[None]:
    """The `wrong` controller, registered in this process."""
    register_plugin(_WrongPlugin(), "test-wrong")
    yield
    unregister_plugin("test-wrong")


@pytest.mark.usefixtures("wrong_controller")
def test_a_misbehaving_controller_is_named_with_its_method(tmp_path: Path) -> None:
    bench = write_benchmark(
        tmp_path,
        {
            "controllers": [{"type": "wrong", "how": how, "name": how} for how in WRONG_CASES],
            "scenarios": [SMALL_SCENARIOS[0]],
        },
    )
    run = run_benchmark(load_benchmark(bench), tmp_path / "out", InlineExecutor())
    errors = {r["controller_label"]: r["error"] for r in run.records}
    assert errors == WRONG_CASES


@pytest.mark.usefixtures("wrong_controller")
@pytest.mark.parametrize("how", ["reset", "init"])
def test_run_names_a_controller_that_raises_while_setting_up(tmp_path: Path, how: str) -> None:
    (tmp_path / "run.yaml").write_text(
        f"scenario: {{type: kinematic}}\ncontroller: {{type: wrong, how: {how}}}\n"
    )
    args = ["run", str(tmp_path / "run.yaml"), "-o", str(tmp_path / "out"), "--no-plot"]
    result = CliRunner().invoke(core_commands.app, args)
    assert isinstance(result.exception, LocalmotionError)
    assert str(result.exception) == WRONG_CASES[how]
