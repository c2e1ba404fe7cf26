"""`CompiledTick` against the controller it wraps: replayed along real episodes (every built-in
law on every built-in shape, three vehicles, the battery's edge situations, random paths and
starts), every tick's command and diagnostics (the law's notes too) equal to 1e-9; an episode
driven by it equal to the controller's own, on a path with cusps too; and the cases it leaves
to the controller."""

from __future__ import annotations

import math

import numpy as np
import pytest
from bench_tracking import logged_states
from episode_cases import BUILT_IN, VEHICLES, builtin_task, close, random_episode
from hypothesis import given, settings

from localmotion.backends.kinematic import KinematicScenario
from localmotion.backends.kinematic.builtin import BUILTIN_SCENARIO_NAMES, REVERSING_SHAPES
from localmotion.config.loading import load_run
from localmotion.control import Command, Controller
from localmotion.geometry import Path
from localmotion.plugins import controllers, make_backend, make_controller
from localmotion.run import run_episode
from localmotion.run.tasks import EpisodeTask
from localmotion.run.tick import CompiledTick
from localmotion.testing import EDGE_VEHICLES, edge_cases

FIELDS = ("closest_x_m", "closest_y_m", "closest_s_m", "lookahead_x_m", "lookahead_y_m")
FIELDS += ("lookahead_m", "cross_track_m")


def _assert_same_command(where: str, ours: Command, theirs: Command) -> None:
    assert ours.goal_reached == theirs.goal_reached, where
    for name in ("speed_mps", "curvature_1pm"):
        assert close(getattr(ours, name), getattr(theirs, name)), (where, name, ours, theirs)
    for name in FIELDS:
        mine, yours = getattr(ours.diagnostics, name), getattr(theirs.diagnostics, name)
        assert close(mine, yours), (where, name, mine, yours)
    notes, own_notes = ours.diagnostics.extra, theirs.diagnostics.extra
    assert list(notes) == list(own_notes), (where, notes, own_notes)
    for name, value in own_notes.items():
        assert close(notes[name], value), (where, name, notes[name], value)


def _replay(where: str, scenario: KinematicScenario, config: object, seed: int = 0) -> None:
    """The controller's own episode, replayed tick by tick through it and its CompiledTick."""
    episode = run_episode(make_backend("kinematic"), scenario, make_controller(config), seed)
    own, compiled = make_controller(config), CompiledTick(make_controller(config))
    vehicle = scenario.vehicle.spec()
    own.reset(episode.path, vehicle)
    compiled.reset(episode.path, vehicle)
    assert compiled.compiled, where
    for k, state in enumerate(logged_states(episode.log)):
        _assert_same_command(f"{where}, tick {k}", compiled.compute(state), own.compute(state))


@pytest.mark.parametrize("controller", BUILT_IN)
def test_every_tick_equals_the_controllers_on_every_shape_and_vehicle(controller: str) -> None:
    for shape in BUILTIN_SCENARIO_NAMES:
        for vehicle in VEHICLES:
            if vehicle == "unicycle" and shape in REVERSING_SHAPES:
                continue  # its scenario is a bicycle's
            task = builtin_task(shape, vehicle, controller, 1)
            _replay(f"{controller} on {shape} ({vehicle})", task.scenario, task.controller, 1)


@pytest.mark.parametrize("controller", BUILT_IN)
def test_every_tick_equals_the_controllers_at_the_edges(controller: str) -> None:
    config = controllers().get(controller).config()
    for vehicle in EDGE_VEHICLES:
        for case, scenario in edge_cases(1.0, vehicle).items():
            _replay(f"{controller}: {case} ({vehicle.type})", scenario, config)


@settings(max_examples=12)
@given(random_episode())
def test_every_tick_equals_the_controllers_on_random_paths_and_poses(
    episode: tuple[dict, str],
) -> None:
    scenario, vehicle = episode
    for name in BUILT_IN:
        config = load_run({"scenario": scenario, "controller": {"type": name}})
        where = f"{name} on {scenario['path']} from {scenario['initial_pose']} ({vehicle})"
        _replay(where, config.scenario, config.controller)


