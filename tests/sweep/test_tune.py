"""`localmotion tune`: search space from the controller's fields, a study that improves on the
defaults and writes a run file `localmotion run` accepts, and resuming a killed study."""

from __future__ import annotations

import csv
import json
import math
import os
import re
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import optuna
import pytest
import yaml

from localmotion.errors import ConfigError, MissingExtraError, UsageError
from localmotion.sweep import InlineExecutor, load_benchmark
from localmotion.sweep.tune import import_optuna, run_tune
from localmotion.sweep.tunereport import write_tune_report
from localmotion.sweep.tunespec import load_tune, resolve_tune

from .conftest import SMALL_SCENARIOS

LOCALMOTION = [sys.executable, "-m", "localmotion"]

# Shorter lookaheads track the short curve more closely: a few trials beat the defaults.
SMALL_TUNE = {
    "name": "small",
    "controller": "pure_pursuit",
    "scenarios": [SMALL_SCENARIOS[0]],
    "parameters": {
        "lookahead_m": {"low": 0.3, "high": 0.8},
        "lookahead_gain_s": {"low": 0.0, "high": 0.8},
    },
    "constraints": [
        {"metric": "goal_reached", "aggregate": "min", "ge": 1},
        {"metric": "rms_steer_rate_radps", "aggregate": "max", "le": 1.0},
    ],
    "trials": 5,
    "sampler": "random",
}


def _write(folder: Path, data: dict, name: str = "tune.yaml") -> Path:
    file = folder / name
    file.write_text(yaml.safe_dump(data, sort_keys=False))
    return file


def _resolve(**changes: object) -> object:
    return resolve_tune({**SMALL_TUNE, **changes}, Path.cwd(), "t")


def test_space_comes_from_the_field_constraints_and_defaults() -> None:
    plan = resolve_tune({"controller": "pure_pursuit", "scenarios": ["s_curve"]}, Path.cwd(), "t")
    space = {dim.name: dim for dim in plan.space}
    # law parameters only: no speed, goal or cusp settings
    assert list(space) == ["lookahead_m", "lookahead_gain_s", "max_lookahead_m"]
    # gt=0, default 0.8: a decade either side, log scale
    assert (space["lookahead_m"].low, space["lookahead_m"].high) == pytest.approx((0.08, 8.0))
    assert space["lookahead_m"].log
    # ge=0 is a closed lower bound: the range starts there, on a linear scale
    assert (space["lookahead_gain_s"].low, space["lookahead_gain_s"].high) == (0.0, 8.0)
    assert not space["lookahead_gain_s"].log
    stanley = resolve_tune({"controller": "stanley", "scenarios": ["s_curve"]}, Path.cwd(), "t")
    dims = {dim.name: dim for dim in stanley.space}
    assert dims["reference"].choices == ("front_axle", "pose")
    assert dims["max_steer_rad"].high < math.pi / 2  # lt = π/2 is exclusive
    assert "yaw_rate_gain_s" not in dims  # default 0 and no upper bound: left out, with a note
    assert any("yaw_rate_gain_s" in note for note in stanley.notes)


def test_a_listed_field_takes_its_bounds_from_the_tune_file_or_the_field() -> None:
    plan = _resolve(controller="stanley", parameters=["goal_tolerance_m", "max_steer_rad"])
    dims = {dim.name: dim for dim in plan.space}
    assert dims["goal_tolerance_m"].low == pytest.approx(0.02)
    assert dims["max_steer_rad"].low > 0 and dims["max_steer_rad"].high < math.pi / 2


