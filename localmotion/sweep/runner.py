"""Run a benchmark plan into an output folder, resuming from what the folder already holds.

Records stream from the executor to `results.jsonl` (and traces to `traces/`) one at a time;
nothing grows with the number of episodes but one byte per planned episode.
"""

from __future__ import annotations

import json
from collections import Counter
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path as FilePath

from localmotion.sweep.episodes import TRACE_TICKS, EpisodeSpec, Record
from localmotion.sweep.executors import Executor
from localmotion.sweep.ledger import Ledger
from localmotion.sweep.spec import BenchmarkPlan
from localmotion.sweep.store import CORRUPT_SUFFIX, RESULTS_FILE, ResultStore
from localmotion.sweep.traces import TraceStore

PLAN_FILE = "benchmark.json"
KEYS_FILE = "benchmark.keys"  # the planned episodes' keys, one a line, in plan order
ERROR = "error"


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


def _store_all(
    ledger: Ledger,
    records: Iterator[Record],
    store: ResultStore,
    traces: TraceStore | None,
    positions: dict[str, int],
    on_record: Callable[[Record], None] | None,
) -> None:
    """Store each record as it comes (its trace apart) and mark its episode done."""
    for record in records:
        trace = record.pop("trace", None)
        store.append(record)
        if traces is not None and trace is not None:
            traces.add(str(record["key"]), trace)
        ledger.mark(positions.pop(str(record["key"])), str(record["status"]))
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
    """Run every planned episode that `out_dir/results.jsonl` lacks; store each as it finishes.

    The executor connects first, so one that cannot (an unreachable scheduler) leaves no
    folder behind. `on_start(to_run, already_done)` is called once, `on_record(record)` after
    each store. `trace_ticks`: ticks kept per trace (None: all; 0: no traces).
    """
    executor.connect()
    store = ResultStore(out_dir)
    traces: TraceStore | None = None
    try:
        traces = TraceStore(out_dir) if trace_ticks != 0 else None
        (out_dir / PLAN_FILE).write_text(json.dumps(plan.to_json(), indent=2) + "\n")
        (out_dir / KEYS_FILE).write_text("".join(f"{spec.key}\n" for spec in plan.episodes))
        ledger = Ledger(plan, store.file)
        reused = ledger.recorded
        if on_start is not None:
            on_start(len(plan.episodes) - reused, reused)
        positions: dict[str, int] = {}
        records = executor.run(_todo(ledger, positions), trace_ticks)
        _store_all(ledger, records, store, traces, positions, on_record)
    finally:
        store.close()
        if traces is not None:
            traces.close()
    return BenchmarkRun(
        plan=plan,
        out_dir=out_dir,
        ran=ledger.recorded - reused,
        reused=reused,
        stale=ledger.stale,
        statuses=dict(Counter(ledger.statuses)),
        set_aside=_set_aside(store, traces, out_dir),
    )


def _set_aside(store: ResultStore, traces: TraceStore | None, out_dir: FilePath) -> tuple[str, ...]:
    """What opening the folder moved to `.corrupt` files, one line each."""
    items = [f"{store.set_aside} bytes of a cut last line of {RESULTS_FILE}"] * bool(
        store.set_aside
    )
    items += [str(part.relative_to(out_dir)) for part in (traces.set_aside if traces else [])]
    return tuple(f"{item} (moved to a {CORRUPT_SUFFIX} file)" for item in items)
