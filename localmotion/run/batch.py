"""The batched kinematic engine: many episodes stepped in lockstep as numpy arrays.

`run_episodes` takes (scenario, controller, seed) tasks and returns one `EpisodeResult` per
task, equal to `run_episode`'s: the same vehicle models and limits, the same controller law
(the controller class's `batched_law`, see `localmotion.control.batch`), the same episode end
(`EpisodeEnd`'s rules), the same per-tick log and metrics. It batches the episodes it can —
the kinematic backend without scripted traffic, a controller class with a `batched_law`, a
path without cusps — and runs every other one with the scalar loop, saying which engine ran
each. Large groups of the laws the compiled loop restates (`localmotion.run.compiled`) run
there, one episode at a time, instead of in lockstep.
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterator, Sequence
from typing import Any, TypeGuard

import numpy as np

from localmotion.backends.kinematic import KinematicScenario
from localmotion.backends.kinematic.backend import initial_pose
from localmotion.control import ControllerConfig, VehicleState
from localmotion.control.batch import (
    CommandBatch,
    FollowerBatch,
    StateBatch,
    VehicleBatch,
    py_max,
)
from localmotion.geometry import Path
from localmotion.geometry.batch import PathTable, Projections
from localmotion.geometry.batch import wrap_angle as wrap
from localmotion.interfaces import Status
from localmotion.plugins import controllers, make_backend, make_controller
from localmotion.run.episode import CLOSING_MPS, STOPPED_MPS, EpisodeResult, run_episode
from localmotion.run.log import TABLE_ROWS, TableLog
from localmotion.run.metrics import episode_metrics
from localmotion.run.tasks import EpisodeTask, Prepared

BATCHED = "batched"  # engine names, as `run_episodes` reports them
SCALAR = "scalar"
CHUNK = 4096  # episodes stepped together at most
# Episodes of one compiled law from which the compiled loop runs them instead of the arrays.
# Loading it (numba and its cached code) costs a process 0.65 s, which the arrays' lockstep
# spends on 4 episodes (its cost is per tick, ~0.3 ms, however few episodes step). But the
# first run on a machine compiles it, ~25 s of CPU in each worker: from 64, the built-in
# suite (a dozen episodes a law) never waits for that, and a real sweep pays it once.
COMPILED_FROM = 64
FLUSH_TICKS = 128  # ended episodes' results are handed out every this many ticks


def batched_law(config: ControllerConfig) -> type[FollowerBatch] | None:
    """The batched statement of the configured controller's law, if its class declares one."""
    return controllers().get(config.type).batched_law


def is_compiled(law: type[FollowerBatch] | None) -> TypeGuard[type[FollowerBatch]]:
    """Whether the compiled loop (`localmotion.run.kernel`) states `law`."""
    return law is not None and bool(vars(law).get("compiled", False))


def no_cusps(path: Path) -> bool:
    """Whether `path` is one section: it declares no cusp (the episode's tracker splits it at
    every one, whichever controller drives it)."""
    return not path.cusp_vertices


def _prepare(index: int, task: EpisodeTask, cache: dict[Any, Any]) -> Prepared | None:
    """The episode's path and start, or None if the engine cannot run it."""
    scenario, config = task.scenario, task.controller
    if not isinstance(scenario, KinematicScenario) or not scenario.traffic.empty:
        return None
    if batched_law(config) is None:
        return None
    episode_shape = scenario.path.for_episode(task.seed)  # as KinematicBackend.reset builds it
    shape = episode_shape.model_dump_json()
    if shape not in cache:
        cache[shape] = episode_shape.build()
    path = cache[shape]
    if not no_cusps(path):
        return None
    # The start KinematicBackend.reset makes (it reports no surroundings).
    pose = initial_pose(scenario, path, task.seed)
    state = VehicleState(pose, scenario.initial_speed_mps, 0.0)
    return Prepared(index, task, path, scenario.vehicle.spec(), state)


def iter_episodes(tasks: Sequence[EpisodeTask]) -> Iterator[tuple[int, EpisodeResult, str]]:
    """(task index, result, engine) for every task, in the order the episodes end: on the
    compiled loop for `COMPILED_FROM` or more episodes of a law it restates, else in lockstep
    on the arrays where the engine applies, else with `run_episode`."""
    cache: dict[Any, Any] = {}  # shape -> Path
    groups: dict[Any, list[Prepared]] = {}  # by batched law
    for index, task in enumerate(tasks):
        prepared = _prepare(index, task, cache)
        if prepared is None:
            yield index, run_task(task), SCALAR
        else:
            groups.setdefault(batched_law(task.controller), []).append(prepared)
    for law, members in groups.items():
        if is_compiled(law) and len(members) >= COMPILED_FROM:
            # Imported here: numba takes 0.6 s to import, and SUMO's episodes, each in a
            # fresh interpreter, never need it.
            from localmotion.run.compiled import run_compiled

            for index, result in run_compiled(law, members):
                if result is None:  # a non-finite command: as the scalar loop runs it
                    yield index, run_task(tasks[index]), SCALAR
                else:
                    yield index, result, BATCHED
            continue
        for start in range(0, len(members), CHUNK):
            chunk = members[start : start + CHUNK]
            for k, result in _Lockstep(law, chunk).run():
                item = chunk[k]
                if result is None:  # left the batch (a non-finite command): run it alone
                    yield item.index, run_task(item.task), SCALAR
                else:
                    yield item.index, result, BATCHED