def test_the_documented_tune_file_resolves_as_described() -> None:
    page = (Path(__file__).resolve().parents[2] / "docs" / "tuning.md").read_text()
    block = re.search(r"```yaml\n(name: pp-bends.*?)```", page, flags=re.S)
    assert block is not None
    plan = resolve_tune(yaml.safe_load(block.group(1)), Path.cwd(), "example")
    assert [d.name for d in plan.space] == ["lookahead_m", "lookahead_gain_s", "max_lookahead_m"]
    assert [d.log for d in plan.space] == [True, False, True]
    assert len(plan.episodes) == 3 and plan.trials == 60


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"parameters": ["lookahed_m"]}, "parameters.lookahed_m: .*Did you mean 'lookahead_m'"),
        ({"parameters": {"lookahead_m": {"low": 0.0}}}, r"parameters.lookahead_m.low: 0.0 is not"),
        (
            {"controller": {"type": "pure_pursuit", "lookahead_m": 1.0}},
            "controller.lookahead_m: also in parameters",
        ),
        ({"controller": "pure_pursit"}, "controller.type: .*Did you mean 'pure_pursuit'"),
        ({"constraints": [{"metric": "goal_reached"}]}, "constraints.0: .*exactly one of le"),
        ({"parameters": {"lookahead_m": {"low": 2, "high": 1}}}, "low .* must be <= high"),
        ({"trials": 0}, "trials: .*greater than or equal to 1"),
    ],
)
def test_bad_tune_files_are_one_line_errors(changes: dict, message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        _resolve(**changes)


def test_a_bad_seed_is_the_benchmarks_one_line_error(tmp_path: Path) -> None:
    """Tune's seeds follow the bench file's rule (an integer in [0, MAX_SEED], not a string)."""
    tune = _write(tmp_path, {**SMALL_TUNE, "seeds": [0, "3"]})
    command = [*LOCALMOTION, "tune", str(tune), "-o", str(tmp_path / "out")]
    done = subprocess.run(command, capture_output=True, text=True, check=False)
    assert done.returncode == 2, done.stderr
    assert (
        done.stderr.strip() == f"error: {tune}: seeds.1: Input should be a valid integer (got '3')"
    )
    assert not (tmp_path / "out").exists()


def test_an_unknown_metric_is_reported_before_the_study(tmp_path: Path) -> None:
    plan = _resolve(objective={"metric": "rms_cross_trak_m"})
    with pytest.raises(ConfigError, match=r"objective.metric: .*Did you mean 'rms_cross_track_m'"):
        run_tune(plan, tmp_path / "out", InlineExecutor(), 1)


def test_a_tiny_budget_beats_the_defaults_and_writes_a_run_file(tmp_path: Path) -> None:
    plan = load_tune(_write(tmp_path, SMALL_TUNE))
    out = tmp_path / "out"
    run = run_tune(plan, out, InlineExecutor(), batch_size=2)
    assert len(run.trials) == 5
    assert run.trials[0].user_attrs.get("defaults") and run.trials[0].value == run.baseline.value
    assert run.best is not None and run.best.value < 0.9 * run.baseline.value
    files = write_tune_report(run, out)
    rows = list(csv.DictReader(files["trials"].open()))
    assert [int(r["trial"]) for r in rows] == [t.number for t in run.trials]
    assert {"lookahead_m", "lookahead_gain_s", "feasible", "objective"} <= set(rows[0])
    for kind in ("history", "importance"):
        assert files[kind].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # the run file reproduces the best trial's objective through `localmotion run`
    done = subprocess.run(
        [*LOCALMOTION, "run", str(files["best"]), "-o", str(tmp_path / "run"), "--no-plot"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    metrics = json.loads((tmp_path / "run" / "metrics.json").read_text())["metrics"]
    assert metrics["rms_cross_track_m"] == pytest.approx(run.best.value, rel=1e-12)
    check = load_benchmark(files["bench"])
    assert check.controllers == ("defaults", "tuned") and len(check.episodes) == 2


def test_a_study_of_another_setup_is_not_resumed(tmp_path: Path) -> None:
    out = tmp_path / "out"
    run_tune(_resolve(trials=1), out, InlineExecutor(), 1)
    other = _resolve(trials=1, parameters={"lookahead_m": {"low": 0.3, "high": 0.7}})
    with pytest.raises(UsageError, match="holds a study of another setup"):
        run_tune(other, out, InlineExecutor(), 1)


def test_without_optuna_the_tune_extra_is_named(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "optuna", None)  # `import optuna` now raises ImportError
    with pytest.raises(MissingExtraError, match=r"localmotion\[tune\]"):
        import_optuna()


def _count_completed(db: Path) -> int:
    """Completed trials in the study file, read without writing (the tune run owns it)."""
    try:
        with sqlite3.connect(f"file:{db}?mode=ro", uri=True) as connection:
            query = "SELECT count(*) FROM trials WHERE state = 'COMPLETE'"
            return int(connection.execute(query).fetchone()[0])
    except sqlite3.OperationalError:  # not created yet
        return 0


def _completed(storage: str, name: str) -> dict[int, tuple[dict, float]]:
    study = optuna.load_study(study_name=name, storage=storage)
    states = (optuna.trial.TrialState.COMPLETE,)
    return {t.number: (t.params, t.value) for t in study.get_trials(states=states)}


def test_a_killed_study_resumes_without_losing_trials(tmp_path: Path) -> None:
    slow = {**SMALL_SCENARIOS[0], "time_limit_s": 60.0, "path": {"type": "figure_eight"}}
    # Trials long enough (scalar loop, 6 seeds each) that the kill lands between the third
    # and the last, whatever the machine's speed or load.
    data = {**SMALL_TUNE, "scenarios": [slow], "seeds": list(range(6)), "trials": 12}
    tune = _write(tmp_path, data)
    out = tmp_path / "out"
    storage = f"sqlite:///{out / 'study.db'}"
    command = [*LOCALMOTION, "tune", str(tune), "-o", str(out), "--executor", "inline"]
    command += ["--batch", "1", "--no-plots", "--engine", "scalar"]
    proc = subprocess.Popen(
        command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True
    )
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and proc.poll() is None:
            if _count_completed(out / "study.db") >= 3:
                break
            time.sleep(0.05)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    before = _completed(storage, "small")
    study = optuna.load_study(study_name="small", storage=storage)
    running = [t.params for t in study.get_trials(states=(optuna.trial.TrialState.RUNNING,))]
    assert 3 <= len(before) < 12, "the kill must land part-way through"

    done = subprocess.run(command, capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stderr
    assert f"resuming: {len(before)} of 12 trials already completed" in done.stdout
    after = _completed(storage, "small")
    assert len(after) == 12
    assert {n: after[n] for n in before} == before  # every earlier trial kept as it was
    study = optuna.load_study(study_name="small", storage=storage)
    assert not study.get_trials(states=(optuna.trial.TrialState.RUNNING,))
    # a trial cut off by the kill is run again with the parameters it had drawn (the kill may
    # land between two of its suggestions: then the rest are drawn anew)
    rerun = [p for n, (p, _) in after.items() if n not in before]
    for params in running:
        assert any(params.items() <= p.items() for p in rerun), (params, rerun)


def test_the_benchmark_tune_file_resolves() -> None:
    bench = Path(__file__).resolve().parents[2] / "bench" / "tune_pure_pursuit.yaml"
    plan = load_tune(bench)
    assert [d.name for d in plan.space] == ["lookahead_m", "lookahead_gain_s", "max_lookahead_m"]
    assert plan.constraints[1].describe() == "max(rms_steer_rate_radps) <= 0.05"
