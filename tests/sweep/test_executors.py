"""Every executor gives the same records (timing aside) for the same benchmark; Dask without
an address runs a local cluster; a scheduler that cannot be reached fails fast and cleanly;
killing the benchmark leaves no process behind."""

from __future__ import annotations

import os
import re
import signal
import socket
import subprocess
import sys
import time
from collections import Counter
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from localmotion.cli.main import core_commands
from localmotion.errors import UsageError
from localmotion.plugins.manager import reload_plugins
from localmotion.sweep import (
    DaskExecutor,
    ProcessExecutor,
    compared_part,
    executors,
    load_benchmark,
    run_benchmark,
    run_spec,
)
from localmotion.sweep.episodes import FRESH_GRACE_S, EpisodeSpec, run_here, run_in_fresh_process
from localmotion.sweep.executors import ChunkSizer, batched_shares
from localmotion.sweep.traces import read_traces

from .conftest import SMALL_SCENARIOS, records_by_key, write_benchmark

LOCALMOTION = [sys.executable, "-m", "localmotion"]


def _bench(args: list[str]) -> str:
    result = CliRunner().invoke(core_commands.app, ["bench", *args, "--no-plots"])
    assert result.exit_code == 0, result.output
    return result.output


def _compared(folder: Path) -> dict[str, dict]:
    return {key: compared_part(r) for key, r in records_by_key(folder).items()}


def test_dask_without_an_address_runs_a_local_cluster_and_matches_the_pool(
    small_benchmark: Path, tmp_path: Path
) -> None:
    pytest.importorskip("distributed")
    scalar = ["--engine", "scalar"]  # every episode on the executor, none batched here
    _bench([str(small_benchmark), "--out", str(tmp_path / "pool"), "--workers", "2", *scalar])
    on_dask = ["--executor", "dask", "-w", "2", *scalar]
    output = _bench([str(small_benchmark), "--out", str(tmp_path / "dask"), *on_dask])
    assert "Dask local cluster started; dashboard: http://" in output
    pool, dask = _compared(tmp_path / "pool"), _compared(tmp_path / "dask")
    assert len(pool) == len(load_benchmark(small_benchmark).episodes)
    assert all(r["status"] == "goal" for r in pool.values())
    assert dask == pool
    # episodes ran on the cluster's worker processes, not here
    pids = {r["timing"]["pid"] for r in records_by_key(tmp_path / "dask").values()}
    assert os.getpid() not in pids
    # the traces are the same too
    keys = list(pool)
    traces_pool, traces_dask = (
        read_traces(tmp_path / "pool", keys),
        read_traces(tmp_path / "dask", keys),
    )
    assert set(traces_pool) == set(keys)
    for key in keys:
        for column, values in traces_pool[key].items():
            np.testing.assert_array_equal(values, traces_dask[key][column], err_msg=column)


def _quiet() -> tuple[bool, str | None]:
    """In a Dask worker: whether it samples stacks, and its malloc trim threshold."""
    import dask

    profiling = bool(dask.config.get("distributed.worker.profile.enabled"))
    return profiling, os.environ.get("MALLOC_TRIM_THRESHOLD_")


def test_dask_steps_batched_shares_on_quiet_workers(small_benchmark: Path, tmp_path: Path) -> None:
    pytest.importorskip("distributed")
    _bench([str(small_benchmark), "--out", str(tmp_path / "inline"), "--executor", "inline"])
    _bench([str(small_benchmark), "--out", str(tmp_path / "dask"), "--executor", "dask", "-w", "2"])
    assert _compared(tmp_path / "dask") == _compared(tmp_path / "inline")
    timings = [r["timing"] for r in records_by_key(tmp_path / "dask").values()]
    assert {t["engine"] for t in timings} == {"batched"}
    assert len({t["pid"] for t in timings}) == 2 and os.getpid() not in {t["pid"] for t in timings}
    executor = DaskExecutor(None, 1)
    try:
        executor.connect()
        assert list(executor.client.run(_quiet).values()) == [(False, None)]
    finally:
        executor.close()