def run_episodes(tasks: Sequence[EpisodeTask]) -> list[tuple[EpisodeResult, str]]:
    """(result, engine) of every task, in task order (see `iter_episodes`)."""
    results: dict[int, tuple[EpisodeResult, str]] = {}
    for index, result, engine in iter_episodes(tasks):
        results[index] = (result, engine)
    return [results[index] for index in range(len(tasks))]


def run_task(task: EpisodeTask) -> EpisodeResult:
    """One task on the scalar loop (`run_episode` with its backend and controller)."""
    return run_episode(
        make_backend(task.scenario.type),
        task.scenario,
        make_controller(task.controller),
        task.seed,
    )


class _Ending:
    """`EpisodeEnd` for episodes on paths without cusps (their last section is the path)."""

    def __init__(self, table: PathTable, path: np.ndarray, tolerance_m: np.ndarray) -> None:
        self.table = table
        self.path = path
        self.tolerance = tolerance_m
        heading = [p.heading_at(p.length_m) for p in table.paths]
        self.ux = np.array([math.cos(h) for h in heading])
        self.uy = np.array([math.sin(h) for h in heading])
        self.last_along = np.full(path.size, math.nan)  # NaN: no previous tick
        self.last_across = np.full(path.size, math.nan)
        self.receding = np.zeros(path.size, dtype=bool)  # at the previous tick

    def status(
        self,
        rows: np.ndarray,
        state: StateBatch,
        command: CommandBatch,
        local: Projections,
    ) -> np.ndarray:
        """Status codes (index into `Status`, -1 while going on) of episodes `rows`."""
        p, tol = self.path[rows], self.tolerance[rows]
        dx, dy = state.x_m - self.table.end_x[p], state.y_m - self.table.end_y[p]
        distance = np.hypot(dx, dy)
        with np.errstate(invalid="ignore", divide="ignore"):
            toward = -(np.cos(state.yaw_rad) * dx + np.sin(state.yaw_rad) * dy) / distance
        closing_rate = np.where(distance == 0.0, 0.0, toward)
        ux, uy = self.ux[p], self.uy[p]
        along, across = dx * ux + dy * uy, dy * ux - dx * uy
        last_along, last_across = self.last_along[rows], self.last_across[rows]
        self.last_along[rows], self.last_across[rows] = along, across
        near = local.s_m >= self.table.length[p] - tol
        inside = near & (np.abs(along) <= tol) & (np.abs(across) <= tol)
        crossed = ~np.isnan(last_along) & ((last_along < 0.0) != (along < 0.0))
        with np.errstate(invalid="ignore", divide="ignore"):
            w = -last_along / (along - last_along)
            crossed &= np.abs(last_across + w * (across - last_across)) <= tol
        closing = py_max(closing_rate * state.speed_mps, closing_rate * command.speed_mps)
        receding = (along >= 0.0) & ~inside & (closing <= CLOSING_MPS)
        # Two ticks in a row; the previous tick's is kept while the vehicle is not near the end.
        missed = receding & self.receding[rows]
        self.receding[rows] = np.where(near, receding, self.receding[rows])
        stopped = inside & (np.abs(state.speed_mps) <= STOPPED_MPS)
        goal, miss, going = _CODES[Status.GOAL], _CODES[Status.MISSED_GOAL], -1
        declared = np.where(inside, goal, miss)
        by_position = np.where(stopped | crossed, goal, np.where(missed, miss, going))
        return np.where(command.goal_reached, declared, np.where(near, by_position, going))


_STATUSES = list(Status)
_CODES = {status: code for code, status in enumerate(_STATUSES)}


