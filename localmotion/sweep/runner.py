"""Run a benchmark plan into an output folder, resuming from what the folder already holds.

Records stream from the executor to `results.jsonl` (and traces to `traces/`) one at a time;
nothing grows with the number of episodes but one byte per planned episode.
"""

from __future__ import annotations

import contextlib
import errno
import itertools
import json
import os
import re
from collections import Counter
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path as FilePath

from localmotion.errors import DiskFullError
from localmotion.sweep.episodes import TRACE_TICKS, EpisodeSpec, Record
from localmotion.sweep.executors import Executor
from localmotion.sweep.ledger import Ledger
from localmotion.sweep.spec import BenchmarkPlan
from localmotion.sweep.store import CORRUPT_SUFFIX, RESULTS_FILE, ResultStore
from localmotion.sweep.traces import TraceStore, trace_keys

PLAN_FILE = "benchmark.json"
KEYS_FILE = "benchmark.keys"  # the planned episodes' keys, one a line, in plan order
ERROR = "error"
# A write that fails for want of room: no space, the file-size limit, the disk quota.
DISK_FULL_ERRNOS = frozenset({errno.ENOSPC, errno.EFBIG, errno.EDQUOT})


@dataclass(frozen=True)
class BenchmarkRun:
    """What a call of `run_benchmark` did, and the outcomes of the plan's episodes."""

    plan: BenchmarkPlan
    out_dir: FilePath
    ran: int  # episodes run by this call
    reused: int  # episodes found in results.jsonl
    stale: int  # records in results.jsonl that are not part of the plan
    statuses: dict[str, int]  # planned episodes per status
    set_aside: tuple[str, ...] = ()  # what was moved to `.corrupt` files on opening
    refilled: int = 0  # recorded episodes whose missing traces this call wrote again

    @property
    def failed(self) -> int:
        """Episodes whose status is 'error' (they raised)."""
        return self.statuses.get(ERROR, 0)

    @property
    def not_at_goal(self) -> int:
        """Episodes that did not reach the goal, errors included."""
        return sum(self.statuses.values()) - self.statuses.get("goal", 0)

    def iter_records(self) -> Iterator[Record]:
        """The plan's records, in file order, read one at a time."""
        return Ledger(self.plan, self.out_dir / RESULTS_FILE).records()

    @property
    def records(self) -> list[Record]:
        """The plan's records as a list (reads them all: for small benchmarks and tests)."""
        return list(self.iter_records())


def _todo(ledger: Ledger, positions: dict[str, int]) -> Iterator[EpisodeSpec]:
    """The episodes to run, noting the plan position of each handed out (by key)."""
    for position, spec in ledger.todo():
        positions[spec.key] = position
        yield spec


def _traceless(ledger: Ledger, out_dir: FilePath) -> set[str]:
    """Keys of the recorded episodes that ran (so had a trace) whose trace is missing: lost
    with a part file that a kill cut off, or never written when the disk filled up."""
    held = trace_keys(out_dir)
    return {
        str(record["key"])
        for record in ledger.records()
        if record.get("profile") is not None and record["key"] not in held
    }


def _refills(ledger: Ledger, keys: set[str]) -> Iterator[EpisodeSpec]:
    """The planned episodes with `keys`, run again for their traces."""
    if keys:
        for spec in ledger.plan.episodes:
            if spec.key in keys:
                yield spec


def _store_all(
    ledger: Ledger,
    records: Iterator[Record],
    store: ResultStore,
    traces: TraceStore | None,
    positions: dict[str, int],
    on_record: Callable[[Record], None] | None,
) -> None:
    """Store each record as it comes (its trace apart) and mark its episode done; of an
    episode run again for its trace (not in `positions`), store the trace only."""
    for record in records:
        trace = record.pop("trace", None)
        key = str(record["key"])
        if traces is not None and trace is not None:
            traces.add(key, trace)
        if key not in positions:
            continue
        store.append(record)
        ledger.mark(positions.pop(key), str(record["status"]))
        if on_record is not None:
            on_record(record)


def run_benchmark(
    plan: BenchmarkPlan,
    out_dir: FilePath,
    executor: Executor,
    on_start: Callable[[int, int], None] | None = None,
    on_record: Callable[[Record], None] | None = None,
    trace_ticks: int | None = TRACE_TICKS,
) -> BenchmarkRun:
    """Run every planned episode that `out_dir/results.jsonl` lacks; store each as it finishes;
    run again the recorded episodes whose traces are missing, for their traces.

    The executor connects first, so one that cannot (an unreachable scheduler) leaves no
    folder behind. `on_start(to_run, already_done)` is called once, `on_record(record)` after
    each store. `trace_ticks`: ticks kept per trace (None: all; 0: no traces). A full disk
    (or file-size limit) is a `DiskFullError`; what was stored is kept, ready to resume.
    """
    executor.connect()
    store = ResultStore(out_dir)
    traces: TraceStore | None = None
    refill: set[str] = set()
    try:
        traces = TraceStore(out_dir) if trace_ticks != 0 else None
        (out_dir / PLAN_FILE).write_text(json.dumps(plan.to_json(), indent=2) + "\n")
        (out_dir / KEYS_FILE).write_text("".join(f"{spec.key}\n" for spec in plan.episodes))
        ledger = Ledger(plan, store.file)
        reused = ledger.recorded
        refill = _traceless(ledger, out_dir) if traces is not None else set()
        if on_start is not None:
            on_start(len(plan.episodes) - reused, reused)
        positions: dict[str, int] = {}
        specs = itertools.chain(_todo(ledger, positions), _refills(ledger, refill))
        _store_all(ledger, executor.run(specs, trace_ticks), store, traces, positions, on_record)
        _close(store, traces)
    except OSError as exc:
        with contextlib.suppress(OSError):  # the disk may still be full
            _close(store, traces)
        raise (_disk_full(exc, out_dir) or exc) from None
    except BaseException:
        _close(store, traces)
        raise
    return BenchmarkRun(
        plan=plan,
        out_dir=out_dir,
        ran=ledger.recorded - reused,
        reused=reused,
        stale=ledger.stale,
        statuses=dict(Counter(ledger.statuses)),
        set_aside=_set_aside(store, traces, out_dir),
        refilled=len(refill),
    )


def _close(store: ResultStore, traces: TraceStore | None) -> None:
    try:
        store.close()
    finally:
        if traces is not None:
            traces.close()


def _disk_full(exc: OSError, out_dir: FilePath) -> DiskFullError | None:
    """The `DiskFullError` for a write that failed for want of space, else None."""
    number = exc.errno
    if number is None:  # pyarrow's errors carry the errno in their message only
        found = re.search(r"\[Errno (\d+)\]", str(exc))
        number = int(found.group(1)) if found else None
    if number not in DISK_FULL_ERRNOS:
        return None
    return DiskFullError(
        f"{out_dir}: {os.strerror(number)} ({errno.errorcode[number]}) while writing the "
        "results; what was written is kept: make room and run the same command again to resume"
    )


def _set_aside(store: ResultStore, traces: TraceStore | None, out_dir: FilePath) -> tuple[str, ...]:
    """What opening the folder moved to `.corrupt` files, one line each."""
    items = [f"{store.set_aside} bytes of a cut last line of {RESULTS_FILE}"] * bool(
        store.set_aside
    )
    items += [str(part.relative_to(out_dir)) for part in (traces.set_aside if traces else [])]
    return tuple(f"{item} (moved to a {CORRUPT_SUFFIX} file)" for item in items)
