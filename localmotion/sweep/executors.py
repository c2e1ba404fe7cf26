"""Where episodes run: in this process, on a local pool of `spawn` processes, or on Dask.

Every executor calls the same `chunk_records`, takes the specs as a stream (never all at once)
and yields records as episodes finish, in any order. Episodes travel in chunks sized so that a
chunk takes about CHUNK_TARGET_S (DASK_CHUNK_TARGET_S on Dask), which keeps the per-episode
cost of the transport small.
`run_batched` hands episodes the batched engine takes to the workers in one share each, so
that engine too runs on every worker; `call` spreads other jobs (the report's figures) over
them. Closing an iterator early (Ctrl-C, SIGTERM) stops the workers.
"""

from __future__ import annotations

import contextlib
import itertools
import math
import multiprocessing
import os
import signal
import socket
import threading
import time
import traceback
from collections import deque
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from multiprocessing.connection import Connection, wait
from typing import Any, Protocol

from localmotion.errors import UsageError, import_extra
from localmotion.run.limits import EPISODE_LIMIT_S, timed_out
from localmotion.sweep.episodes import (
    TRACE_TICKS,
    EpisodeSpec,
    Record,
    chunk_records,
    close_own_process,
    failed_record,
    run_batch,
    run_chunk,
    run_in_fresh_process,
    run_spec,
)
from localmotion.sweep.lifeline import exit_with_parent

EXECUTOR_NAMES = ("process", "inline", "dask")
CHUNK_TARGET_S = 0.25  # wall time a chunk of episodes should take [s]
# Dask pays more per task (scheduler round trip, the worker's event loop between tasks) than
# the pool per chunk: its chunks last longer.
DASK_CHUNK_TARGET_S = 1.0
MAX_CHUNK = 256  # episodes per chunk at most
CONNECT_TIMEOUT_S = 2.0  # how long to try reaching a Dask scheduler [s]
STOP_GRACE_S = 2.0  # how long workers get to exit before they are terminated [s]
# The pool's watchdog. A worker's heartbeat thread stamps the time every HEARTBEAT_S; one
# whose stamp is HEARTBEAT_TIMEOUT_S old (stopped, or stuck in code that holds the GIL) is
# killed and its episode rerun once in a fresh process. One still inside an episode
# KILL_GRACE_S after the episode's limit (its own timer could not interrupt it) is killed and
# the episode recorded as timed out. The pool looks every WATCH_S.
HEARTBEAT_S = 0.5  # [s]
HEARTBEAT_TIMEOUT_S = 30.0  # [s]
START_TIMEOUT_S = 120.0  # how long a new worker may take to send its first heartbeat [s]
KILL_GRACE_S = 5.0  # [s]
WATCH_S = 1.0  # [s]
# Slots of a worker's shared clock: last heartbeat, episode start (0: none), and whether numba
# has begun compiling the compiled engine there (1.0: yes).
BEAT, EPISODE, COMPILING = 0, 1, 2
STALLED, OVERDUE = "stalled", "overdue"  # why the watchdog ends a worker
# Dask settings for a local cluster this module starts, so that episodes share the CPU and the
# GIL with as little of Dask's own bookkeeping as possible: no sampling of the running task's
# stack every 10 ms for the dashboard's profile, the event loop's health tick every 0.5 s
# instead of 20 ms, the memory monitor every 2 s instead of 100 ms, the system monitor every
# 2 s instead of 500 ms and without disk counters, and no GIL sampling.
LOCAL_WORKER_CONFIG = {
    "distributed.worker.profile.enabled": False,
    "distributed.admin.tick.interval": "500ms",
    "distributed.worker.memory.monitor-interval": "2s",
    "distributed.admin.system-monitor.interval": "2s",
    "distributed.admin.system-monitor.disk": False,
    "distributed.admin.system-monitor.gil.enabled": False,
}
# Dask starts its workers with MALLOC_TRIM_THRESHOLD_=65536, so that glibc hands freed memory
# back at once; episodes allocate and free small arrays all the time, and paid for it in page
# faults (about 0.4 ms of a 5 ms episode). The local cluster's workers keep glibc's default.
DROPPED_WORKER_ENVIRON = ("MALLOC_TRIM_THRESHOLD_",)