class _Lockstep:
    """One batch of episodes with the same controller class, stepped tick by tick."""

    def __init__(self, law: type[FollowerBatch], members: list[Prepared]) -> None:
        self.members = members
        paths = list({id(m.path): m.path for m in members}.values())
        position = {id(p): k for k, p in enumerate(paths)}
        self.table = PathTable(paths)
        self.path = np.array([position[id(m.path)] for m in members], dtype=np.int64)
        scenarios: list[KinematicScenario] = [m.task.scenario for m in members]  # type: ignore[misc]
        self.dt = np.array([s.dt_s for s in scenarios])
        self.time_limit = np.array([s.time_limit_s for s in scenarios])
        self.vehicle = VehicleBatch([s.vehicle for s in scenarios], self.dt)
        vehicles = [m.vehicle for m in members]
        self.law = law([m.task.controller for m in members], self.table, self.path, vehicles)
        tolerance = np.array([s.goal_tolerance_m for s in scenarios])
        self.ending = _Ending(self.table, self.path, tolerance)
        start = np.array(
            [
                (
                    s.pose.x_m,
                    s.pose.y_m,
                    s.pose.yaw_rad,
                    s.speed_mps,
                    s.time_s,
                    s.steer_rad,
                    s.yaw_rate_radps,
                )
                for s in (m.state for m in members)
            ],
            dtype=float,
        )
        self.state = StateBatch(*start.T.copy())
        self.blocks: list[tuple[np.ndarray, np.ndarray]] = []  # (episode ids, log rows)
        self.parts: dict[int, list[np.ndarray]] = {}  # filed log rows of each episode
        self.ended: list[int] = []  # episodes that ended since the last flush

    def run(self) -> Iterator[tuple[int, EpisodeResult | None]]:
        """Step until every episode has ended, yielding (member index, result) as they end,
        a few ticks late (None: an episode whose controller returned a non-finite command,
        left for the scalar loop)."""
        count = len(self.members)
        status = np.full(count, -1)
        dropped = np.zeros(count, dtype=bool)
        active = np.arange(count)
        tick = 0
        while active.size:
            state = self.state.take(active)
            start_ns = time.perf_counter_ns()
            command, projection = self.law.compute(active, state)
            compute_us = (time.perf_counter_ns() - start_ns) * 1e-3 / active.size
            self._record(active, state, command, projection, compute_us)
            code = self.ending.status(active, state, command, projection)
            finite = np.isfinite(command.speed_mps) & np.isfinite(command.curvature_1pm)
            timeout = state.time_s >= self.time_limit[active] - 1e-9
            code = np.where((code < 0) & finite & timeout, _CODES[Status.TIME_LIMIT], code)
            dropped[active[(code < 0) & ~finite]] = True
            status[active] = code
            going = (code < 0) & finite
            ended = active[~going]
            active, moving = active[going], np.flatnonzero(going)
            if active.size:
                stepped = self.vehicle.step(active, state.take(moving), _take(command, moving))
                self.state.put(active, stepped)
            self.ended.extend(ended.tolist())
            tick += 1
            if tick % FLUSH_TICKS == 0 or not active.size:
                yield from self._flush(status, dropped)

    def _record(
        self,
        rows: np.ndarray,
        state: StateBatch,
        command: CommandBatch,
        projection: Projections,
        compute_us: float,
    ) -> None:
        """The tick's log rows, as `run.episode._record` writes them."""
        heading = self.table.heading[self.table.first[self.path[rows]] + projection.segment]
        columns = (
            state.time_s,
            state.x_m,
            state.y_m,
            state.yaw_rad,
            state.speed_mps,
            state.steer_rad,
            state.yaw_rate_radps,
            command.speed_mps,
            command.curvature_1pm,
            projection.s_m,
            np.copysign(projection.distance_m, projection.lateral_m),
            wrap(state.yaw_rad - heading),
            projection.x_m,
            projection.y_m,
            command.lookahead_x_m,
            command.lookahead_y_m,
            command.lookahead_m,
        )
        block = np.empty((TABLE_ROWS, rows.size))
        for k, values in enumerate(columns):
            block[k] = values
        block[len(columns)] = compute_us
        self.blocks.append((rows, block))

    def _flush(
        self, status: np.ndarray, dropped: np.ndarray
    ) -> Iterator[tuple[int, EpisodeResult | None]]:
        """File the logged ticks under their episodes; the results of those that ended."""
        ids = np.concatenate([rows for rows, _ in self.blocks])
        table = np.concatenate([block for _, block in self.blocks], axis=1)
        self.blocks.clear()
        order = np.argsort(ids, kind="stable")
        present, starts = np.unique(ids[order], return_index=True)
        for k, part in zip(
            present.tolist(), np.split(table[:, order], starts[1:], axis=1), strict=True
        ):
            self.parts.setdefault(k, []).append(part)
        for k in self.ended:
            parts = self.parts.pop(k)
            if dropped[k]:
                yield k, None
                continue
            member = self.members[k]
            log = TableLog(vehicle_kind=member.vehicle.kind, table=np.concatenate(parts, axis=1))
            final = _STATUSES[int(status[k])]
            yield (
                k,
                EpisodeResult(final, episode_metrics(log, member.path, final), log, member.path),
            )
        self.ended.clear()


def _take(command: CommandBatch, where: np.ndarray) -> CommandBatch:
    return CommandBatch(*(getattr(command, f)[where] for f in command.__dataclass_fields__))
