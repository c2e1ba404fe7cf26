"""Which engine runs an episode, and the episodes of a batch run on it.

The rule, the one place it is decided (`engine_of`): an episode runs on the compiled loop
(`localmotion.run.compiled`) when its backend is the kinematic one, its scripted traffic (if
any) bounds a controller that does not read the surroundings, its vehicle is `batchable`
(ideal actuators and sensing, a model the loop states: the kinematic ones and CommonRoad's
two single-track ones), its controller declares a `compiled_law` and, on a path with cusps,
reverses at them; every other episode runs on the scalar loop (`run_episode`). The rule
reads only the episode itself, so the same episode runs on the same engine, and gives the
same bits, however a sweep is split over executors and workers. `iter_episodes` runs tasks
by that rule and says which engine ran each; both engines give the same `EpisodeResult`
(every metric within 1e-12).
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from typing import Any

from localmotion.backends.kinematic import KinematicScenario
from localmotion.backends.kinematic.backend import initial_pose
from localmotion.control import CompiledLaw, ControllerConfig, VehicleState
from localmotion.geometry import Path
from localmotion.interfaces.traffic import reads_surroundings
from localmotion.plugins import controllers, make_backend, make_controller
from localmotion.run.episode import EpisodeResult, run_episode
from localmotion.run.tasks import EpisodeTask, Prepared

BATCHED = "batched"  # engine names, as `iter_episodes` reports them: the compiled loop
SCALAR = "scalar"  # the scalar episode loop


def compiled_law(config: ControllerConfig) -> CompiledLaw | None:
    """The compiled law the configured controller's class declares, if any."""
    registered = controllers()
    return registered.get(config.type).compiled_law if config.type in registered else None


def tracks_sections(config: ControllerConfig, path: Path) -> bool:
    """Whether the configured controller drives `path` section by section, as the episode's
    tracker splits it (at every declared cusp): it reverses at cusps, or there are none."""
    return getattr(config, "reverse_at_cusps", True) or not path.cusp_vertices


def runs_traffic(task: EpisodeTask) -> bool:
    """Whether the compiled loop runs the scripted traffic of the task's kinematic scenario:
    none, or every kind of it with a controller that neither reads the surroundings nor
    answers traffic itself (the traffic guard bounds its speed)."""
    if task.scenario.traffic.empty:  # type: ignore[attr-defined]
        return True
    registered = controllers()
    kind = task.controller.type
    return kind in registered and not reads_surroundings(registered.get(kind).cls)


def engine_of(
    index: int, task: EpisodeTask, cache: dict[Any, Any]
) -> tuple[Prepared, CompiledLaw] | None:
    """The episode set up for the compiled loop with its controller's law, or None where
    the scalar loop runs it (`cache` keeps the paths built across the tasks of a batch)."""
    scenario, config = task.scenario, task.controller
    if not isinstance(scenario, KinematicScenario) or not runs_traffic(task):
        return None
    if not scenario.vehicle.batchable:  # actuators, sensing or the drift model: scalar loop
        return None
    law = compiled_law(config)
    if law is None:
        return None
    episode_shape = scenario.path.for_episode(task.seed)  # as KinematicBackend.reset builds it
    shape = episode_shape.model_dump_json()
    if shape not in cache:
        cache[shape] = episode_shape.build()
    path = cache[shape]
    if not tracks_sections(config, path):
        return None
    # The start KinematicBackend.reset makes (it reports no surroundings).
    pose = initial_pose(scenario, path, task.seed)
    state = VehicleState(pose, scenario.initial_speed_mps, 0.0)
    return Prepared(index, task, path, scenario.vehicle.spec(), state), law


def iter_episodes(tasks: Sequence[EpisodeTask]) -> Iterator[tuple[int, EpisodeResult, str]]:
    """(task index, result, engine) for every task, in task order, each on the engine
    `engine_of` chooses (an episode the compiled loop cannot finish, a non-finite command,
    runs on the scalar loop, as it would on its own)."""
    cache: dict[Any, Any] = {}  # shape -> Path
    for index, task in enumerate(tasks):
        chosen = engine_of(index, task, cache)
        result = None
        if chosen is not None:
            # Imported here: numba takes 0.6 s to import, and SUMO's episodes, each in a
            # fresh interpreter, never need it.
            from localmotion.run.compiled import run_compiled

            result = run_compiled(*chosen)
        if result is None:
            yield index, run_task(task), SCALAR
        else:
            yield index, result, BATCHED


def run_episodes(tasks: Sequence[EpisodeTask]) -> list[tuple[EpisodeResult, str]]:
    """(result, engine) of every task, in task order (see `iter_episodes`)."""
    return [(result, engine) for _, result, engine in iter_episodes(tasks)]


def run_task(task: EpisodeTask) -> EpisodeResult:
    """One task on the scalar loop (`run_episode` with its backend and controller)."""
    return run_episode(
        make_backend(task.scenario.type),
        task.scenario,
        make_controller(task.controller),
        task.seed,
    )