class ExecutorError(UsageError):
    """An executor cannot be used as asked (missing extra, unreachable scheduler…)."""


Job = tuple[Callable[..., Any], tuple[Any, ...]]  # a picklable function and its arguments


def check_workers(workers: int) -> int:
    """`workers` (`--workers`) if it is at least 1, else an `ExecutorError`."""
    if workers < 1:
        raise ExecutorError(f"--workers must be at least 1 (got {workers})")
    return workers


def call_here(jobs: Sequence[Job]) -> list[Any]:
    """`function(*args)` of every job, one after another in this process."""
    return [function(*args) for function, args in jobs]


class Executor(Protocol):
    """Runs episode specs and yields their records as they finish."""

    workers: int  # processes that run episodes at once
    # Called once, as numba begins compiling the compiled engine (not when it loads it from
    # its cache); a Dask cluster's workers are out of reach and never call it.
    on_compile: Callable[[], None] | None

    def connect(self) -> None:
        """Get ready (reach a cluster…), or raise before anything is written."""
        ...

    def run(self, specs: Iterable[EpisodeSpec], trace_ticks: int | None) -> Iterator[Record]:
        """Records of `specs`, in completion order."""
        ...

    def run_batched(
        self, specs: Sequence[EpisodeSpec], trace_ticks: int | None
    ) -> Iterator[Record]:
        """Records of `specs` (episodes that `may_batch`) from the batched engine, one share of
        them per worker, in completion order."""
        ...

    def call(self, jobs: Sequence[Job]) -> list[Any]:
        """`function(*args)` of every job (in job order), spread over the workers where their
        files are this machine's."""
        ...

    def close(self) -> None:
        """Release what `connect` acquired (safe to call more than once)."""
        ...


def batched_shares(specs: Sequence[EpisodeSpec], workers: int) -> list[list[EpisodeSpec]]:
    """`specs` in at most `workers` shares of about equal size, the episodes of one compiled
    loop (one controller on one vehicle type) kept together as far as that allows: a cold
    numba cache then compiles each loop on one worker, not on all of them at once. Groups
    larger than an equal share are cut into pieces; the pieces go, largest first, to the
    share with the fewest episodes. Which share an episode lands in does not change its bits."""
    groups: dict[tuple[str, str], list[EpisodeSpec]] = {}
    for spec in specs:
        vehicle = spec.scenario.get("vehicle") or {}
        key = (str(spec.controller.get("type")), str(vehicle.get("type")))
        groups.setdefault(key, []).append(spec)
    size = max(1, math.ceil(len(specs) / workers))
    pieces = [
        group[at : at + size] for group in groups.values() for at in range(0, len(group), size)
    ]
    shares: list[list[EpisodeSpec]] = [[] for _ in range(workers)]
    for piece in sorted(pieces, key=len, reverse=True):  # stable: first seen first
        min(shares, key=len).extend(piece)
    return [share for share in shares if share]


@dataclass
class ChunkSizer:
    """Chunk sizes that make a chunk last about `target_s`, from the episode times seen."""

    target_s: float = CHUNK_TARGET_S  # wall time a chunk should take [s]
    mean_s: float = math.nan  # running mean of an episode's wall time [s]
    seen: int = 0

    def observe(self, record: Record) -> None:
        """Learn from one finished episode's wall time."""
        wall_s = (record.get("timing") or {}).get("wall_s")
        if isinstance(wall_s, int | float) and math.isfinite(wall_s):
            self.seen += 1
            previous = 0.0 if math.isnan(self.mean_s) else self.mean_s
            self.mean_s = previous + (wall_s - previous) / min(self.seen, 50)

    def size(self) -> int:
        """Episodes for the next chunk (1 until an episode time is known)."""
        if math.isnan(self.mean_s):
            return 1
        return max(1, min(MAX_CHUNK, int(self.target_s / max(self.mean_s, 1e-6))))


