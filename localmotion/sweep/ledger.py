"""Which of a plan's episodes a results file already holds, found in one pass over the file.

A record belongs to the plan when its labels and seed name a planned episode whose key is the
record's key (the first such record counts). A record whose labels changed since (the same
episode under a new name) is matched by key and relabelled. Memory: one byte per planned
episode plus the keys of records that are not placed by their labels.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterator
from pathlib import Path as FilePath

from localmotion.sweep.episodes import EpisodeSpec, Record
from localmotion.sweep.spec import BenchmarkPlan
from localmotion.sweep.store import iter_records


class Ledger:
    """The planned episodes present in `file` and their outcomes."""

    def __init__(self, plan: BenchmarkPlan, file: FilePath) -> None:
        self.plan = plan
        self.file = file
        self.done = bytearray(len(plan.episodes))  # 1 where the file holds the episode
        self.statuses: Counter[str] = Counter()  # planned episodes per status
        self._moved: dict[str, int] = {}  # key -> position of relabelled records
        loose: dict[str, str] = {}  # key -> status of records not placed by their labels
        for record in iter_records(file):
            position = self._place(record)
            if position is None:
                loose[str(record["key"])] = str(record["status"])
            elif not self.done[position]:
                self.mark(position, str(record["status"]))
        if loose:
            for position, spec in enumerate(plan.episodes):
                if not self.done[position] and spec.key in loose:
                    self._moved[spec.key] = position
                    self.mark(position, loose[spec.key])
        self.stale = len(set(loose) - set(self._moved))  # records of no planned episode

    def _place(self, record: Record) -> int | None:
        """The planned position of `record` by its labels and seed, if its key matches."""
        position = self.plan.episodes.position(
            str(record.get("scenario_label")),
            str(record.get("controller_label")),
            record.get("seed"),  # type: ignore[arg-type]
        )
        if position is None or self.plan.episodes[position].key != record["key"]:
            return None
        return position

    def mark(self, position: int, status: str) -> None:
        """Note that the episode at `position` is recorded with `status`."""
        self.done[position] = 1
        self.statuses[status] += 1

    @property
    def recorded(self) -> int:
        """Planned episodes present."""
        return sum(self.statuses.values())

    def todo(self) -> Iterator[tuple[int, EpisodeSpec]]:
        """(position, spec) of every planned episode not recorded yet, in plan order."""
        for position, spec in enumerate(self.plan.episodes):
            if not self.done[position]:
                yield position, spec

    def records(self) -> Iterator[Record]:
        """The record of each planned episode present (the first one), with the plan's labels;
        read from the file one at a time."""
        seen = bytearray(len(self.plan.episodes))
        for record in iter_records(self.file):
            position = self._place(record)
            if position is None:
                position = self._moved.get(str(record["key"]))
                if position is None:
                    continue
                spec = self.plan.episodes[position]
                record = {
                    **record,
                    "controller_label": spec.controller_label,
                    "scenario_label": spec.scenario_label,
                }
            if not seen[position]:
                seen[position] = 1
                yield record
