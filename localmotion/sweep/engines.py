"""Which engine runs a benchmark's episodes: the batched kinematic engine where it applies,
the wrapped executor's scalar loop for the rest.

`BatchedExecutor` wraps any executor. The episodes the batched engine can take (the
kinematic backend and a controller class that declares a `batched_law`) are stepped in
lockstep in this process (`localmotion.run.batch`), `chunk` at a time; every other one goes to
the wrapped executor unchanged. The specs stay a stream: at most `chunk` of them wait for the
batched engine at once. Both engines give the same records; each record's `timing.engine`
says which ran it.
"""

from __future__ import annotations

import os
import time
from collections import Counter
from collections.abc import Iterable, Iterator, Sequence

from localmotion.config.loading import load_run
from localmotion.errors import UsageError
from localmotion.plugins import backends, controllers
from localmotion.run.batch import BATCHED, CHUNK, SCALAR, EpisodeTask, iter_episodes
from localmotion.sweep.episodes import TRACE_TICKS, EpisodeSpec, Record, outcome, run_here
from localmotion.sweep.executors import Executor

ENGINE_CHOICES = ("auto", "scalar")


def may_batch(spec: EpisodeSpec) -> bool:
    """Whether the batched engine may take the episode (it still hands a path with cusps, or
    anything else it cannot step, to the scalar loop itself)."""
    if spec.backend not in backends() or not backends().get(spec.backend).batchable:
        return False
    kind = str(spec.controller.get("type"))
    return kind in controllers() and controllers().get(kind).batched_law is not None


def run_batch(specs: Sequence[EpisodeSpec], trace_ticks: int | None) -> Iterator[Record]:
    """The records of `specs`, run by the batched engine, as their episodes end."""
    tasks = []
    for spec in specs:
        config = load_run(
            {"scenario": spec.scenario, "controller": spec.controller, "seed": spec.seed}
        )
        tasks.append(EpisodeTask(config.scenario, config.controller, config.seed))
    start_s = time.perf_counter()
    done: set[int] = set()
    try:
        for index, result, engine in iter_episodes(tasks):
            fields = outcome(result, trace_ticks)
            # Wall time per episode: the batch's so far, shared by the episodes it finished.
            fields["timing"].update(
                wall_s=(time.perf_counter() - start_s) / (len(done) + 1),
                pid=os.getpid(),
                engine=engine,
            )
            done.add(index)
            yield {**specs[index].head(), **fields}
    except Exception:  # one episode that cannot start (or a bug) must not end a sweep
        for index, spec in enumerate(specs):
            if index not in done:
                record = run_here(spec, trace_ticks)
                record["timing"]["engine"] = SCALAR
                yield record


class BatchedExecutor:
    """Runs what the batched engine applies to in lockstep here, the rest on `inner`
    (everything on `inner` with `engine="scalar"`)."""

    def __init__(self, inner: Executor, engine: str = "auto", chunk: int = CHUNK) -> None:
        if engine not in ENGINE_CHOICES:
            raise UsageError(f"--engine: unknown '{engine}'; choose {' or '.join(ENGINE_CHOICES)}")
        self.inner = inner
        self.batched = engine == "auto"
        self.chunk = chunk
        self.engines: Counter[str] = Counter()  # episodes run by each engine

    def connect(self) -> None:
        """Connect the wrapped executor."""
        self.inner.connect()

    def close(self) -> None:
        """Close the wrapped executor."""
        self.inner.close()

    def run(
        self, specs: Iterable[EpisodeSpec], trace_ticks: int | None = TRACE_TICKS
    ) -> Iterator[Record]:
        """Records of `specs`, in completion order: the wrapped executor runs the others as
        they stream past, until `chunk` batchable ones have gathered; those run in lockstep,
        then the stream goes on."""
        stream = iter(specs)
        while True:
            held: list[EpisodeSpec] = []
            others = self._others(stream, held)
            for record in self.inner.run(others, trace_ticks):
                self.engines[SCALAR] += 1
                record["timing"]["engine"] = SCALAR
                yield record
            for record in run_batch(held, trace_ticks):
                self.engines[record["timing"]["engine"]] += 1
                yield record
            if len(held) < self.chunk:  # the stream ended
                return

    def _others(
        self, stream: Iterator[EpisodeSpec], held: list[EpisodeSpec]
    ) -> Iterator[EpisodeSpec]:
        """The specs of `stream` the batched engine does not take, while `held` gathers those it
        does; ends when `held` is full (or the stream ends)."""
        for spec in stream:
            if self.batched and may_batch(spec):
                held.append(spec)
                if len(held) >= self.chunk:
                    return
            else:
                yield spec

    def describe(self) -> str:
        """E.g. '30 episodes on the batched kinematic engine, 6 on the scalar loop'."""
        return (
            f"{self.engines[BATCHED]} episodes on the batched kinematic engine, "
            f"{self.engines[SCALAR]} on the scalar loop"
        )