class InlineExecutor:
    """Runs the episodes one after another in this process (debugging, profiling), each
    within `limit_s` [s] of wall time (None: no limit)."""

    workers = 1

    def __init__(self, limit_s: float | None = EPISODE_LIMIT_S) -> None:
        self.limit_s = limit_s
        self.on_compile: Callable[[], None] | None = None  # called if numba compiles

    def connect(self) -> None:
        """Nothing to prepare."""

    def run(
        self, specs: Iterable[EpisodeSpec], trace_ticks: int | None = TRACE_TICKS
    ) -> Iterator[Record]:
        """Records of `specs`, in order."""
        for spec in specs:
            yield run_spec(spec, trace_ticks, self.limit_s)

    def run_batched(
        self, specs: Sequence[EpisodeSpec], trace_ticks: int | None = TRACE_TICKS
    ) -> Iterator[Record]:
        """Records of `specs` from the batched engine, in this process."""
        yield from run_batch(specs, trace_ticks, self.on_compile)

    def call(self, jobs: Sequence[Job]) -> list[Any]:
        """`call_here`."""
        return call_here(jobs)

    def close(self) -> None:
        """End the child interpreter of this thread's SUMO-like episodes, if one runs."""
        close_own_process()


# `chunk_records` arguments for a worker
Task = tuple[list[EpisodeSpec], int | None, bool, float | None, Callable[[], None] | None]
_END = object()  # the end of a job's items


@dataclass(frozen=True)
class _Failed:
    """A job that raised in a worker: its traceback."""

    traceback: str


def _called(function: Callable[..., Any], args: tuple[Any, ...]) -> Iterator[Any]:
    """A job's result (or `_Failed`) as a one-item stream, as a worker sends it back."""
    try:
        yield function(*args)
    except Exception:
        yield _Failed(traceback.format_exc())


_worker_clock: Any = None  # in a pool worker, its clock (`_worker_main` sets it)


def _compiling() -> None:
    """A batched share's `on_compile` in a worker: tell the pool through the clock."""
    _worker_clock[COMPILING] = 1.0


def _worker_main(conn: Connection, parent_pid: int, clock: Any) -> None:
    """A pool worker: for each (function, args, timed) received send every item
    `function(*args)` yields (one record per episode, one result per job); stop on None.

    `clock` is shared with the pool: a heartbeat thread stamps `clock[BEAT]`, while a
    `timed` job computes an item `clock[EPISODE]` holds when it began, and `_compiling` sets
    `clock[COMPILING]`.
    """
    global _worker_clock
    _worker_clock = clock
    exit_with_parent(parent_pid)
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent handles Ctrl-C and stops us
    _start_heartbeat(clock)
    try:
        while True:
            message: tuple[Callable[..., Iterator[Any]], tuple[Any, ...], bool] | None
            message = conn.recv()
            if message is None:
                return
            function, args, timed = message
            items = function(*args)
            while True:
                clock[EPISODE] = time.monotonic() if timed else 0.0
                item = next(items, _END)
                clock[EPISODE] = 0.0
                if item is _END:
                    break
                conn.send(item)
    except (KeyboardInterrupt, SystemExit):  # raised by an episode: the pool reruns it apart
        os._exit(1)


def _start_heartbeat(clock: Any) -> None:
    """Stamp `clock[BEAT]` every HEARTBEAT_S from a daemon thread."""

    def beat() -> None:
        while True:
            clock[BEAT] = time.monotonic()
            time.sleep(HEARTBEAT_S)

    threading.Thread(target=beat, name="localmotion-heartbeat", daemon=True).start()


@dataclass
class _Worker:
    process: Any  # multiprocessing.Process
    conn: Connection
    clock: Any  # shared with the worker: its last heartbeat and episode start (monotonic) [s]
    started_s: float = field(default_factory=time.monotonic)  # when it was started [s]
    outstanding: deque[EpisodeSpec] = field(default_factory=deque)  # sent, no record yet

    def trouble(self, limit_s: float | None) -> str | None:
        """STALLED (no heartbeat for too long), OVERDUE (in one episode too long) or None."""
        now, beat, episode = time.monotonic(), self.clock[BEAT], self.clock[EPISODE]
        if beat == 0.0:  # no heartbeat yet: still starting
            return STALLED if now - self.started_s > START_TIMEOUT_S else None
        if now - beat > HEARTBEAT_TIMEOUT_S:
            return STALLED
        if episode and limit_s is not None and now - episode > limit_s + KILL_GRACE_S:
            return OVERDUE
        return None

    def settle(self, key: str) -> None:
        """Drop the first outstanding spec with `key` (the head, unless a batched share's
        episodes end out of order)."""
        for index, spec in enumerate(self.outstanding):
            if spec.key == key:
                del self.outstanding[index]
                return


