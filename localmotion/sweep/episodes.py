"""One benchmark episode: its fully-resolved spec, its stable key, and the record it produces.

A record is a plain JSON object. Everything in it except `timing` (compute and wall times, the
worker's pid) depends only on the spec, so two runs of the same spec (on any executor) give
equal records once `timing` is dropped.
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import json
import math
import os
import select
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import asdict, dataclass, field
from typing import IO, Any

import numpy as np

from localmotion.config.loading import RunConfig, load_run
from localmotion.errors import ControllerError
from localmotion.interfaces import ScenarioConfig
from localmotion.plugins import backends, controllers, make_backend, make_controller
from localmotion.run.batch import SCALAR, EpisodeTask, iter_episodes
from localmotion.run.compiling import compiles_noticed
from localmotion.run.episode import EpisodeResult, run_episode
from localmotion.run.limits import EpisodeTimeout, timed_out, wall_clock_limit
from localmotion.run.log import LOG_COLUMNS, json_safe

Record = dict[str, Any]

TIMING_FIELDS = ("mean_compute_us", "p95_compute_us")  # metrics that depend on the machine
NOT_COMPARED = ("timing", "trace")  # parts of a record that differ between two runs of a spec
PROFILE_BINS = 40  # the cross-track profile: mean error per 1/40 of the path
PROFILE_DIGITS = 4  # significant digits kept in the profile
_PROFILE_FORMAT = f"%.{PROFILE_DIGITS}g"
# Per-tick log columns a trace leaves out: the machine-dependent compute time, and the closest
# and lookahead points, which follow from the path, the progress and the lookahead distance.
TRACE_LEFT_OUT = frozenset(
    {"compute_us", "closest_x_m", "closest_y_m", "lookahead_x_m", "lookahead_y_m"}
)
TRACE_COLUMNS = tuple(name for name in LOG_COLUMNS if name not in TRACE_LEFT_OUT)
PATH_COLUMNS = ("path_x_m", "path_y_m")  # a trace's reference path
TRACE_PATH_POINTS = 200  # reference-path points kept with a trace
TRACE_TICKS = 150  # ticks a decimated trace keeps (evenly spaced, first and last included)
FRESH_GRACE_S = 10.0  # how long past its limit a child interpreter may take to start and end [s]


def file_digests(scenario: ScenarioConfig) -> dict[str, str]:
    """SHA-256 of the contents of every file the scenario reads, by path."""
    digests = {}
    for file in scenario.input_files():
        digest = hashlib.sha256()
        with open(file, "rb") as handle:
            for block in iter(lambda: handle.read(1 << 20), b""):
                digest.update(block)
        digests[str(file)] = digest.hexdigest()
    return digests


def episode_key(
    controller: dict[str, Any],
    scenario: dict[str, Any],
    seed: int,
    files: dict[str, str] | None = None,
) -> str:
    """Stable id of an episode: a hash of the resolved controller, scenario and seed, and of
    the contents of the files the scenario reads (`files`: digest by path), so that an edited
    waypoint file or network gives new episodes."""
    return seeded_key(cell_text(controller, scenario, files), seed)


def cell_text(
    controller: dict[str, Any], scenario: dict[str, Any], files: dict[str, str] | None = None
) -> str:
    """What `episode_key` hashes, up to the seed: the sorted, compact JSON of the content
    without its closing brace (the seed sorts last), the same for every seed of a cell."""
    content: dict[str, Any] = {"controller": controller, "scenario": scenario}
    if files:
        content["files"] = files
    return json.dumps(content, sort_keys=True, separators=(",", ":"))[:-1]


def seeded_key(cell: str, seed: int) -> str:
    """`episode_key` of the cell whose `cell_text` is `cell`, at `seed`."""
    text = f'{cell},"seed":{json.dumps(seed)}}}'
    return hashlib.sha256(text.encode()).hexdigest()[:20]


@dataclass(frozen=True)
class EpisodeSpec:
    """Everything a worker needs to run one episode (picklable, JSON-able)."""

    key: str
    controller_label: str
    scenario_label: str
    seed: int
    backend: str
    controller: dict[str, Any]  # resolved controller config, `json_safe(…, "text")` form
    scenario: dict[str, Any]  # resolved scenario config, `json_safe(…, "text")` form
    files: dict[str, str] = field(default_factory=dict)  # SHA-256 of each input file, by path

    def to_json(self) -> dict[str, Any]:
        """The spec as a JSON object."""
        return asdict(self)

    def head(self) -> Record:
        """What a record repeats of its spec: key, labels, seed and backend (the configs are
        in the plan, `benchmark.json`)."""
        return {
            "key": self.key,
            "controller_label": self.controller_label,
            "scenario_label": self.scenario_label,
            "seed": self.seed,
            "backend": self.backend,
        }


def compared_part(record: Record) -> Record:
    """The record without the parts that differ between two runs of its spec (`timing`, and
    the per-tick `trace`, which the store keeps apart)."""
    return {k: v for k, v in record.items() if k not in NOT_COMPARED}


def _float32(values: np.ndarray) -> np.ndarray:
    """`values` (of any shape) as float32, every non-finite value NaN (stored as a null)."""
    return np.where(np.isfinite(values), values, np.nan).astype(np.float32)


@functools.lru_cache(maxsize=1024)  # a sweep's episodes share few tick and path counts
def _decimate(count: int, keep: int | None) -> np.ndarray:
    """Indices of at most `keep` evenly spaced samples of `count` (all for None), first and
    last included (read-only)."""
    if keep is None or count <= keep:
        indices = np.arange(count)
    else:
        indices = np.unique(np.linspace(0, count - 1, keep).round().astype(int))
    indices.setflags(write=False)
    return indices


def cross_track_profile(
    progress_m: np.ndarray, cross_track_m: np.ndarray, length_m: float
) -> list[float | None]:
    """Mean cross-track error [m] in each of PROFILE_BINS equal stretches of the path (by
    progress), None where the vehicle never was; rounded to PROFILE_DIGITS digits."""
    fraction = np.clip(progress_m / max(length_m, 1e-12), 0.0, 1.0)
    ok = np.isfinite(fraction) & np.isfinite(cross_track_m)
    bins = np.minimum((fraction[ok] * PROFILE_BINS).astype(int), PROFILE_BINS - 1)
    counts = np.bincount(bins, minlength=PROFILE_BINS)
    sums = np.bincount(bins, weights=cross_track_m[ok], minlength=PROFILE_BINS)
    means = np.divide(sums, counts, out=np.full(PROFILE_BINS, np.nan), where=counts > 0)
    return [float(_PROFILE_FORMAT % v) if math.isfinite(v) else None for v in means.tolist()]


_TRACE_ROWS = {name: k for k, name in enumerate(TRACE_COLUMNS)}
_PATH_ROWS = {name: k for k, name in enumerate(PATH_COLUMNS)}


@dataclass(frozen=True, eq=False)
class Trace(Mapping[str, np.ndarray]):
    """An episode's trace, read by column name (`TRACE_COLUMNS`, then `PATH_COLUMNS`): float32
    rows of its kept ticks and of its path's kept points, two arrays that pickle in a fifth
    of the time of one array per column."""

    ticks: np.ndarray  # a row per name of TRACE_COLUMNS
    path: np.ndarray  # x and y rows

    @classmethod
    def of(cls, columns: Mapping[str, Any]) -> Trace:
        """The trace of a mapping of every column's name to its values (None or NaN: a gap)."""
        if isinstance(columns, Trace):
            return columns
        ticks = np.array([columns[name] for name in TRACE_COLUMNS], dtype=np.float32)
        return cls(ticks, np.array([columns[name] for name in PATH_COLUMNS], dtype=np.float32))

    def __getitem__(self, name: str) -> np.ndarray:
        if name in _TRACE_ROWS:
            return self.ticks[_TRACE_ROWS[name]]
        return self.path[_PATH_ROWS[name]]

    def __iter__(self) -> Iterator[str]:
        return iter((*TRACE_COLUMNS, *PATH_COLUMNS))

    def __len__(self) -> int:
        return len(TRACE_COLUMNS) + len(PATH_COLUMNS)