def test_dask_with_an_address_uses_that_cluster(small_benchmark: Path, tmp_path: Path) -> None:
    distributed = pytest.importorskip("distributed")
    scalar = ["--engine", "scalar"]  # every episode on the executor, none batched here
    _bench(
        [str(small_benchmark), "--out", str(tmp_path / "inline"), "--executor", "inline", *scalar]
    )
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster:
        args = ["--executor", "dask", "--scheduler", cluster.scheduler_address, *scalar]
        _bench([str(small_benchmark), "--out", str(tmp_path / "dask"), *args])
    assert _compared(tmp_path / "dask") == _compared(tmp_path / "inline")


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def test_an_unreachable_scheduler_is_one_line_and_leaves_nothing(
    small_benchmark: Path, tmp_path: Path
) -> None:
    pytest.importorskip("distributed")
    out = tmp_path / "out"
    address = f"tcp://127.0.0.1:{_free_port()}"  # nothing listens there
    done = subprocess.run(
        [
            *LOCALMOTION,
            "bench",
            str(small_benchmark),
            "-o",
            str(out),
            "--executor",
            "dask",
            "--scheduler",
            address,
        ],
        capture_output=True,
        text=True,
        check=False,
    )
    assert done.returncode == 2, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"error: --scheduler {address}: cannot reach")
    assert "Traceback" not in done.stderr
    assert not out.exists()