def _episode(task: EpisodeTask, controller: Controller) -> dict[str, object]:
    result = run_episode(make_backend("kinematic"), task.scenario, controller, task.seed)
    columns = result.log.columns()
    columns.pop("compute_us")
    return {"status": result.status, **columns}


@pytest.mark.parametrize("shape", ["hairpin", "three_point_turn"])
@pytest.mark.parametrize("controller", BUILT_IN)
def test_an_episode_it_drives_is_the_controllers_own(controller: str, shape: str) -> None:
    task = builtin_task(shape, "saturated", controller, 3)
    wrapped = CompiledTick(make_controller(task.controller))
    first, again = _episode(task, wrapped), _episode(task, wrapped)  # `reset` forgets
    own = _episode(task, make_controller(task.controller))
    assert first.pop("status") == again.pop("status") == own.pop("status")
    for name, values in own.items():
        assert np.array_equal(first[name], again[name], equal_nan=True), name
        np.testing.assert_allclose(first[name], values, rtol=1e-9, atol=1e-9, err_msg=name)


@pytest.mark.parametrize("controller", BUILT_IN)
def test_the_progress_is_searched_once_a_tick(
    controller: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    # The episode loop finds the progress and hands it on: neither the controller nor its
    # compiled law searches the path again (on a unicycle Stanley has no front axle to track).
    searched: list[int] = []
    search = Path.project_near

    def counted(self: Path, x_m: float, y_m: float, hint: int, window_m: float = math.inf):
        searched.append(hint)
        return search(self, x_m, y_m, hint, window_m)

    monkeypatch.setattr(Path, "project_near", counted)
    task = builtin_task("figure_eight", "unicycle", controller, 2)
    for wrap in (CompiledTick, lambda controller: controller):
        searched.clear()
        result = run_episode(
            make_backend("kinematic"), task.scenario, wrap(make_controller(task.controller))
        )
        ticks = len(result.log.rows)
        assert ticks > 500
        # the first tick acquires the closed path: two queries at most (its start line too)
        assert ticks - 1 <= len(searched) <= ticks + 1, (wrap, len(searched), ticks)


def test_a_subclass_whose_compute_takes_no_progress_searches_itself() -> None:
    # `reads_progress` is inherited, but an override without the parameter is not handed it.
    task = builtin_task("s_curve", "bicycle", "pure_pursuit", 0)
    base = controllers().get("pure_pursuit").cls

    class Plain(base):  # type: ignore[misc, valid-type]
        def compute(self, state: object) -> Command:
            return super().compute(state)

    own = _episode(task, make_controller(task.controller))
    plain = _episode(task, Plain(task.controller))
    assert plain.pop("status") == own.pop("status")
    for name, values in own.items():
        assert np.array_equal(plain[name], values, equal_nan=True), name


def test_what_it_leaves_to_the_controller() -> None:
    task = builtin_task("s_curve", "bicycle", "pure_pursuit", 0)
    vehicle, path = task.scenario.vehicle.spec(), task.scenario.path.build()
    pursuit = controllers().get("pure_pursuit")

    class Shorter(pursuit.cls):  # type: ignore[misc, name-defined]
        def scheduled_lookahead(self, speed_mps: float) -> float:
            return 0.5

    heading = make_controller(controllers().get("heading_pursuit").config())
    cusps = edge_cases(1.0, task.scenario.vehicle)["cusps"]
    forwards = task.controller.model_copy(update={"reverse_at_cusps": False})
    cases = {
        "a subclass": (Shorter(pursuit.config()), path),
        "a third party's controller": (heading, path),
        "cusps it does not reverse at": (make_controller(forwards), cusps.path.build()),
    }
    state = make_backend("kinematic").reset(task.scenario, 0).state
    for case, (controller, on) in cases.items():
        wrapped = CompiledTick(controller)
        wrapped.reset(on, vehicle)
        assert not wrapped.compiled, case
        own = type(controller)(controller.config)
        own.reset(on, vehicle)
        assert wrapped.compute(state) == own.compute(state), case
    assert Shorter(pursuit.config()).scheduled_lookahead(3.0) == 0.5  # it would differ