def _trace(result: EpisodeResult, cols: dict[str, np.ndarray], keep: int | None) -> Trace:
    """The per-tick columns (decimated to `keep` ticks) and the reference path, float32
    arrays: a tenth of the pickling and half the bytes of Python floats."""
    ticks = _decimate(len(cols["time_s"]), keep)
    points = result.path.points
    samples = _decimate(len(points), TRACE_PATH_POINTS)
    # one conversion for every column (a row each), not one per column
    table = _float32(np.stack([cols[name][ticks] for name in TRACE_COLUMNS]))
    return Trace(table, _float32(points[samples].T))


def json_record(record: Record) -> Record:
    """`record` with its trace's arrays as JSON lists (NaN as null)."""
    if record.get("trace") is None:
        return record
    trace = {
        name: [None if math.isnan(v) else v for v in values.tolist()]
        for name, values in record["trace"].items()
    }
    return {**record, "trace": trace}


def _from_json(record: Record) -> Record:
    """`json_record`'s inverse: the trace's lists as float32 arrays again."""
    if record.get("trace") is None:
        return record
    return {**record, "trace": Trace.of(record["trace"])}  # null -> NaN


def outcome(result: EpisodeResult, trace_ticks: int | None) -> Record:
    """A finished episode's part of its record (its spec's `head` goes beside it);
    `trace_ticks` as for `run_here`."""
    cols = result.log.columns()
    metrics = {k: v for k, v in result.metrics.items() if k not in TIMING_FIELDS}
    fields: Record = {
        "status": result.status.value,
        "error": result.error,
        "metrics": json_safe(metrics),
        "events": [[t, name] for t, name in result.log.events],
        "profile": cross_track_profile(
            cols["progress_m"], cols["cross_track_m"], result.path.length_m
        ),
        "timing": json_safe({k: result.metrics.get(k) for k in TIMING_FIELDS}),
    }
    if trace_ticks != 0:
        fields["trace"] = _trace(result, cols, trace_ticks)
    return fields


