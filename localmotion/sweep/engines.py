"""Which engine runs a benchmark's episodes: those the compiled engine may take go to it in
shares, every other one to the wrapped executor's scalar loop.

`BatchedExecutor` wraps any executor. The episodes that `may_batch` (a backend that declares
`batchable` and a controller that declares a `compiled_law`) are gathered `chunk` at a time
and handed to the executor's `run_batched`, which splits them into one share per worker; in
each share `localmotion.run.batch` decides, episode by episode and from the episode alone,
whether the compiled loop or the scalar loop runs it. Every other episode goes to the
executor's `run` unchanged. So an episode runs on the same engine, and gives the same bits,
whichever executor and however many workers run it. The specs stay a stream: at most `chunk`
of them wait for the compiled engine at once. Each record's `timing.engine` says which
engine ran it.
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
SHARE = 1024  # batchable episodes gathered per worker when no `chunk` is given


class BatchedExecutor:
    """Runs the episodes the compiled engine may take in shares on `inner`'s workers, the
    rest one by one on `inner` (everything one by one with `engine="scalar"`); `chunk` such
    episodes are gathered at most (default `SHARE` per worker)."""

    def __init__(self, inner: Executor, engine: str = "auto", chunk: int | None = None) -> None:
        if engine not in ENGINE_CHOICES:
            raise UsageError(f"--engine: unknown '{engine}'; choose {' or '.join(ENGINE_CHOICES)}")
        self.inner = inner
        self.batched = engine == "auto"
        self.chunk = chunk  # None: `SHARE` per worker, counted when a run starts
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
        they stream past, until `chunk` batchable ones have gathered; those run in shares
        (one per worker), then the stream goes on."""
        stream = iter(specs)
        chunk = self.chunk or SHARE * self.inner.workers
        while True:
            held: list[EpisodeSpec] = []
            others = self._others(stream, held, chunk)
            yield from self._scalar(others, trace_ticks)
            for record in self.inner.run_batched(held, trace_ticks):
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
        """E.g. '30 episodes on the compiled kinematic engine, 6 on the scalar loop'."""
        return (
            f"{self.engines[BATCHED]} episodes on the compiled kinematic engine, "
            f"{self.engines[SCALAR]} on the scalar loop"
        )
