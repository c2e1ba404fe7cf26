"""Every executor gives the same records (timing aside) for the same benchmark."""

from __future__ import annotations

from pathlib import Path

import pytest
from typer.testing import CliRunner

from localmotion.cli.main import core_commands
from localmotion.sweep import compared_part, load_benchmark, run_spec
from localmotion.sweep.episodes import run_here, run_in_fresh_process

from .conftest import records_by_key


def _bench(args: list[str]) -> None:
    result = CliRunner().invoke(core_commands.app, ["bench", *args, "--no-plots"])
    assert result.exit_code == 0, result.output


def _compared(folder: Path) -> dict[str, dict]:
    return {key: compared_part(r) for key, r in records_by_key(folder).items()}


def test_dask_local_cluster_gives_the_process_pool_records(
    small_benchmark: Path, tmp_path: Path
) -> None:
    distributed = pytest.importorskip("distributed")
    _bench([str(small_benchmark), "--out", str(tmp_path / "pool"), "--workers", "2"])
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster:
        _bench(
            [
                str(small_benchmark),
                "--out",
                str(tmp_path / "dask"),
                "--executor",
                "dask",
                "--scheduler",
                cluster.scheduler_address,
            ]
        )
    pool, dask = _compared(tmp_path / "pool"), _compared(tmp_path / "dask")
    assert len(pool) == len(load_benchmark(small_benchmark).episodes)
    assert all(r["status"] == "goal" for r in pool.values())
    assert dask == pool
    # timing is kept, just outside the compared part
    assert all("wall_s" in r["timing"] for r in records_by_key(tmp_path / "dask").values())


def test_inline_executor_gives_the_process_pool_records(
    small_benchmark: Path, tmp_path: Path
) -> None:
    _bench([str(small_benchmark), "--out", str(tmp_path / "pool"), "--workers", "2"])
    _bench([str(small_benchmark), "--out", str(tmp_path / "inline"), "--executor", "inline"])
    assert _compared(tmp_path / "inline") == _compared(tmp_path / "pool")


def test_a_fresh_process_episode_equals_an_in_process_one(small_benchmark: Path) -> None:
    spec = load_benchmark(small_benchmark).episodes[0]
    here = run_here(spec)
    assert compared_part(run_in_fresh_process(spec)) == compared_part(here)
    assert compared_part(run_spec(spec)) == compared_part(here)


def test_unknown_executor_and_bad_worker_count_are_one_line_errors(small_benchmark: Path) -> None:
    for args, message in (
        (["--executor", "cloud"], "--executor: unknown 'cloud'"),
        (["--workers", "-1"], "--workers must be at least 1"),
        (["--executor", "dask"], "needs a scheduler address"),
    ):
        result = CliRunner().invoke(core_commands.app, ["bench", str(small_benchmark), *args])
        assert result.exit_code != 0
        assert message in str(result.exception)
