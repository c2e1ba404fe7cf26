"""`localmotion bench` runs the episodes the compiled kinematic engine applies to on it and the
rest on the executor, says which engine ran how many, and gives the records of the scalar loop
(`--engine scalar`), metrics within 1e-12. Which engine runs an episode is decided from the
episode alone: its records, down to the bytes of its metrics, are the same inline, on a pool
of one or two workers and on Dask."""

from __future__ import annotations

import importlib.util
import json
import math
import os
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from localmotion.cli.bench import COMPILING
from localmotion.cli.main import core_commands
from localmotion.errors import UsageError
from localmotion.run.compiling import compiles_noticed
from localmotion.sweep import InlineExecutor, compared_part, load_benchmark
from localmotion.sweep.engines import BatchedExecutor
from localmotion.sweep.traces import read_traces

from .conftest import SMALL_SCENARIOS, records_by_key, write_benchmark


@pytest.fixture
def mixed_benchmark(tmp_path: Path) -> Path:
    """Two built-in controllers and a third party's (no compiled law) on two scenarios."""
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


def _bench(benchmark: Path, out: Path, *options: str) -> str:
    args = ["bench", str(benchmark), "--out", str(out), "--no-plots", *options]
    result = CliRunner().invoke(core_commands.app, args)
    assert result.exit_code == 0, result.output
    return result.output


def _close(a: object, b: object) -> bool:
    if isinstance(a, float) and isinstance(b, float):
        return math.isclose(a, b, rel_tol=1e-12, abs_tol=1e-12)
    return a == b


def test_bench_compiles_what_it_can_and_matches_the_scalar_loop(
    mixed_benchmark: Path, tmp_path: Path
) -> None:
    auto = _bench(mixed_benchmark, tmp_path / "auto", "--executor", "inline")
    scalar = _bench(
        mixed_benchmark, tmp_path / "scalar", "--executor", "inline", "--engine", "scalar"
    )
    assert "8 episodes on the compiled kinematic engine, 4 on the scalar loop" in auto
    assert "0 episodes on the compiled kinematic engine, 12 on the scalar loop" in scalar
    ours, theirs = records_by_key(tmp_path / "auto"), records_by_key(tmp_path / "scalar")
    assert ours.keys() == theirs.keys()
    for key, record in ours.items():
        other = theirs[key]
        compiled = record["controller_label"] != "heading_pursuit"
        assert record["timing"]["engine"] == ("batched" if compiled else "scalar")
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


def _metric_bytes(folder: Path) -> dict[str, bytes]:
    """Each record's compared part (status, metrics…) as bytes, by key."""
    return {
        key: json.dumps(compared_part(record), sort_keys=True).encode()
        for key, record in records_by_key(folder).items()
    }


def test_the_same_bits_on_every_executor_and_worker_count(tmp_path: Path) -> None:
    """24 episodes of one compiled controller a worker inline and on one worker, 12 on two:
    every record's metrics are the same bytes (a rule on the episodes' count per worker
    would run them on different engines, whose last bits differ)."""
    benchmark = write_benchmark(
        tmp_path,
        {
            "name": "counted",
            "controllers": ["pure_pursuit", "heading_pursuit"],
            "scenarios": SMALL_SCENARIOS,
            "seeds": list(range(12)),
            "perturbation": {"lateral_std_m": 0.1, "yaw_std_rad": 0.05},
        },
    )
    runs = {
        "inline": ("--executor", "inline"),
        "one": ("--executor", "process", "--workers", "1"),
        "two": ("--executor", "process", "--workers", "2"),
    }
    if importlib.util.find_spec("distributed") is not None:
        runs["dask"] = ("--executor", "dask", "--workers", "2")
    for name, options in runs.items():
        _bench(benchmark, tmp_path / name, *options)
    inline = _metric_bytes(tmp_path / "inline")
    assert len(inline) == 48
    for name in runs:
        assert _metric_bytes(tmp_path / name) == inline, name
        engines = {
            (r["controller_label"], r["timing"]["engine"])
            for r in records_by_key(tmp_path / name).values()
        }
        assert engines == {("pure_pursuit", "batched"), ("heading_pursuit", "scalar")}, name


def test_shares_on_the_pool_give_the_inline_records_and_traces(
    mixed_benchmark: Path, tmp_path: Path
) -> None:
    _bench(mixed_benchmark, tmp_path / "inline", "--executor", "inline")
    _bench(mixed_benchmark, tmp_path / "pool", "--workers", "2")
    inline, pool = records_by_key(tmp_path / "inline"), records_by_key(tmp_path / "pool")
    batched = [r["timing"] for r in pool.values() if r["timing"]["engine"] == "batched"]
    assert len(batched) == 8
    # each of the two workers ran a share; none ran here
    assert len({timing["pid"] for timing in batched}) == 2
    assert os.getpid() not in {timing["pid"] for timing in batched}
    traces = [read_traces(tmp_path / out, list(pool)) for out in ("inline", "pool")]
    assert traces[0].keys() == traces[1].keys() == pool.keys() == inline.keys()
    for key, columns in traces[0].items():
        assert all(np.array_equal(v, traces[1][key][n], equal_nan=True) for n, v in columns.items())


TINY_KERNELS = """
import numba

@numba.njit(cache=True)
def double(x):
    return 2.0 * x

@numba.njit(cache=True)
def triple(x):
    return 3.0 * x
"""


def test_the_compile_notice_comes_once_on_a_cache_miss_and_not_on_a_cache_load(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    (tmp_path / "tiny_kernels.py").write_text(TINY_KERNELS)  # its cache: tmp_path/__pycache__
    monkeypatch.syspath_prepend(str(tmp_path))
    import tiny_kernels  # type: ignore[import-not-found]

    notices: list[str] = []
    with compiles_noticed(lambda: notices.append("compiling")):
        assert tiny_kernels.double(1.0) + tiny_kernels.triple(1.0) == 5.0  # two compiled
    assert notices == ["compiling"]
    reloaded = importlib.reload(tiny_kernels)  # new dispatchers: numba's cache has both
    with compiles_noticed(lambda: notices.append("again")):
        assert reloaded.double(2.0) + reloaded.triple(2.0) == 10.0
    assert notices == ["compiling"]
    assert reloaded.double.stats.cache_hits and reloaded.triple.stats.cache_hits


def test_bench_says_it_compiles_only_when_numba_compiles(tmp_path: Path) -> None:
    bench = write_benchmark(
        tmp_path, {"controllers": ["pure_pursuit"], "scenarios": SMALL_SCENARIOS[:1]}
    )
    inline = ("--executor", "inline")
    _bench(bench, tmp_path / "first", *inline)  # compiles if numba's cache is empty
    second = _bench(bench, tmp_path / "second", *inline)
    assert "1 episodes on the compiled kinematic engine" in " ".join(second.split())
    assert COMPILING not in " ".join(second.split()) and "compil" not in second.split("\n")[0]