def _failed(message: str) -> Record:
    return {
        "status": "error",
        "error": message,
        "metrics": None,
        "events": [],
        "profile": None,
        "timing": {},
    }


def run_here(
    spec: EpisodeSpec, trace_ticks: int | None = TRACE_TICKS, limit_s: float | None = None
) -> Record:
    """Run the episode in this process; any failure becomes a record with status 'error'.

    `trace_ticks`: ticks kept in the record's `trace` (evenly spaced; None keeps every tick,
    0 keeps no trace). `limit_s`: wall-clock limit [s] (None: none), past which the record's
    error is 'timed out after N s'.
    """
    start_s = time.perf_counter()
    try:
        with wall_clock_limit(limit_s):
            fields = outcome(_episode(spec), trace_ticks)
    except (ControllerError, EpisodeTimeout) as exc:  # the message says it all
        fields = _failed(str(exc))
    except Exception as exc:  # setup failures are recorded like failures during the episode
        fields = _failed(f"{type(exc).__name__}: {exc}")
    fields["timing"]["wall_s"] = time.perf_counter() - start_s
    fields["timing"]["pid"] = os.getpid()
    return {**spec.head(), **fields}


def _episode(spec: EpisodeSpec) -> EpisodeResult:
    config = load_run({"scenario": spec.scenario, "controller": spec.controller, "seed": spec.seed})
    return run_episode(
        make_backend(config.scenario.type),
        config.scenario,
        make_controller(config.controller),
        config.seed,
    )