class ProcessExecutor:
    """A local pool of `workers` fresh (`spawn`) processes, each fed chunks of episodes,
    each episode within `limit_s` [s] of wall time (None: no limit).

    The workers start with `connect` (or the first run) and serve every run until `close`,
    so a caller that runs several batches pays for their start once. They end with this
    process, however it ends (they watch their parent). If a worker dies (a crashing
    simulator, the OOM killer), the first episode it had not finished is rerun in a fresh
    process, so a culprit is recorded as failed and the others complete; the rest of its
    chunk goes to the other workers and a new worker takes its place. A worker that stops
    sending heartbeats (SIGSTOP) is killed and counts as dead; one stuck in an episode past
    its limit is killed and the episode recorded as timed out.
    """

    def __init__(self, workers: int, limit_s: float | None = EPISODE_LIMIT_S) -> None:
        self.workers = check_workers(workers)
        self.limit_s = limit_s
        self.worker_deaths = 0  # times a worker died during a run
        self._context = multiprocessing.get_context("spawn")
        self._pool: list[_Worker] = []
        self.on_compile: Callable[[], None] | None = None  # called once a worker compiles
        self._compile_told = False

    def connect(self) -> None:
        """Start the workers (they load while the caller prepares the run)."""
        self._staff()

    def close(self) -> None:
        """Stop the workers (safe to call more than once)."""
        _stop(self._pool)
        self._pool.clear()

    def _staff(self) -> None:
        """Drop workers that died idle and start new ones up to `workers`."""
        for worker in [w for w in self._pool if not w.outstanding and not w.process.is_alive()]:
            self._pool.remove(worker)
            worker.conn.close()
            self.worker_deaths += 1
        while len(self._pool) < self.workers:
            parent, child = self._context.Pipe()
            clock = self._context.RawArray("d", 3)
            process = self._context.Process(
                target=_worker_main,
                args=(child, os.getpid(), clock),
                name="localmotion-worker",
                daemon=True,
            )
            process.start()
            child.close()
            self._pool.append(_Worker(process, parent, clock))

    def run(
        self, specs: Iterable[EpisodeSpec], trace_ticks: int | None = TRACE_TICKS
    ) -> Iterator[Record]:
        """Records of `specs`, in completion order; at most `workers` run at once."""
        return self._until_done(iter(specs), trace_ticks)

    def run_batched(
        self, specs: Sequence[EpisodeSpec], trace_ticks: int | None = TRACE_TICKS
    ) -> Iterator[Record]:
        """Records of `specs` from the batched engine: every worker steps one share of them
        (`batched_shares`)."""
        self._staff()
        for worker, share in zip(self._pool, batched_shares(specs, self.workers), strict=False):
            _send(worker, (share, trace_ticks, True, None, _compiling))
        return self._until_done(iter(()), trace_ticks)

    def call(self, jobs: Sequence[Job]) -> list[Any]:
        """`function(*args)` of every job, each on the next idle worker (a job whose worker
        dies or stalls runs here); a job that raises is a `RuntimeError` with the worker's
        traceback."""
        self._staff()
        queue, results = deque(enumerate(jobs)), [None] * len(jobs)
        running: dict[int, tuple[_Worker, int]] = {}  # id(worker) -> (worker, job index)
        finished = False
        try:
            while queue or running:
                for worker in self._pool:
                    if queue and id(worker) not in running and not worker.outstanding:
                        index, job = queue.popleft()
                        worker.conn.send((_called, job, False))
                        running[id(worker)] = (worker, index)
                if not running:  # every worker has episodes outstanding (a run not yet read)
                    index, job = queue.popleft()
                    results[index] = call_here([job])[0]
                    continue
                waiting = [w for w, _ in running.values()]
                wait([w.conn for w in waiting] + [w.process.sentinel for w in waiting], WATCH_S)
                for key, (worker, index) in list(running.items()):
                    stalled = worker.trouble(None) == STALLED
                    if stalled:  # its job runs here instead
                        worker.process.kill()
                    if stalled or _poll(worker.conn) or not worker.process.is_alive():
                        del running[key]
                        results[index] = self._result(worker, jobs[index])
            finished = True
        finally:
            if not finished:
                self.close()
        return results

    def _result(self, worker: _Worker, job: Job) -> Any:
        """What `worker` sent back for `job` (run here if the worker died)."""
        result = _receive(worker.conn)
        if result is None:
            self._pool.remove(worker)
            worker.process.join()
            worker.conn.close()
            self.worker_deaths += 1
            self._staff()
            return call_here([job])[0]
        if isinstance(result, _Failed):
            raise RuntimeError(f"{job[0].__name__} failed in a worker:\n{result.traceback}")
        return result

    def _until_done(
        self, stream: Iterator[EpisodeSpec], trace_ticks: int | None
    ) -> Iterator[Record]:
        """Feed `stream` to the workers and yield records until none is outstanding; the
        workers are stopped if the caller stops early."""
        retry: deque[EpisodeSpec] = deque()  # specs of a dead worker's chunk, to hand out again
        sizer = ChunkSizer()
        finished = False
        try:
            while True:
                self._feed(stream, retry, sizer, trace_ticks)
                if not any(worker.outstanding for worker in self._pool):
                    finished = True
                    return
                yield from self._collect(retry, sizer, trace_ticks)
        finally:
            if not finished:
                self.close()

    def _feed(
        self,
        stream: Iterator[EpisodeSpec],
        retry: deque[EpisodeSpec],
        sizer: ChunkSizer,
        trace_ticks: int | None,
    ) -> None:
        """Top up every worker to two chunks' worth of episodes, starting workers as needed."""
        self._staff()
        size = sizer.size()
        for worker in self._pool:
            if len(worker.outstanding) < size:
                chunk = list(itertools.islice(itertools.chain(_drain(retry), stream), size))
                if not chunk:
                    return
                _send(worker, (chunk, trace_ticks, False, self.limit_s, None))

    def _collect(
        self, retry: deque[EpisodeSpec], sizer: ChunkSizer, trace_ticks: int | None
    ) -> Iterator[Record]:
        """Wait (at most WATCH_S) for records or dead workers; yield the records, end the
        workers in trouble and replace the dead."""
        busy = [w for w in self._pool if w.outstanding]
        wait([w.conn for w in busy] + [w.process.sentinel for w in busy], WATCH_S)
        self._tell_compiling(busy)
        ended: list[tuple[_Worker, str | None]] = []
        for worker in busy:
            closed = yield from _records(worker, sizer)
            alive = not closed and worker.process.is_alive()
            trouble = worker.trouble(self.limit_s) if alive and worker.outstanding else None
            if alive and trouble is None:
                continue
            if alive:
                worker.process.kill()
            ended.append((worker, trouble))
        for worker, trouble in ended:
            self._pool.remove(worker)
            yield from self._bury(worker, retry, trace_ticks, trouble)

    def _tell_compiling(self, workers: list[_Worker]) -> None:
        """Call `on_compile` (once) when one of `workers` has begun compiling."""
        if self.on_compile is None or self._compile_told:
            return
        if any(worker.clock[COMPILING] for worker in workers):
            self._compile_told = True
            self.on_compile()

    def _bury(
        self,
        worker: _Worker,
        retry: deque[EpisodeSpec],
        trace_ticks: int | None,
        trouble: str | None,
    ) -> Iterator[Record]:
        """A worker died or was killed: its first unfinished episode is recorded as timed out
        (OVERDUE) or rerun in a fresh process; the rest are requeued (to run one by one)."""
        began = worker.clock[EPISODE]
        worker.process.join()
        worker.conn.close()
        self.worker_deaths += trouble != OVERDUE
        if worker.outstanding:
            culprit = worker.outstanding.popleft()
            retry.extendleft(reversed(worker.outstanding))
            worker.outstanding.clear()
            if trouble == OVERDUE:
                wall_s = time.monotonic() - began
                yield failed_record(culprit, timed_out(self.limit_s or 0.0), wall_s)
            else:
                yield run_in_fresh_process(culprit, trace_ticks, self.limit_s)


