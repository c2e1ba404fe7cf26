"""Where episodes run: in this process, on a local `spawn` process pool, or on a Dask cluster.

Every executor calls the same `run_spec` and yields records as episodes finish (in any order).
Closing the iterator early (Ctrl-C) cancels what has not started.
"""

from __future__ import annotations

import multiprocessing
from collections.abc import Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import Any, Protocol

from localmotion.errors import UsageError, import_extra
from localmotion.sweep.episodes import EpisodeSpec, Record, run_in_fresh_process, run_spec

EXECUTOR_NAMES = ("process", "inline", "dask")


class ExecutorError(UsageError):
    """An executor cannot be used as asked (missing extra, unreachable scheduler…)."""


class Executor(Protocol):
    """Runs episode specs and yields their records as they finish."""

    def run(self, specs: Sequence[EpisodeSpec]) -> Iterator[Record]:
        """Records of `specs`, in completion order."""
        ...


class InlineExecutor:
    """Runs the episodes one after another in this process (debugging, profiling)."""

    def run(self, specs: Sequence[EpisodeSpec]) -> Iterator[Record]:
        """Records of `specs`, in order."""
        for spec in specs:
            yield run_spec(spec)


class ProcessExecutor:
    """A local pool of `workers` fresh (`spawn`) processes.

    If a worker dies (a crashing simulator, the OOM killer), the episodes that may have been on
    it are rerun one per fresh process, so the culprit is recorded as failed and the others
    complete; the pool then restarts for the rest.
    """

    def __init__(self, workers: int) -> None:
        if workers < 1:
            raise ExecutorError(f"--workers must be at least 1 (got {workers})")
        self.workers = workers
        self.worker_deaths = 0  # times a worker died during `run`

    def run(self, specs: Sequence[EpisodeSpec]) -> Iterator[Record]:
        """Records of `specs`, in completion order; at most `workers` run at once."""
        remaining = list(specs)
        while remaining:
            finished: set[str] = set()
            broken = yield from self._pool_run(remaining, finished)
            remaining = [spec for spec in remaining if spec.key not in finished]
            if broken:
                self.worker_deaths += 1
                # The pool hands out work in order: the dead worker held one of these.
                suspects = remaining[: self.workers + 1]
                for spec in suspects:
                    yield run_in_fresh_process(spec)
                remaining = remaining[len(suspects) :]

    def _pool_run(self, specs: list[EpisodeSpec], finished: set[str]) -> Iterator[Record]:
        """Run `specs` on one pool; return True if a worker died (the pool is then broken)."""
        context = multiprocessing.get_context("spawn")
        pool = ProcessPoolExecutor(max_workers=min(self.workers, len(specs)), mp_context=context)
        try:
            pending: set[Future[Record]] = {pool.submit(run_spec, spec) for spec in specs}
            broken = False
            while pending and not broken:
                done, pending = wait(pending, return_when=FIRST_COMPLETED)
                for future in done:
                    try:
                        record = future.result()
                    except BrokenProcessPool:
                        broken = True
                        continue
                    finished.add(str(record["key"]))
                    yield record
            return broken
        finally:
            pool.shutdown(wait=True, cancel_futures=True)


class DaskExecutor:
    """Sends episodes to an existing Dask distributed cluster (`pip install 'localmotion[dask]'`).

    Give the scheduler `address`, or an existing `distributed.Client`.
    """

    def __init__(self, address: str | None = None, client: Any = None) -> None:
        if (address is None) == (client is None):
            raise ExecutorError("the dask executor needs a scheduler address (--scheduler)")
        self.address = address
        self.client = client

    def run(self, specs: Sequence[EpisodeSpec]) -> Iterator[Record]:
        """Records of `specs`, in completion order."""
        distributed = import_extra("distributed", "the dask executor", "dask")
        Client, as_completed = distributed.Client, distributed.as_completed  # noqa: N806
        client = self.client
        own = client is None
        if own:
            try:
                client = Client(self.address, timeout="10s")
            except OSError as exc:
                raise ExecutorError(f"--scheduler {self.address}: cannot connect ({exc})") from None
        futures = [
            client.submit(run_spec, spec, key=f"localmotion-episode-{spec.key}", pure=False)
            for spec in specs
        ]
        try:
            for future in as_completed(futures):
                yield future.result()
        finally:
            client.cancel(futures)
            if own:
                client.close()


def make_executor(name: str, workers: int, scheduler: str | None) -> Executor:
    """The executor called `name` ('process', 'inline' or 'dask')."""
    if name == "process":
        return ProcessExecutor(workers)
    if name == "inline":
        return InlineExecutor()
    if name == "dask":
        return DaskExecutor(scheduler)
    raise ExecutorError(f"--executor: unknown '{name}'; choose one of {', '.join(EXECUTOR_NAMES)}")