class Interpreter:
    """A child interpreter (`python -m localmotion.sweep.isolated`) that runs episodes one at a
    time: started for the first and kept while episodes end without an error, so a simulator
    that allows one simulation per process pays for Python's start once, not every episode.
    An episode that fails, kills the child or outlives its limit by FRESH_GRACE_S ends it;
    the next episode starts a new one."""

    def __init__(self) -> None:
        self._child: subprocess.Popen[bytes] | None = None
        self._stderr: IO[bytes] | None = None  # the child's stderr, kept for its last line
        self._started_in: tuple[Any, ...] = ()  # `_surroundings()` when the child started

    def run(self, spec: EpisodeSpec, trace_ticks: int | None, limit_s: float | None) -> Record:
        """The record of `spec`, run in the child within `limit_s` [s] (None: no limit)."""
        start_s = time.perf_counter()
        child = self._started()
        job = {"spec": spec.to_json(), "trace_ticks": trace_ticks, "limit_s": limit_s}
        with contextlib.suppress(OSError):  # a child already gone: its exit is read below
            assert child.stdin is not None
            child.stdin.write(json.dumps(job).encode() + b"\n")
            child.stdin.flush()
        line = _read_line(child, None if limit_s is None else limit_s + FRESH_GRACE_S)
        if line is None:
            self.close()
            return failed_record(spec, timed_out(limit_s or 0.0), time.perf_counter() - start_s)
        try:
            record = _from_json(json.loads(line))
        except json.JSONDecodeError:
            return failed_record(spec, self._exit_reason(), time.perf_counter() - start_s)
        if record["status"] == "error":
            self.close()  # whatever the failure left behind ends with its interpreter
        elif self._stderr is not None:
            self._stderr.truncate(0)
        return record

    def _started(self) -> subprocess.Popen[bytes]:
        """The running child, started if there is none (or the working directory or the
        environment it inherited has changed since)."""
        here = _surroundings()
        if self._child is None or self._child.poll() is not None or here != self._started_in:
            self.close()
            self._started_in = here
            self._stderr = tempfile.TemporaryFile("a+b")  # noqa: SIM115 (kept with the child)
            self._child = subprocess.Popen(
                [sys.executable, "-m", "localmotion.sweep.isolated", str(os.getpid())],
                stdin=subprocess.PIPE,
                stdout=subprocess.PIPE,
                stderr=self._stderr,
                bufsize=0,
            )
        return self._child

    def _exit_reason(self) -> str:
        """Why the child sent no record: its exit status and its last line on stderr."""
        child, stderr = self._child, self._stderr
        code = child.wait() if child is not None else None
        lines = []
        if stderr is not None:
            stderr.seek(0)
            lines = stderr.read().decode(errors="replace").strip().splitlines()
        self.close()
        return f"worker process exited {code}: {lines[-1] if lines else 'no record on stdout'}"

    def close(self) -> None:
        """End the child (safe to call more than once)."""
        child, self._child = self._child, None
        if child is not None:
            child.kill()
            child.wait()
            for pipe in (child.stdin, child.stdout):
                if pipe is not None:
                    pipe.close()
        if self._stderr is not None:
            self._stderr.close()
            self._stderr = None


def _surroundings() -> tuple[Any, ...]:
    """What a child interpreter inherits from this process: the working directory and the
    environment."""
    return os.getcwd(), tuple(sorted(os.environ.items()))


def _read_line(child: subprocess.Popen[bytes], timeout_s: float | None) -> bytes | None:
    """One line from `child`'s stdout (b"" or a partial line if it ends first), or None if
    `timeout_s` [s] pass before the line is whole."""
    assert child.stdout is not None
    fd = child.stdout.fileno()
    deadline = None if timeout_s is None else time.monotonic() + timeout_s
    line = bytearray()
    while not line.endswith(b"\n"):
        wait_s = None if deadline is None else max(0.0, deadline - time.monotonic())
        if not select.select([fd], [], [], wait_s)[0]:
            return None
        chunk = os.read(fd, 1 << 16)
        if not chunk:
            break
        line += chunk
    return bytes(line)


_threads = threading.local()  # each thread's `Interpreter` (Dask runs episodes in threads)


def run_in_fresh_process(
    spec: EpisodeSpec, trace_ticks: int | None = TRACE_TICKS, limit_s: float | None = None
) -> Record:
    """Run the episode in a new Python interpreter, ended afterwards."""
    interpreter = Interpreter()
    try:
        return interpreter.run(spec, trace_ticks, limit_s)
    finally:
        interpreter.close()


