"""A benchmark killed part-way and run again completes without recomputing anything."""

from __future__ import annotations

import contextlib
import json
import os
import resource
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest

from localmotion.errors import LocalmotionError
from localmotion.sweep import ResultStore, load_benchmark, read_records, read_traces
from localmotion.sweep.traces import trace_keys

from .conftest import write_benchmark

LOCALMOTION = [sys.executable, "-m", "localmotion"]


def _slow_benchmark(folder: Path) -> Path:
    """12 episodes of a few tenths of a second each."""
    return write_benchmark(
        folder,
        {
            "name": "slow",
            "controllers": ["pure_pursuit", "pure_pursuit_circle"],
            "scenarios": [
                {
                    "type": "kinematic",
                    "name": f"circle_{radius}",
                    "time_limit_s": 200.0,
                    "path": {"type": "circle", "radius_m": radius},
                }
                for radius in (12.0, 14.0)
            ],
            "seeds": [0, 1, 2],
            "perturbation": {"lateral_std_m": 0.1},
        },
    )


def _recorded(out: Path) -> set[str]:
    return {r["key"] for r in read_records(out / "results.jsonl")}


def _lines(file: Path) -> list[bytes]:
    return (
        [line for line in file.read_bytes().split(b"\n") if line.strip()] if file.exists() else []
    )


