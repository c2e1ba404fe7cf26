"""Which engine runs a benchmark's episodes: the batched kinematic engine where it applies,
the scalar loop for the rest, both on the wrapped executor's workers.

`BatchedExecutor` wraps any executor. The episodes the batched engine can take (the
kinematic backend and a controller class that declares a `batched_law`) are gathered
`chunk` at a time and handed to the executor's `run_batched`, which splits them into one
share per worker, each stepped in lockstep (`localmotion.run.batch`); every other one goes to
the executor's `run` unchanged, and so do those of a controller with fewer than `BATCH_FROM`
of them a worker in the chunk, which the scalar loop runs faster. The specs stay a stream: at
most `chunk` of them wait for the batched engine at once. Both engines give the same
records; each record's `timing.engine` says which ran it.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable, Iterator, Sequence
from typing import Any

from localmotion.errors import UsageError
from localmotion.run.batch import BATCHED, SCALAR
from localmotion.sweep.episodes import TRACE_TICKS, EpisodeSpec, Record, may_batch
from localmotion.sweep.executors import Executor, Job

ENGINE_CHOICES = ("auto", "scalar")
SHARE = 1024  # batchable episodes gathered per worker of the wrapped executor
# Episodes of one controller a worker from which the batched engine runs them: its lockstep
# costs ~0.3 ms a tick however few episodes step, so under ~24 (as many 1,000-tick episodes
# as the scalar loop runs in that time, `bench/README.md`) the scalar loop is faster.
BATCH_FROM = 24


class BatchedExecutor:
    """Runs what the batched engine applies to in lockstep on `inner`'s workers, the rest one
    by one on `inner` (everything one by one with `engine="scalar"`); `chunk` batchable
    episodes are gathered at most (default SHARE per worker)."""

    def __init__(self, inner: Executor, engine: str = "auto", chunk: int | None = None) -> None:
        if engine not in ENGINE_CHOICES:
            raise UsageError(f"--engine: unknown '{engine}'; choose {' or '.join(ENGINE_CHOICES)}")
        self.inner = inner
        self.batched = engine == "auto"
        self.chunk = chunk  # None: SHARE per worker, counted when a run starts
        self.engines: Counter[str] = Counter()  # episodes run by each engine

    def connect(self) -> None:
        """Connect the wrapped executor."""
        self.inner.connect()

    def close(self) -> None:
        """Close the wrapped executor."""
        self.inner.close()

    def call(self, jobs: Sequence[Job]) -> list[Any]:
        """The wrapped executor's `call`."""
        return self.inner.call(jobs)

    def run(
        self, specs: Iterable[EpisodeSpec], trace_ticks: int | None = TRACE_TICKS
    ) -> Iterator[Record]:
        """Records of `specs`, in completion order: the wrapped executor runs the others as
        they stream past, until `chunk` batchable ones have gathered; those run in lockstep
        (one share per worker), then the stream goes on."""
        stream = iter(specs)
        chunk = self.chunk or SHARE * self.inner.workers
        while True:
            held: list[EpisodeSpec] = []
            others = self._others(stream, held, chunk)
            yield from self._scalar(others, trace_ticks)
            few, many = self._by_group_size(held)
            yield from self._scalar(few, trace_ticks)
            for record in self.inner.run_batched(many, trace_ticks):
                self.engines[record["timing"]["engine"]] += 1
                yield record
            if len(held) < chunk:  # the stream ended
                return

    def _scalar(self, specs: Iterable[EpisodeSpec], trace_ticks: int | None) -> Iterator[Record]:
        """Records of `specs` from the wrapped executor's scalar loop."""
        for record in self.inner.run(specs, trace_ticks):
            self.engines[SCALAR] += 1
            record["timing"]["engine"] = SCALAR
            yield record

    def _by_group_size(
        self, held: list[EpisodeSpec]
    ) -> tuple[list[EpisodeSpec], list[EpisodeSpec]]:
        """`held` split into the episodes of controllers with fewer than `BATCH_FROM` a worker
        (for the scalar loop) and the rest (for the batched engine)."""
        kinds = [str(spec.controller.get("type")) for spec in held]
        counts, least = Counter(kinds), BATCH_FROM * self.inner.workers
        few: list[EpisodeSpec] = []
        many: list[EpisodeSpec] = []
        for spec, kind in zip(held, kinds, strict=True):
            (few if counts[kind] < least else many).append(spec)
        return few, many

    def _others(
        self, stream: Iterator[EpisodeSpec], held: list[EpisodeSpec], chunk: int
    ) -> Iterator[EpisodeSpec]:
        """The specs of `stream` the batched engine does not take, while `held` gathers those it
        does; ends when `held` has `chunk` (or the stream ends)."""
        for spec in stream:
            if self.batched and may_batch(spec):
                held.append(spec)
                if len(held) >= chunk:
                    return
            else:
                yield spec

    def describe(self) -> str:
        """E.g. '30 episodes on the batched kinematic engine, 6 on the scalar loop'."""
        return (
            f"{self.engines[BATCHED]} episodes on the batched kinematic engine, "
            f"{self.engines[SCALAR]} on the scalar loop"
        )