def run_in_own_process(
    spec: EpisodeSpec, trace_ticks: int | None = TRACE_TICKS, limit_s: float | None = None
) -> Record:
    """Run the episode in this thread's child interpreter (an `Interpreter`, kept for the
    thread's next episodes)."""
    if not hasattr(_threads, "interpreter"):
        _threads.interpreter = Interpreter()
    return _threads.interpreter.run(spec, trace_ticks, limit_s)


def close_own_process() -> None:
    """End this thread's child interpreter, if it has one."""
    interpreter = getattr(_threads, "interpreter", None)
    if interpreter is not None:
        interpreter.close()


def failed_record(spec: EpisodeSpec, error: str, wall_s: float) -> Record:
    """The record of an episode that failed with `error` after `wall_s` [s]."""
    fields = _failed(error)
    fields["timing"]["wall_s"] = wall_s
    return {**spec.head(), **fields}


def run_spec(
    spec: EpisodeSpec, trace_ticks: int | None = TRACE_TICKS, limit_s: float | None = None
) -> Record:
    """Run one episode and return its record; the function every executor calls.

    The episodes of a backend that declares `runs_in_own_process` (libsumo keeps one
    simulation per process) run in a child interpreter, one at a time, whichever executor
    runs them (`run_in_own_process`); so does an episode with a `limit_s` off the main
    thread (Dask's worker threads), which no timer could interrupt there: the child's main
    thread takes the limit, and a child deaf to it is killed FRESH_GRACE_S later.
    """
    registered = backends()
    own = spec.backend in registered and registered.get(spec.backend).runs_in_own_process
    off_main = threading.current_thread() is not threading.main_thread()
    if own or (limit_s is not None and off_main):
        return run_in_own_process(spec, trace_ticks, limit_s)
    return run_here(spec, trace_ticks, limit_s)


def may_batch(spec: EpisodeSpec) -> bool:
    """Whether the compiled engine may take the episode: its backend is `batchable` and its
    controller declares a `compiled_law` (`localmotion.run.batch.engine_of` decides the rest,
    from the episode alone)."""
    if spec.backend not in backends() or not backends().get(spec.backend).batchable:
        return False
    kind = str(spec.controller.get("type"))
    return kind in controllers() and controllers().get(kind).compiled_law is not None


def run_batch(
    specs: Sequence[EpisodeSpec],
    trace_ticks: int | None,
    on_compile: Callable[[], None] | None = None,
) -> Iterator[Record]:
    """The records of `specs`, each on the engine `localmotion.run.batch` chooses for it, in
    this process, as their episodes end; each record's `timing.engine` says which engine ran it.
    `on_compile()` is called if numba compiles the engine (not if it loads it from its cache)."""
    tasks = []
    cells: dict[str, RunConfig] = {}  # validated once a cell: its seeds share the configs
    for spec in specs:
        cell = cell_text(spec.controller, spec.scenario)
        if cell not in cells:
            cells[cell] = load_run(
                {"scenario": spec.scenario, "controller": spec.controller, "seed": spec.seed}
            )
        config = cells[cell]
        tasks.append(EpisodeTask(config.scenario, config.controller, spec.seed))
    start_s = time.perf_counter()
    done: set[int] = set()
    try:
        with compiles_noticed(on_compile):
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


def chunk_records(
    specs: Sequence[EpisodeSpec],
    trace_ticks: int | None = TRACE_TICKS,
    batched: bool = False,
    limit_s: float | None = None,
    on_compile: Callable[[], None] | None = None,
) -> Iterator[Record]:
    """The records of several episodes as they end: one after another with `run_spec` (each
    within `limit_s`), or together on the batched engine (`batched`, for specs that
    `may_batch`: built-in laws that cannot hang; `on_compile` as for `run_batch`)."""
    if batched:
        yield from run_batch(specs, trace_ticks, on_compile)
    else:
        for spec in specs:
            yield run_spec(spec, trace_ticks, limit_s)


def run_chunk(
    specs: Sequence[EpisodeSpec],
    trace_ticks: int | None = TRACE_TICKS,
    batched: bool = False,
    limit_s: float | None = None,
) -> list[Record]:
    """`chunk_records` as a list (one task for a remote executor)."""
    return list(chunk_records(specs, trace_ticks, batched, limit_s))
