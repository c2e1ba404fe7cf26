"""`results.jsonl`: one compact record per line, appended as each episode finishes.

Each record is written with one `write` and flushed, so a killed run loses nothing it wrote;
the file is fsync'ed at most every SYNC_INTERVAL_S and on close, so an operating-system crash
loses at most that much. A run killed mid-write leaves a cut last line: the next run moves it
(and any other incomplete lines at the end), whatever their bytes, to `results.jsonl.corrupt`
and carries on, so the interrupted episode simply runs again. Records are read one at a
time, never all at once.
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Iterator
from pathlib import Path as FilePath
from typing import IO

import filelock

from localmotion.errors import InputFileError, LocalmotionError, UsageError
from localmotion.run.output import make_folder
from localmotion.sweep.episodes import Record

RESULTS_FILE = "results.jsonl"
CORRUPT_SUFFIX = ".corrupt"  # what is set aside (a cut last line, a cut trace part) ends so
LOCK_FILE = ".results.lock"  # held while a run appends, so two runs never write one folder
SYNC_INTERVAL_S = 1.0  # longest time between two fsyncs of the results [s]
SCAN_BLOCK = 1 << 16  # bytes read at a time looking for the last line
RECORD_FIELDS = frozenset({"key", "status"})  # what a line needs to count as a record


def _parse(line: bytes) -> Record | None:
    """The record on `line`, or None if it is not one (any encoding, any bytes, a JSON object
    without the fields every record has)."""
    try:
        record = json.loads(line)
    except (ValueError, RecursionError):  # JSONDecodeError, UnicodeDecodeError, deep nesting
        return None
    return record if isinstance(record, dict) and record.keys() >= RECORD_FIELDS else None


def iter_records(file: FilePath) -> Iterator[Record]:
    """Every complete record in `file`, in file order (a missing file has none; incomplete
    lines at the end, a cut write, are skipped; a bad line before a good one is an error
    naming its line number)."""
    if not file.exists():
        return
    with file.open("rb") as handle:
        first_bad: int | None = None  # a bad line, an error if a record follows it
        for number, line in enumerate(handle, start=1):
            record = _parse(line) if line.strip() else None
            if record is None:
                first_bad = first_bad or (number if line.strip() else None)
                continue
            if first_bad is not None:
                raise InputFileError(
                    f"{file}:{first_bad}", "not a JSON record; fix or remove the line"
                )
            yield record


def lock_folder(lock_file: FilePath, busy: LocalmotionError) -> filelock.BaseFileLock:
    """Hold `lock_file` exclusively (on any OS), or raise `busy` at once if another holds it."""
    lock = filelock.FileLock(lock_file, timeout=0)
    try:
        lock.acquire()
    except filelock.Timeout:
        raise busy from None
    return lock


def read_records(file: FilePath) -> list[Record]:
    """`iter_records` as a list (for small files and tests)."""
    return list(iter_records(file))


def _line_start(handle: IO[bytes], end: int) -> int:
    """Start of the line that ends at offset `end`: just after the last newline before
    `end - 1` (the line's own newline), or 0."""
    stop = end - 1
    while stop > 0:
        begin = max(0, stop - SCAN_BLOCK)
        handle.seek(begin)
        at = handle.read(stop - begin).rfind(b"\n")
        if at >= 0:
            return begin + at + 1
        stop = begin
    return 0


def _set_aside_cut_lines(file: FilePath) -> int:
    """Move the last lines that are not complete records (a cut write, whatever its bytes)
    to `<file>.corrupt`; the bytes moved."""
    size = file.stat().st_size if file.exists() else 0
    if not size:
        return 0
    with file.open("r+b") as handle:
        keep = size  # the file is kept up to here
        while keep > 0:
            begin = _line_start(handle, keep)
            handle.seek(begin)
            if _parse(handle.read(keep - begin)) is not None:
                break
            keep = begin
        handle.seek(keep)
        tail = handle.read()
        if not tail.strip():
            handle.seek(size - 1)
            if handle.read(1) != b"\n":
                handle.write(b"\n")  # a complete last record that only lacks its newline
            return 0
        with file.with_name(file.name + CORRUPT_SUFFIX).open("ab") as corrupt:
            corrupt.write(tail if tail.endswith(b"\n") else tail + b"\n")
            corrupt.flush()
            os.fsync(corrupt.fileno())
        handle.truncate(keep)
        handle.flush()
        os.fsync(handle.fileno())
        return len(tail)


class ResultStore:
    """Appends records to `results.jsonl` in a folder, one line each.

    `set_aside`: bytes of a cut last line moved to `results.jsonl.corrupt` on opening.
    """

    def __init__(self, folder: FilePath) -> None:
        self.file = folder / RESULTS_FILE
        make_folder(folder)
        if self.file.exists() and not self.file.is_file():
            raise InputFileError(self.file, "is not a regular file; remove it or use another --out")
        busy = UsageError(
            f"{folder}: another benchmark run is writing to this folder; wait for it or "
            "use another --out"
        )
        self._lock = lock_folder(folder / LOCK_FILE, busy)
        self._handle: IO[bytes] | None = None
        self._synced_s = time.monotonic()
        try:
            self.set_aside = _set_aside_cut_lines(self.file)
        except BaseException:
            self.close()
            raise

    def append(self, record: Record) -> None:
        """Write `record` as one line and flush it (fsync'ed every SYNC_INTERVAL_S)."""
        if self._handle is None:
            self._handle = self.file.open("ab")
        line = json.dumps(record, allow_nan=False, separators=(",", ":")) + "\n"
        self._handle.write(line.encode())
        self._handle.flush()
        if time.monotonic() - self._synced_s >= SYNC_INTERVAL_S:
            os.fsync(self._handle.fileno())
            self._synced_s = time.monotonic()

    def close(self) -> None:
        """Sync and close the file and release the folder (safe to call more than once)."""
        if self._handle is not None:
            self._handle.flush()
            os.fsync(self._handle.fileno())
            self._handle.close()
            self._handle = None
        if self._lock.is_locked:
            self._lock.release()
