"""Run a benchmark plan into an output folder, resuming from what the folder already holds."""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path as FilePath

from localmotion.sweep.episodes import Record
from localmotion.sweep.executors import Executor
from localmotion.sweep.spec import BenchmarkPlan
from localmotion.sweep.store import ResultStore

PLAN_FILE = "benchmark.json"


@dataclass(frozen=True)
class BenchmarkRun:
    """The records of a plan's episodes (in plan order) and how many were run this time."""

    plan: BenchmarkPlan
    records: tuple[Record, ...]
    ran: int  # episodes run by this call
    reused: int  # episodes found in results.jsonl
    stale: int  # records in results.jsonl that are not part of the plan

    @property
    def failed(self) -> int:
        """Episodes whose status is 'error'."""
        return sum(1 for record in self.records if record["status"] == "error")


def plan_records(plan: BenchmarkPlan, records: list[Record]) -> list[Record]:
    """The stored record of each planned episode (first one per key), in plan order,
    relabelled with the plan's current labels."""
    by_key: dict[str, Record] = {}
    for record in records:
        by_key.setdefault(str(record["key"]), record)
    return [
        {
            **by_key[spec.key],
            "controller_label": spec.controller_label,
            "scenario_label": spec.scenario_label,
        }
        for spec in plan.episodes
        if spec.key in by_key
    ]


def run_benchmark(
    plan: BenchmarkPlan,
    out_dir: FilePath,
    executor: Executor,
    on_start: Callable[[int, int], None] | None = None,
    on_record: Callable[[Record], None] | None = None,
) -> BenchmarkRun:
    """Run every planned episode that `out_dir/results.jsonl` lacks; store each as it finishes.

    `on_start(to_run, already_done)` is called once, `on_record(record)` after each store.
    """
    store = ResultStore(out_dir)
    try:
        (out_dir / PLAN_FILE).write_text(json.dumps(plan.to_json(), indent=2) + "\n")
        done = store.keys()
        todo = [spec for spec in plan.episodes if spec.key not in done]
        if on_start is not None:
            on_start(len(todo), len(plan.episodes) - len(todo))
        for record in executor.run(todo):
            store.append(record)
            if on_record is not None:
                on_record(record)
    finally:
        store.close()
    planned = {spec.key for spec in plan.episodes}
    return BenchmarkRun(
        plan=plan,
        records=tuple(plan_records(plan, store.records)),
        ran=len(todo),
        reused=len(plan.episodes) - len(todo),
        stale=len(store.keys() - planned),
    )