def _records(worker: _Worker, sizer: ChunkSizer) -> Iterator[Record]:
    """The records `worker` has sent so far; returns whether its pipe closed (it is gone)."""
    while worker.outstanding and _poll(worker.conn):
        record = _receive(worker.conn)
        if record is None:
            return True
        worker.settle(str(record["key"]))
        sizer.observe(record)
        yield record
    return False


def _drain(queue: deque[EpisodeSpec]) -> Iterator[EpisodeSpec]:
    while queue:
        yield queue.popleft()


def _send(worker: _Worker, task: Task) -> None:
    worker.conn.send((chunk_records, task, not task[2]))  # batched shares are not timed
    worker.outstanding.extend(task[0])


def _poll(conn: Connection) -> bool:
    try:
        return conn.poll()
    except OSError:
        return False


def _receive(conn: Connection) -> Record | None:
    try:
        return conn.recv()
    except (EOFError, OSError):
        return None


def _stop(pool: list[_Worker]) -> None:
    """Ask idle workers to exit, terminate busy ones, and wait for all of them."""
    for worker in pool:
        with contextlib.suppress(OSError):
            if worker.outstanding:
                worker.process.terminate()
            else:
                worker.conn.send(None)
    deadline = time.monotonic() + STOP_GRACE_S
    for worker in pool:
        worker.process.join(max(0.0, deadline - time.monotonic()))
        if worker.process.is_alive():
            worker.process.kill()
            worker.process.join()
        worker.conn.close()