def test_killed_run_resumes_without_recomputing(tmp_path: Path) -> None:
    bench = _slow_benchmark(tmp_path)
    out = tmp_path / "out"
    results = out / "results.jsonl"
    command = [*LOCALMOTION, "bench", str(bench), "--out", str(out), "--workers", "1", "--no-plots"]
    proc = subprocess.Popen(
        command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True
    )
    try:
        deadline = time.monotonic() + 60
        while len(_lines(results)) < 3 and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.02)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)  # the CLI and its pool worker
        proc.wait()
    before = read_records(results)
    planned = {spec.key for spec in load_benchmark(bench).episodes}
    assert 3 <= len(before) < len(planned), "the kill must land part-way through"
    assert _recorded(out) - trace_keys(out), "the kill cut off the open trace part"

    done = subprocess.run(command, capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stderr
    after = read_records(results)
    keys = [r["key"] for r in after]
    assert len(keys) == len(set(keys)) == len(planned)
    assert set(keys) == planned
    # the records of the first run are kept byte for byte (timing included): none was rerun
    first = {r["key"]: json.dumps(r, sort_keys=True) for r in before}
    assert {r["key"]: json.dumps(r, sort_keys=True) for r in after if r["key"] in first} == first
    assert f"{len(planned) - len(before)} episodes run, {len(before)} reused" in done.stdout
    assert set(read_traces(out, planned)) == planned  # the traces the kill lost, written again
    assert "recorded episodes had lost their traces; they ran again for them" in done.stderr

    again = subprocess.run(command, capture_output=True, text=True, check=False)
    assert again.returncode == 0 and f"0 episodes run, {len(planned)} reused" in again.stdout
    assert len(read_records(results)) == len(planned)


CUT_LINES = {
    "cut JSON": b'{"key": "c", "sta',
    "UTF-16": '{"key": "c", "status"'.encode("utf-16-be"),
    "Latin-1 bytes": b'{"key": "c", "note": "\xe9\xe8\xff',
    "NUL bytes": b"\x00" * 37,
    "binary noise": bytes(range(256)),
}


@pytest.mark.parametrize("tail", CUT_LINES.values(), ids=CUT_LINES.keys())
def test_a_cut_last_line_is_set_aside_and_the_rest_kept(tmp_path: Path, tail: bytes) -> None:
    store = ResultStore(tmp_path)
    store.append({"key": "a", "status": "goal"})
    store.append({"key": "b", "status": "goal"})
    store.close()
    results = tmp_path / "results.jsonl"
    with results.open("ab") as handle:
        handle.write(tail)  # a write cut off by a kill, in whatever bytes
    assert [r["key"] for r in read_records(results)] == ["a", "b"]
    reopened = ResultStore(tmp_path)
    assert reopened.set_aside == len(tail)
    reopened.append({"key": "c", "status": "goal"})
    reopened.close()
    lines = results.read_text().splitlines()
    assert [json.loads(line)["key"] for line in lines] == ["a", "b", "c"]
    assert (tmp_path / "results.jsonl.corrupt").read_bytes() == tail + b"\n"  # kept, not lost


def test_a_complete_last_record_without_its_newline_is_kept(tmp_path: Path) -> None:
    (tmp_path / "results.jsonl").write_bytes(b'{"key": "a", "status": "goal"}')
    store = ResultStore(tmp_path)
    assert store.set_aside == 0
    store.append({"key": "b", "status": "goal"})
    store.close()
    assert [r["key"] for r in read_records(tmp_path / "results.jsonl")] == ["a", "b"]
    assert not (tmp_path / "results.jsonl.corrupt").exists()


def test_a_bad_line_before_the_last_is_an_error_naming_it(tmp_path: Path) -> None:
    (tmp_path / "results.jsonl").write_bytes(
        b'{"key": "a", "status": "goal"}\nnot json\n{"key": "b", "status": "goal"}\n'
    )
    with pytest.raises(LocalmotionError, match=r"results\.jsonl:2: not a JSON record"):
        read_records(tmp_path / "results.jsonl")


def test_a_benchmark_resumes_after_a_cut_line_of_any_encoding(tmp_path: Path) -> None:
    bench = write_benchmark(
        tmp_path, {"controllers": ["pure_pursuit"], "scenarios": ["lesson"], "seeds": [0, 1, 2]}
    )
    out = tmp_path / "out"
    command = [*LOCALMOTION, "bench", str(bench), "--out", str(out), "--no-plots", "-w", "1"]
    subprocess.run(command, capture_output=True, check=True)
    results = out / "results.jsonl"
    lines = results.read_bytes().splitlines(keepends=True)
    cut = lines[2][:40].decode().encode("utf-16-le")  # the last record, cut and garbled
    results.write_bytes(b"".join(lines[:2]) + cut)
    done = subprocess.run(command, capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stderr
    assert "1 episodes run, 2 reused" in done.stdout
    assert "set aside:" in done.stderr and ".corrupt" in done.stderr
    assert len(read_records(results)) == 3
    assert (out / "results.jsonl.corrupt").read_bytes() == cut + b"\n"


def test_a_killed_worker_loses_nothing_and_the_run_completes(tmp_path: Path) -> None:
    psutil = pytest.importorskip("psutil")
    bench = _slow_benchmark(tmp_path)
    out = tmp_path / "out"
    results = out / "results.jsonl"
    command = [*LOCALMOTION, "bench", str(bench), "--out", str(out), "--workers", "2", "--no-plots"]
    command += ["--engine", "scalar"]  # the pool's workers run the scalar loop
    proc = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    while len(_lines(results)) < 2 and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.02)
    workers = [  # the pool's workers, not multiprocessing's resource tracker
        child
        for child in psutil.Process(proc.pid).children()
        if "spawn_main" in " ".join(child.cmdline())
    ]
    assert workers, "the pool has worker processes"
    os.kill(workers[0].pid, signal.SIGKILL)  # a worker of the pool this test started
    at_kill = len(_lines(results))
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 0, stderr
    records = read_records(results)
    planned = {spec.key for spec in load_benchmark(bench).episodes}
    assert at_kill < len(planned), "the kill must land part-way through"
    assert sorted(r["key"] for r in records) == sorted(planned)
    assert all(r["status"] == "goal" for r in records)
    assert f"{len(planned)} episodes run, 0 reused, 0 failed" in stdout
    assert "a worker process died 1 time(s)" in stderr


def test_two_runs_cannot_write_one_folder(tmp_path: Path) -> None:
    first = ResultStore(tmp_path)
    try:
        with pytest.raises(LocalmotionError, match="another benchmark run is writing"):
            ResultStore(tmp_path)
    finally:
        first.close()
    ResultStore(tmp_path).close()  # free again once the first run is done


def _many_short(folder: Path) -> Path:
    """40 short episodes, about 40 kB of records and as much of traces."""
    return write_benchmark(
        folder, {"controllers": ["pure_pursuit"], "scenarios": ["lesson"], "seeds": list(range(40))}
    )


def _limit_file_size(size_bytes: int) -> Callable[[], None]:
    def limit() -> None:
        resource.setrlimit(resource.RLIMIT_FSIZE, (size_bytes, size_bytes))

    return limit


@contextlib.contextmanager
def _small_tmpfs(folder: Path, size: str) -> Iterator[Callable[[str], None]]:
    """A real tmpfs of `size` mounted on `folder` (skips where mounting is not allowed); yields
    a function that resizes it."""
    folder.mkdir()
    try:
        mounted = subprocess.run(
            ["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(folder)],
            capture_output=True,
            check=False,
        )
    except OSError as exc:  # no mount(8) at all
        pytest.skip(f"cannot mount a tmpfs here: {exc}")
    if mounted.returncode != 0:  # e.g. not root: the RLIMIT_FSIZE test still runs
        pytest.skip(f"cannot mount a tmpfs here: {mounted.stderr.decode().strip()}")

    def resize(new_size: str) -> None:
        remount = ["mount", "-o", f"remount,size={new_size}", str(folder)]
        subprocess.run(remount, check=True)

    try:
        yield resize
    finally:
        subprocess.run(["umount", str(folder)], check=True)


def _fills_then_resumes(bench: Path, out: Path, limited: dict, freed: Callable[[], None]) -> None:
    """Run until the room runs out (one line, exit 2), make room, resume to the end."""
    command = [*LOCALMOTION, "bench", str(bench), "-o", str(out), "--no-plots"]
    command += ["--executor", "inline", "--engine", "scalar"]
    full = subprocess.run(command, capture_output=True, text=True, check=False, **limited)
    assert full.returncode == 2, full.stderr
    lines = full.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in full.stderr, full.stderr
    assert lines[0].startswith(f"error: {out}: ") and lines[0].endswith(
        "while writing the results; what was written is kept: make room and run the same "
        "command again to resume"
    )
    stored = len(read_records(out / "results.jsonl"))
    planned = {spec.key for spec in load_benchmark(bench).episodes}
    assert stored < len(planned)
    freed()
    done = subprocess.run(command, capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stderr
    assert sorted(r["key"] for r in read_records(out / "results.jsonl")) == sorted(planned)
    assert set(read_traces(out, planned)) == planned


def test_a_file_size_limit_ends_with_one_line_and_the_run_resumes(tmp_path: Path) -> None:
    limited = {"preexec_fn": _limit_file_size(20_000)}  # EFBIG past 20 kB in one file
    _fills_then_resumes(_many_short(tmp_path), tmp_path / "out", limited, lambda: None)


def test_a_full_tmpfs_ends_with_one_line_and_the_run_resumes_with_room(tmp_path: Path) -> None:
    bench = _many_short(tmp_path)
    with _small_tmpfs(tmp_path / "disk", "48k") as resize:
        _fills_then_resumes(bench, tmp_path / "disk" / "out", {}, lambda: resize("16m"))