def test_a_refused_scheduler_fails_before_dask_is_even_imported() -> None:
    # what keeps the error fast (bench/README.md has the measured time): a refused TCP
    # connection is seen at once, and any other wait is bounded by CONNECT_TIMEOUT_S
    code = (
        "import sys\n"
        "from localmotion.sweep.executors import CONNECT_TIMEOUT_S, DaskExecutor, ExecutorError\n"
        f"executor = DaskExecutor('tcp://127.0.0.1:{_free_port()}')\n"
        "try:\n"
        "    executor.connect()\n"
        "except ExecutorError as exc:\n"
        "    print('distributed' in sys.modules, CONNECT_TIMEOUT_S, exc)\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    imported, timeout, message = done.stdout.split(" ", 2)
    assert imported == "False" and float(timeout) <= 3.0
    assert "cannot reach a Dask scheduler" in message


def test_a_scheduler_that_is_not_an_address_is_a_one_line_error(small_benchmark: Path) -> None:
    result = CliRunner().invoke(
        core_commands.app,
        ["bench", str(small_benchmark), "--executor", "dask", "--scheduler", "not a url"],
    )
    assert result.exit_code != 0
    assert "'--scheduler': 'not a url' is not a scheduler address" in str(result.exception)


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
    there = run_in_fresh_process(spec)["trace"]
    assert there.keys() == here["trace"].keys()
    for name, values in here["trace"].items():
        np.testing.assert_array_equal(there[name], values, err_msg=name)


def test_chunks_grow_to_the_target_duration() -> None:
    sizer = ChunkSizer()
    assert sizer.size() == 1  # nothing known yet
    for _ in range(10):
        sizer.observe({"timing": {"wall_s": 0.01}})
    assert sizer.size() == 25  # 0.25 s of 10 ms episodes
    for _ in range(100):
        sizer.observe({"timing": {"wall_s": 2.0}})
    assert sizer.size() == 1


def test_bad_executor_options_are_one_line_errors(small_benchmark: Path) -> None:
    for args, message in (
        (["--executor", "cloud"], "--executor: unknown 'cloud'"),
        (["--workers", "-1"], "--workers must be at least 1 (got -1)"),
        (["--workers", "0"], "--workers must be at least 1 (got 0)"),
        (["--traces", "some"], "--traces: unknown 'some'"),
    ):
        result = CliRunner().invoke(core_commands.app, ["bench", str(small_benchmark), *args])
        assert result.exit_code != 0
        assert message in str(result.exception)


def _slow_benchmark(folder: Path) -> Path:
    """Episodes of a few seconds each, so a kill lands mid-episode."""
    return write_benchmark(
        folder,
        {
            "controllers": ["pure_pursuit", "stanley"],
            "scenarios": [
                {
                    "type": "kinematic",
                    "name": "long_circle",
                    "time_limit_s": 600.0,
                    "path": {"type": "circle", "radius_m": 60.0},
                }
            ],
            "seeds": [0, 1, 2],
        },
    )


def _descendants(pid: int) -> list:  # type: ignore[type-arg]
    psutil = pytest.importorskip("psutil")
    return psutil.Process(pid).children(recursive=True)


@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM], ids=["SIGKILL", "SIGTERM"])
def test_killing_the_benchmark_leaves_no_process_behind(tmp_path: Path, sig: int) -> None:
    psutil = pytest.importorskip("psutil")
    bench = _slow_benchmark(tmp_path)
    out = tmp_path / "out"
    command = [*LOCALMOTION, "bench", str(bench), "-o", str(out), "--workers", "2", "--no-plots"]
    command += ["--engine", "scalar"]  # the episodes on the pool's workers
    proc = subprocess.Popen(
        command,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.monotonic() + 60
    children: list = []
    while time.monotonic() < deadline:  # both workers started (and the resource tracker)
        children = _descendants(proc.pid)
        if sum("spawn_main" in " ".join(c.cmdline()) for c in children) >= 2:
            break
        time.sleep(0.05)
    assert len(children) >= 2, children
    time.sleep(0.5)  # the workers are in their first episodes
    proc.send_signal(sig)
    _, stderr = proc.communicate(timeout=30)  # end-of-file: nobody holds the pipes
    time.sleep(5)
    alive = [c for c in children if c.is_running() and c.status() != psutil.STATUS_ZOMBIE]
    assert alive == [], [c.cmdline() for c in alive]
    if sig == signal.SIGTERM:
        assert proc.returncode == 143
        lines = stderr.strip().splitlines()
        assert lines[-1].startswith("terminated: finished episodes are in ")
        assert "Traceback" not in stderr


def test_the_pool_calls_jobs_on_its_workers_in_job_order() -> None:
    pool = ProcessExecutor(2)
    try:
        assert pool.call([(abs, (-k,)) for k in range(7)]) == list(range(7))
        pids = set(pool.call([(os.getpid, ())] * 6))
        assert os.getpid() not in pids and 1 <= len(pids) <= 2
        with pytest.raises(RuntimeError, match=r"(?s)int failed in a worker:.*ValueError"):
            pool.call([(int, ("not a number",))])
        assert pool.call([(abs, (-3,))]) == [3]  # the pool still works
    finally:
        pool.close()


def test_figures_drawn_on_the_pool_are_the_inline_ones(
    small_benchmark: Path, tmp_path: Path
) -> None:
    for out, executor in (("inline", ["--executor", "inline"]), ("pool", ["--workers", "2"])):
        args = ["bench", str(small_benchmark), "--out", str(tmp_path / out), *executor]
        result = CliRunner().invoke(core_commands.app, args)
        assert result.exit_code == 0, result.output
    names = sorted(p.name for p in (tmp_path / "inline" / "plots").glob("*.png"))
    assert len(names) == 4  # metrics, pareto and one per scenario
    assert names == sorted(p.name for p in (tmp_path / "pool" / "plots").glob("*.png"))
    for name in names:
        drawn = [(tmp_path / out / "plots" / name).read_bytes() for out in ("inline", "pool")]
        assert drawn[0] == drawn[1], name
    report = (tmp_path / "pool" / "report.md").read_text()
    assert all(f"(plots/{name})" in report for name in names)


def test_jobs_run_here_while_the_workers_have_episodes_outstanding(
    small_benchmark: Path,
) -> None:
    specs = list(load_benchmark(small_benchmark).episodes)
    pool = ProcessExecutor(1)
    try:
        records = pool.run_batched(specs, 0)  # the share is sent, its records not yet read
        assert pool.call([(os.getpid, ())]) == [os.getpid()]
        assert sorted(r["key"] for r in records) == sorted(s.key for s in specs)
    finally:
        pool.close()


# A third-party controller installed as a distribution on a temporary path, so that the
# pool's spawned workers (which get this process's sys.path) load it from its entry point.
MISBEHAVING = '''
import ctypes
import signal
import time
from typing import Literal

from localmotion import Command, ControllerConfig, hookimpl


class Misbehaving:
    """Drives straight on, then misbehaves as `Config.how` says (test only)."""

    class Config(ControllerConfig):
        type: Literal["misbehaving"] = "misbehaving"
        how: str = "spin"  # spin | deaf_spin | sleep_in_reset | interrupt | segfault

    def __init__(self, config):
        self.config = config

    def reset(self, path, vehicle):
        if self.config.how == "sleep_in_reset":
            time.sleep(1e6)

    def compute(self, state):
        how = self.config.how
        if state.time_s >= 0.2 and how == "spin":
            while True:
                pass
        if state.time_s >= 0.2 and how == "segfault":
            ctypes.string_at(0)
        if state.time_s >= 0.2 and how == "interrupt":
            raise KeyboardInterrupt
        if state.time_s >= 0.2 and how == "deaf_spin":  # its own timer cannot reach it
            signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGALRM})
            while True:
                pass
        return Command(1.0, 0.0)


@hookimpl
def localmotion_register_controllers(register):
    register(Misbehaving)
'''


@pytest.fixture
def misbehaving(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Iterator[None]:
    """The `misbehaving` controller, installed (entry point and all) on sys.path."""
    site = tmp_path / "site"
    info = site / "misbehaving-1.0.dist-info"
    info.mkdir(parents=True)
    (site / "misbehaving_plugin.py").write_text(MISBEHAVING)
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: misbehaving\nVersion: 1.0\n")
    (info / "entry_points.txt").write_text("[localmotion]\nmisbehaving = misbehaving_plugin\n")
    monkeypatch.syspath_prepend(str(site))
    reload_plugins()
    yield
    monkeypatch.undo()
    reload_plugins()


def _misbehaving_benchmark(folder: Path, how: str, seeds: int = 2) -> Path:
    return write_benchmark(
        folder,
        {
            "controllers": [{"type": "misbehaving", "how": how}, "pure_pursuit"],
            "scenarios": [SMALL_SCENARIOS[0]],
            "seeds": list(range(seeds)),
        },
    )


@pytest.mark.usefixtures("misbehaving")
@pytest.mark.parametrize(
    ("executor", "how"),
    [("process", "spin"), ("inline", "spin"), ("process", "sleep_in_reset"), ("dask", "spin")],
)
def test_a_hanging_controller_is_recorded_as_timed_out_and_the_others_complete(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, executor: str, how: str
) -> None:
    if executor == "dask":
        pytest.importorskip("distributed")
        # A local cluster's worker processes find the plugin on PYTHONPATH.
        paths = [str(tmp_path / "site"), os.environ.get("PYTHONPATH", "")]
        monkeypatch.setenv("PYTHONPATH", os.pathsep.join(p for p in paths if p))
    bench = _misbehaving_benchmark(tmp_path, how)
    out = tmp_path / "out"
    args = ["bench", str(bench), "-o", str(out), "--no-plots", "--engine", "scalar"]
    args += ["--executor", executor, "--workers", "2", "--episode-timeout", "1.5"]
    result = CliRunner().invoke(core_commands.app, args)
    assert result.exit_code == 1, result.output
    records = list(records_by_key(out).values())
    assert len(records) == 4
    hung = [r for r in records if r["controller_label"] != "pure_pursuit"]
    assert [r["error"] for r in hung] == ["timed out after 1.5 s"] * 2
    # Ended by its timer, or else by the kill its executor promises (a child interpreter's start,
    # counted in the wall time on Dask, takes seconds on a loaded machine).
    grace_s = FRESH_GRACE_S if executor == "dask" else executors.KILL_GRACE_S
    assert all(1.5 <= r["timing"]["wall_s"] < 1.5 + grace_s for r in hung)
    assert {r["status"] for r in records if r not in hung} == {"goal"}


@pytest.mark.usefixtures("misbehaving")
def test_a_worker_its_own_timer_cannot_reach_is_killed_and_the_episode_timed_out(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    psutil = pytest.importorskip("psutil")
    monkeypatch.setattr(executors, "KILL_GRACE_S", 0.5)
    plan = load_benchmark(_misbehaving_benchmark(tmp_path, "deaf_spin"))
    pool = ProcessExecutor(2, limit_s=1.0)
    try:
        run = run_benchmark(plan, tmp_path / "out", pool, trace_ticks=0)
        assert len(pool._pool) <= 2
    finally:
        pool.close()
    by_status = Counter((r["controller_label"], r["status"], r["error"]) for r in run.records)
    assert by_status == {
        ("misbehaving", "error", "timed out after 1 s"): 2,
        ("pure_pursuit", "goal", None): 2,
    }
    assert pool.worker_deaths == 0  # killed for its episode, not dead
    workers = [c for c in psutil.Process().children() if "spawn_main" in " ".join(c.cmdline())]
    assert workers == []


def test_a_stopped_worker_is_replaced_and_its_episode_rerun(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    psutil = pytest.importorskip("psutil")
    monkeypatch.setattr(executors, "HEARTBEAT_TIMEOUT_S", 1.5)
    plan = load_benchmark(_slow_benchmark(tmp_path))  # 6 episodes of a few seconds
    pool = ProcessExecutor(2)
    stopped: list[int] = []

    def stop_one(record: dict) -> None:
        if not stopped:  # the other worker, in its next episode
            other = [w.process.pid for w in pool._pool if w.process.pid != record["timing"]["pid"]]
            os.kill(other[0], signal.SIGSTOP)
            stopped.append(other[0])

    try:
        run = run_benchmark(plan, tmp_path / "out", pool, on_record=stop_one, trace_ticks=0)
    finally:
        pool.close()
    assert len(run.records) == 6 and {r["status"] for r in run.records} == {"goal"}
    assert pool.worker_deaths == 1
    assert not psutil.pid_exists(stopped[0]) or (
        psutil.Process(stopped[0]).status() == psutil.STATUS_ZOMBIE
    )


@pytest.mark.usefixtures("misbehaving")
def test_run_ends_a_hanging_episode_at_its_limit(tmp_path: Path) -> None:
    (tmp_path / "run.yaml").write_text(
        "scenario: {type: kinematic, time_limit_s: 20}\ncontroller: {type: misbehaving}\n"
    )
    args = ["run", str(tmp_path / "run.yaml"), "-o", str(tmp_path / "out"), "--no-plot"]
    result = CliRunner().invoke(core_commands.app, [*args, "--episode-timeout", "1"])
    assert result.exit_code == 1, result.output
    assert "episode failed: timed out after 1 s" in result.output
    (tmp_path / "run.yaml").write_text(
        "scenario: {type: kinematic}\ncontroller: {type: misbehaving, how: sleep_in_reset}\n"
    )
    result = CliRunner().invoke(core_commands.app, [*args, "--episode-timeout", "1"])
    assert isinstance(result.exception, UsageError)
    assert str(result.exception) == "misbehaving on run: timed out after 1 s before its first tick"


def test_the_episode_timeout_must_be_a_positive_number(small_benchmark: Path) -> None:
    for value in ("0", "-1", "nan", "inf"):
        args = ["bench", str(small_benchmark), "--episode-timeout", value]
        result = CliRunner().invoke(core_commands.app, args)
        assert "is not a positive number of seconds" in str(result.exception), value


def test_workers_are_capped_by_the_episodes(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    psutil = pytest.importorskip("psutil")
    started: list[int] = []
    real_staff = ProcessExecutor._staff

    def staff(pool: ProcessExecutor) -> None:  # the real method, counting what it started
        real_staff(pool)
        started.extend(w.process.pid for w in pool._pool if w.process.pid not in started)

    monkeypatch.setattr(ProcessExecutor, "_staff", staff)
    bench = write_benchmark(tmp_path, {"controllers": ["pure_pursuit"], "scenarios": ["lesson"]})
    args = ["bench", str(bench), "-o", str(tmp_path / "out"), "--workers", "16", "--no-plots"]
    result = CliRunner().invoke(core_commands.app, args)
    assert result.exit_code == 0, result.output
    assert len(started) == 1
    assert not any(psutil.pid_exists(pid) for pid in started)


@pytest.mark.usefixtures("misbehaving")
def test_an_interrupt_raised_in_a_worker_is_recorded_without_a_traceback(tmp_path: Path) -> None:
    bench = _misbehaving_benchmark(tmp_path, "interrupt", seeds=1)
    out = tmp_path / "out"
    command = [*LOCALMOTION, "bench", str(bench), "-o", str(out), "--no-plots", "-w", "1"]
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}  # the plugin's site too
    done = subprocess.run(
        [*command, "--engine", "scalar"], capture_output=True, text=True, env=env, check=False
    )
    assert done.returncode == 1, done.stderr
    assert "Traceback" not in done.stderr + done.stdout
    errors = {r["controller_label"]: r["error"] for r in records_by_key(out).values()}
    assert errors["pure_pursuit"] is None
    # the worker it ended was replaced; its episode, rerun apart, ended the same way
    assert re.fullmatch(r"worker process exited -?\d+: KeyboardInterrupt", errors["misbehaving"])


@pytest.mark.usefixtures("misbehaving")
def test_a_crash_in_native_code_during_run_says_where(tmp_path: Path) -> None:
    (tmp_path / "run.yaml").write_text(
        "scenario: {type: kinematic}\ncontroller: {type: misbehaving, how: segfault}\n"
    )
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}  # the plugin's site too
    command = [*LOCALMOTION, "run", "run.yaml", "-o", "out", "--no-plot"]
    done = subprocess.run(
        command, capture_output=True, text=True, env=env, cwd=tmp_path, check=False
    )
    assert done.returncode == -signal.SIGSEGV
    assert "Fatal Python error: Segmentation fault" in done.stderr
    assert 'misbehaving_plugin.py", line' in done.stderr and "in compute" in done.stderr


def test_a_job_of_a_stopped_worker_runs_here(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(executors, "HEARTBEAT_TIMEOUT_S", 1.5)
    pool = ProcessExecutor(2)
    try:
        pids = pool.call([(os.getpid, ())] * 2)  # both workers started and beating
        os.kill(pool._pool[0].process.pid, signal.SIGSTOP)
        ran_on = pool.call([(os.getpid, ()) for _ in range(4)])
        assert os.getpid() in ran_on and set(ran_on) <= {*pids, os.getpid()}
        assert pool.worker_deaths == 1
    finally:
        pool.close()


def _spec(controller: str, vehicle: str, seed: int) -> EpisodeSpec:
    scenario = {"type": "kinematic", "vehicle": {"type": vehicle}}
    return EpisodeSpec(
        f"{controller}-{vehicle}-{seed}",
        controller,
        "s",
        seed,
        "kinematic",
        {"type": controller},
        scenario,
    )


def test_batched_shares_keep_each_compiled_loop_on_one_worker_while_balanced() -> None:
    laws = ["pure_pursuit", "stanley", "regulated_pure_pursuit", "adaptive_pure_pursuit"]
    specs = [
        _spec(law, v, seed)
        for law in laws
        for v in ("bicycle", "single_track")
        for seed in range(3)
    ]
    shares = batched_shares(specs, 2)
    assert sorted(s.key for share in shares for s in share) == sorted(s.key for s in specs)
    assert [len(share) for share in shares] == [12, 12]
    loops = [
        {(s.controller["type"], s.scenario["vehicle"]["type"]) for s in share} for share in shares
    ]
    assert not loops[0] & loops[1]  # no loop compiled twice
    # One loop's episodes, more than an equal share: cut, so both workers step it.
    one = [_spec("stanley", "bicycle", seed) for seed in range(7)]
    assert [len(share) for share in batched_shares(one, 2)] == [4, 3]
    assert batched_shares(one[:1], 3) == [one[:1]]
