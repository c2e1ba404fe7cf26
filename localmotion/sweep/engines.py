"""Which engine runs a benchmark's episodes: the batched kinematic engine where it applies,
the executor's scalar loop for the rest.

`BatchedExecutor` wraps any executor. The episodes the batched engine can take (the
kinematic backend and a controller class that declares a `batched_law`) are stepped in
lockstep in this process (`localmotion.run.batch`); every other one goes to the wrapped
executor unchanged. Both give the same records; each record's `timing.engine` says which ran.
"""

from __future__ import annotations

import os
import time
from collections import Counter
from collections.abc import Iterator, Sequence

from localmotion.config.loading import load_run
from localmotion.errors import UsageError
from localmotion.plugins import controllers
from localmotion.run.batch import BATCHED, CHUNK, SCALAR, EpisodeTask, iter_episodes
from localmotion.sweep.episodes import EpisodeSpec, Record, outcome, run_here
from localmotion.sweep.executors import Executor

KINEMATIC = "kinematic"


def may_batch(spec: EpisodeSpec) -> bool:
    """Whether the batched engine may take the episode (it still runs a path with cusps, or
    anything else it cannot step, with the scalar loop)."""
    if spec.backend != KINEMATIC:
        return False
    kind = str(spec.controller.get("type"))
    return kind in controllers() and controllers().get(kind).batched_law is not None


def run_batch(specs: Sequence[EpisodeSpec]) -> Iterator[Record]:
    """The records of `specs`, run by the batched engine, as their episodes end."""
    tasks = []
    for spec in specs:
        data = {"scenario": spec.scenario, "controller": spec.controller, "seed": spec.seed}
        config = load_run(data)
        tasks.append(EpisodeTask(config.scenario, config.controller, config.seed))
    start_s = time.perf_counter()
    done: set[int] = set()
    try:
        for index, result, engine in iter_episodes(tasks):
            fields = outcome(result)
            # wall time per episode: the batch's so far, shared by the episodes it finished
            fields["timing"].update(
                wall_s=(time.perf_counter() - start_s) / (len(done) + 1),
                pid=os.getpid(),
                engine=engine,
            )
            done.add(index)
            yield {**specs[index].to_json(), **fields}
    except Exception:  # one episode that cannot start (or a bug) must not end a sweep
        for index, spec in enumerate(specs):
            if index not in done:
                record = run_here(spec)
                record["timing"]["engine"] = SCALAR
                yield record


ENGINE_CHOICES = ("auto", "scalar")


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

    def run(self, specs: Sequence[EpisodeSpec]) -> Iterator[Record]:
        """Records of `specs`: the batched ones first, chunk by chunk, then the others."""
        batch = [spec for spec in specs if self.batched and may_batch(spec)]
        rest = [spec for spec in specs if not (self.batched and may_batch(spec))]
        for start in range(0, len(batch), self.chunk):
            for record in run_batch(batch[start : start + self.chunk]):
                self.engines[record["timing"]["engine"]] += 1
                yield record
        for record in self.inner.run(rest):
            self.engines[SCALAR] += 1
            yield record

    def describe(self) -> str:
        """E.g. '30 episodes on the batched kinematic engine, 6 on the scalar loop'."""
        return (
            f"{self.engines[BATCHED]} episodes on the batched kinematic engine, "
            f"{self.engines[SCALAR]} on the scalar loop"
        )