class DaskExecutor:
    """Sends chunks of episodes to a Dask cluster (`pip install 'localmotion[dask]'`).

    Give the scheduler `address`, an existing `distributed.Client`, or neither: then a
    `LocalCluster` of `workers` single-threaded worker processes is started on this machine
    (its dashboard is at `dashboard_link`). Each episode gets `limit_s` [s] of wall time
    (None: no limit): a worker thread cannot take a timer, so it runs the episode in a child
    interpreter that can (`run_spec`).
    """

    def __init__(
        self,
        address: str | None = None,
        workers: int = 1,
        client: Any = None,
        limit_s: float | None = EPISODE_LIMIT_S,
    ) -> None:
        if address is not None and client is not None:
            raise ExecutorError("give a Dask scheduler address or a client, not both")
        self.address = address
        self.workers = check_workers(workers)
        self.client = client
        self.limit_s = limit_s
        self.dashboard_link: str | None = None
        self.on_compile: Callable[[], None] | None = None  # never called (see `Executor`)
        self._cluster: Any = None
        self._own_client = False

    def connect(self) -> None:
        """Reach the scheduler (at most CONNECT_TIMEOUT_S) or start a local cluster; then
        `workers` is the cluster's number of workers."""
        if self.client is None:
            self._reach()
        self.workers = len(self.client.scheduler_info().get("workers", {})) or self.workers

    def _reach(self) -> None:
        if self.address is not None:
            _reachable(self.address)  # before the slow import of distributed
        distributed = import_extra("distributed", "the dask executor", "dask")
        if self.address is None:
            import dask

            environ = dask.config.get("distributed.nanny.pre-spawn-environ", {})
            kept = {k: v for k, v in environ.items() if k not in DROPPED_WORKER_ENVIRON}
            settings = {**LOCAL_WORKER_CONFIG, "distributed.nanny.pre-spawn-environ": kept}
            with dask.config.set(settings):  # the workers take it when they start
                self._cluster = distributed.LocalCluster(
                    n_workers=self.workers,
                    threads_per_worker=1,
                    processes=True,
                    dashboard_address=":0",
                )
            self.dashboard_link = self._cluster.dashboard_link
        try:
            self.client = distributed.Client(
                self._cluster or self.address, timeout=CONNECT_TIMEOUT_S
            )
        except (OSError, TimeoutError, ValueError) as exc:
            self.close()
            raise _unreachable(self.address, exc) from None
        self._own_client = True

    def run(
        self, specs: Iterable[EpisodeSpec], trace_ticks: int | None = TRACE_TICKS
    ) -> Iterator[Record]:
        """Records of `specs`, in completion order; a bounded number of chunks in flight."""
        if self.client is None:
            self.connect()
        stream, sizer = iter(specs), ChunkSizer(DASK_CHUNK_TARGET_S)
        chunks = iter(lambda: list(itertools.islice(stream, sizer.size())), [])
        yield from self._completed(chunks, 2 * self.workers, trace_ticks, False, sizer.observe)

    def run_batched(
        self, specs: Sequence[EpisodeSpec], trace_ticks: int | None = TRACE_TICKS
    ) -> Iterator[Record]:
        """Records of `specs` from the batched engine, one share per worker of the cluster
        (`batched_shares`)."""
        if self.client is None:
            self.connect()
        shares = batched_shares(specs, self.workers)
        yield from self._completed(iter(shares), self.workers, trace_ticks, True)

    def _completed(
        self,
        chunks: Iterator[list[EpisodeSpec]],
        window: int,
        trace_ticks: int | None,
        batched: bool,
        observe: Callable[[Record], None] | None = None,
    ) -> Iterator[Record]:
        """Records of `chunks` (`batched`: shares for the batched engine), each shown to
        `observe` first, at most `window` chunks in flight; what is in flight is cancelled if
        the caller stops early."""
        from distributed import as_completed

        pending = as_completed()
        futures: set[Any] = set()

        def top_up() -> None:
            for chunk in itertools.islice(chunks, window - len(futures)):
                limit_s = None if batched else self.limit_s
                future = self.client.submit(
                    run_chunk, chunk, trace_ticks, batched, limit_s, pure=False
                )
                futures.add(future)
                pending.add(future)

        try:
            top_up()
            for future in pending:
                futures.discard(future)
                for record in future.result():
                    if observe is not None:
                        observe(record)
                    yield record
                top_up()
        finally:
            if futures:
                self.client.cancel(list(futures))

    def call(self, jobs: Sequence[Job]) -> list[Any]:
        """`call_here`: a cluster's workers may not see this machine's files."""
        return call_here(jobs)

    def close(self) -> None:
        """Close the client and the local cluster this executor started."""
        if self._own_client and self.client is not None:
            self.client.close()
            self.client = None
            self._own_client = False
        if self._cluster is not None:
            self._cluster.close()
            self._cluster = None


