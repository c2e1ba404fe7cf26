"""`localmotion bench` runs the episodes the batched kinematic engine applies to in lockstep
and the rest on the executor, says which engine ran how many, and gives the records of the
scalar loop (`--engine scalar`), metrics within 1e-9; split in shares over the pool's workers
the batched engine gives the records it gives inline. A controller with too few episodes for
the lockstep to pay goes to the scalar loop (`BATCH_FROM`, lowered here so small benchmarks
test the batched engine)."""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from localmotion.cli.main import core_commands
from localmotion.errors import UsageError
from localmotion.sweep import InlineExecutor, compared_part, engines, load_benchmark
from localmotion.sweep.engines import BatchedExecutor
from localmotion.sweep.traces import read_traces

from .conftest import SMALL_SCENARIOS, records_by_key, write_benchmark


@pytest.fixture(autouse=True)
def every_group_batched(monkeypatch: pytest.MonkeyPatch) -> None:
    """The batched engine for a group of any size (decided in this process, for every
    executor)."""
    monkeypatch.setattr(engines, "BATCH_FROM", 1)


@pytest.fixture
def mixed_benchmark(tmp_path: Path) -> Path:
    """Two built-in controllers and a third party's (no batched law) on two scenarios."""
    return write_benchmark(
        tmp_path,
        {
            "name": "mixed",
            "controllers": ["pure_pursuit", "stanley", "heading_pursuit"],
            "scenarios": SMALL_SCENARIOS,
            "seeds": [0, 1],
            "perturbation": {"lateral_std_m": 0.1, "yaw_std_rad": 0.05},
        },
    )


def _bench(benchmark: Path, out: Path, engine: str) -> str:
    args = ["bench", str(benchmark), "--out", str(out), "--no-plots", "--engine", engine]
    result = CliRunner().invoke(core_commands.app, [*args, "--executor", "inline"])
    assert result.exit_code == 0, result.output
    return result.output


def _close(a: object, b: object) -> bool:
    if isinstance(a, float) and isinstance(b, float):
        return math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-9)
    return a == b


def test_bench_batches_what_it_can_and_matches_the_scalar_loop(
    mixed_benchmark: Path, tmp_path: Path
) -> None:
    auto = _bench(mixed_benchmark, tmp_path / "auto", "auto")
    scalar = _bench(mixed_benchmark, tmp_path / "scalar", "scalar")
    assert "8 episodes on the batched kinematic engine, 4 on the scalar loop" in auto
    assert "0 episodes on the batched kinematic engine, 12 on the scalar loop" in scalar
    ours, theirs = records_by_key(tmp_path / "auto"), records_by_key(tmp_path / "scalar")
    assert ours.keys() == theirs.keys()
    for key, record in ours.items():
        other = theirs[key]
        batched = record["controller_label"] != "heading_pursuit"
        assert record["timing"]["engine"] == ("batched" if batched else "scalar")
        assert other["timing"]["engine"] == "scalar"
        assert record["status"] == other["status"] == "goal"
        differ = {
            name: (value, other["metrics"][name])
            for name, value in record["metrics"].items()
            if not _close(value, other["metrics"][name])
        }
        assert not differ, f"{record['controller_label']} on {record['scenario_label']}: {differ}"


def test_batchable_episodes_are_gathered_from_the_stream_in_chunks(
    mixed_benchmark: Path,
) -> None:
    specs = load_benchmark(mixed_benchmark).episodes
    runner = BatchedExecutor(InlineExecutor(), chunk=3)
    records = list(runner.run(iter(specs), 0))
    assert sorted(r["key"] for r in records) == sorted(spec.key for spec in specs)
    assert runner.engines == {"batched": 8, "scalar": 4}


def test_an_unknown_engine_is_a_usage_error() -> None:
    with pytest.raises(UsageError, match="--engine: unknown 'fast'; choose auto or scalar"):
        BatchedExecutor(InlineExecutor(), "fast")


def test_batched_shares_on_the_pool_give_the_inline_records(
    mixed_benchmark: Path, tmp_path: Path
) -> None:
    args = ["bench", str(mixed_benchmark), "--no-plots"]
    for out, executor in (("inline", ["--executor", "inline"]), ("pool", ["--workers", "2"])):
        result = CliRunner().invoke(
            core_commands.app, [*args, "--out", str(tmp_path / out), *executor]
        )
        assert result.exit_code == 0, result.output
    inline, pool = records_by_key(tmp_path / "inline"), records_by_key(tmp_path / "pool")
    assert {k: compared_part(r) for k, r in pool.items()} == {
        k: compared_part(r) for k, r in inline.items()
    }
    batched = [r["timing"] for r in pool.values() if r["timing"]["engine"] == "batched"]
    assert len(batched) == 8
    # each of the two workers stepped a share; none ran here
    assert len({timing["pid"] for timing in batched}) == 2
    assert os.getpid() not in {timing["pid"] for timing in batched}
    traces = [read_traces(tmp_path / out, list(pool)) for out in ("inline", "pool")]
    assert traces[0].keys() == traces[1].keys() == pool.keys()
    for key, columns in traces[0].items():
        assert all(np.array_equal(v, traces[1][key][n], equal_nan=True) for n, v in columns.items())


def test_a_controller_with_few_episodes_runs_on_the_scalar_loop(
    mixed_benchmark: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Four episodes each of pure_pursuit and stanley: from 4 a worker they are batched,
    under it they run on the scalar loop, each record saying so."""
    specs = load_benchmark(mixed_benchmark).episodes
    for least, expected in ((4, {"batched": 8, "scalar": 4}), (5, {"scalar": 12})):
        monkeypatch.setattr(engines, "BATCH_FROM", least)
        runner = BatchedExecutor(InlineExecutor())
        records = list(runner.run(iter(specs), 0))
        assert runner.engines == expected, least
        engines_by_controller = {(r["controller_label"], r["timing"]["engine"]) for r in records}
        batched = "batched" if least == 4 else "scalar"
        assert engines_by_controller == {
            ("pure_pursuit", batched),
            ("stanley", batched),
            ("heading_pursuit", "scalar"),
        }
