"""`results.jsonl`: one record per line, appended and fsync'ed as each episode finishes.

A run killed mid-write leaves at most one truncated last line; it is dropped on the next open,
so everything written before is kept and the interrupted episode simply runs again.
"""

from __future__ import annotations

import json
import os
from pathlib import Path as FilePath
from typing import IO

import filelock

from localmotion.errors import ConfigError, LocalmotionError
from localmotion.run.output import make_folder
from localmotion.sweep.episodes import Record

RESULTS_FILE = "results.jsonl"
LOCK_FILE = ".results.lock"  # held while a run appends, so two runs never write one folder


def lock_folder(lock_file: FilePath, busy: LocalmotionError) -> filelock.BaseFileLock:
    """Hold `lock_file` exclusively (on any OS), or raise `busy` at once if another holds it."""
    lock = filelock.FileLock(lock_file, timeout=0)
    try:
        lock.acquire()
    except filelock.Timeout:
        raise busy from None
    return lock


def read_records(file: FilePath) -> list[Record]:
    """Every complete record in `file` (a missing file has none; a truncated last line is
    ignored; any other bad line is an error naming its line number)."""
    if not file.exists():
        return []
    records: list[Record] = []
    lines = file.read_bytes().split(b"\n")
    complete, tail = lines[:-1], lines[-1]  # `tail` is empty unless the last write was cut off
    for number, line in enumerate(complete, start=1):
        if not line.strip():
            continue
        try:
            record = json.loads(line)
        except json.JSONDecodeError:
            raise ConfigError(
                f"{file}:{number}: not a JSON record; fix or remove the line"
            ) from None
        if not isinstance(record, dict) or "key" not in record:
            raise ConfigError(f"{file}:{number}: a record needs a 'key'")
        records.append(record)
    if tail.strip():
        try:
            record = json.loads(tail)
        except json.JSONDecodeError:
            pass  # the write this line belongs to never finished
        else:
            if isinstance(record, dict) and "key" in record:
                records.append(record)
    return records


class ResultStore:
    """Appends records to `results.jsonl` in a folder, durably, one line each."""

    def __init__(self, folder: FilePath) -> None:
        self.file = folder / RESULTS_FILE
        make_folder(folder)
        busy = ConfigError(
            f"{folder}: another benchmark run is writing to this folder; wait for it or "
            "use another --out"
        )
        self._lock = lock_folder(folder / LOCK_FILE, busy)
        self._handle: IO[str] | None = None
        try:
            self._drop_partial_line()
            self.records: list[Record] = read_records(self.file)
        except BaseException:
            self.close()
            raise

    def keys(self) -> set[str]:
        """Keys of the stored episodes."""
        return {str(record["key"]) for record in self.records}

    def _drop_partial_line(self) -> None:
        if not self.file.exists():
            return
        data = self.file.read_bytes()
        if data and not data.endswith(b"\n"):
            tail = data[data.rfind(b"\n") + 1 :]
            try:
                json.loads(tail)
            except json.JSONDecodeError:
                keep = data.rfind(b"\n") + 1
            else:
                keep = len(data)  # a complete record that only lacks its newline
            with self.file.open("r+b") as handle:
                handle.truncate(keep)
                if keep == len(data):
                    handle.seek(0, os.SEEK_END)
                    handle.write(b"\n")

    def append(self, record: Record) -> None:
        """Write `record` as one line, flushed and fsync'ed before returning."""
        if self._handle is None:
            self._handle = self.file.open("a", encoding="utf-8")
        self._handle.write(json.dumps(record, allow_nan=False) + "\n")
        self._handle.flush()
        os.fsync(self._handle.fileno())
        self.records.append(record)

    def close(self) -> None:
        """Close the file and release the folder (safe to call more than once)."""
        if self._handle is not None:
            self._handle.close()
            self._handle = None
        if self._lock.is_locked:
            self._lock.release()