def _unreachable(address: str | None, exc: BaseException) -> ExecutorError:
    reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
    return ExecutorError(
        f"--scheduler {address}: cannot reach a Dask scheduler within {CONNECT_TIMEOUT_S:g} s "
        f"({reason}); give tcp://HOST:PORT of a running `dask scheduler`, or leave "
        "--scheduler out to start a local cluster"
    )


def _reachable(address: str) -> None:
    """For a tcp:// address, open and close a TCP connection (an `ExecutorError` if that
    fails within CONNECT_TIMEOUT_S); other protocols are left to Dask."""
    scheme, _, rest = address.rpartition("://")
    if scheme not in ("", "tcp"):
        return
    host, _, port = rest.partition("/")[0].rpartition(":")
    try:
        with socket.create_connection((host.strip("[]"), int(port)), CONNECT_TIMEOUT_S):
            pass
    except ValueError:
        raise ExecutorError(f"--scheduler: '{address}' has no port; give tcp://HOST:PORT") from None
    except OSError as exc:
        raise _unreachable(address, exc) from None


def make_executor(
    name: str, workers: int, scheduler: str | None, limit_s: float | None = EPISODE_LIMIT_S
) -> Executor:
    """The executor called `name` ('process', 'inline' or 'dask'); episodes get `limit_s` [s]
    of wall time each."""
    if scheduler is not None and name != "dask":
        raise ExecutorError(f"--scheduler is for --executor dask only (got --executor {name})")
    if name == "process":
        return ProcessExecutor(workers, limit_s)
    if name == "inline":
        return InlineExecutor(limit_s)
    if name == "dask":
        return DaskExecutor(scheduler, workers, limit_s=limit_s)
    raise ExecutorError(f"--executor: unknown '{name}'; choose one of {', '.join(EXECUTOR_NAMES)}")
