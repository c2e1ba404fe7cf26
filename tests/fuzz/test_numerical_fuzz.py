"""Seeded fuzzing of `Path`, every registered controller and the vehicle models (issue 16).

Inputs mix ordinary values with the edges: steps from 1e-14 m to 1e3 m, points up to and past
the 1e9 m geometry bound, NaN and infinities, paths that turn back, commands up to 1e12.
Allowed outcomes are a result or a documented validation error (`PathError`, `PoseError`);
results must be finite and within every limit exactly, not merely within rounding.

The `ci` hypothesis profile fixes the seed; `fresh` and `nightly` draw a new one, which every
failure message shows (`FUZZ_SEED=<seed>` reruns that seed), and `nightly` runs ten times as
many cases (case counts scale with the profile's `max_examples`).
"""

from __future__ import annotations

import math
import os
import random

import numpy as np
import pytest
from hypothesis import settings
from pydantic import BaseModel, ValidationError

from localmotion.control import BicycleConfig, Command, UnicycleConfig, VehicleState
from localmotion.control.vehicle import AT_REST_MPS
from localmotion.geometry import (
    Path,
    PathError,
    Pose2D,
    PoseError,
    ProgressTracker,
    near_reversals,
    split_at_cusps,
)
from localmotion.geometry.path import MAX_EXTENT_M
from localmotion.geometry.polyline import segment_lengths
from localmotion.plugins import controllers

CI_SEED = 16
_SCALE = settings.default.max_examples / 100  # 1 under the ci profile
PATH_CASES = round(3000 * _SCALE)
VEHICLE_CASES = round(5000 * _SCALE)
CONTROLLER_CASES = round(2000 * _SCALE)  # each: reset on a random path, a few closed-loop ticks
GOAL_CASES = round(10_000 * _SCALE)  # each: a random path and controller, ticks at its end
TICKS = 4


def _seed() -> int:
    if "FUZZ_SEED" in os.environ:
        return int(os.environ["FUZZ_SEED"])
    return CI_SEED if settings.default.derandomize else random.SystemRandom().randrange(2**32)


@pytest.fixture
def rng() -> random.Random:
    seed = _seed()
    print(f"fuzz seed: FUZZ_SEED={seed}")  # pytest shows it with a failure
    return random.Random(seed)


def _magnitude(rng: random.Random, low_exp: float, high_exp: float) -> float:
    return 10.0 ** rng.uniform(low_exp, high_exp)


def _coordinate(rng: random.Random) -> float:
    """Mostly ordinary; sometimes tiny, huge, at or past the bound, or not finite."""
    kind = rng.random()
    if kind < 0.90:
        return rng.uniform(-50.0, 50.0)
    if kind < 0.95:
        return rng.choice([-1.0, 1.0]) * _magnitude(rng, 6, 12)
    return rng.choice([MAX_EXTENT_M, -MAX_EXTENT_M, 1e308, math.nan, math.inf, -math.inf, 0.0])


def _waypoints(rng: random.Random) -> list[list[float]]:
    """A random walk with steps of every scale, turning back at times, edged with odd values."""
    n = rng.randint(1, 12)
    x, y = _coordinate(rng), _coordinate(rng)
    heading = rng.uniform(-math.pi, math.pi)
    points = [[x, y]]
    for _ in range(n - 1):
        step = _magnitude(rng, -14, 3) if rng.random() < 0.3 else rng.uniform(0.05, 5.0)
        heading += rng.choice([0.0, rng.gauss(0.0, 0.5), math.pi + rng.gauss(0.0, 0.05)])
        x, y = x + step * math.cos(heading), y + step * math.sin(heading)
        points.append([x, y] if rng.random() > 0.02 else [_coordinate(rng), _coordinate(rng)])
    if rng.random() < 0.1:
        points.append(list(points[0]))  # comes back to its start
    return points


def _valid_path(rng: random.Random) -> Path:
    while True:
        try:
            return Path(_waypoints(rng))
        except PathError:
            continue


def _check_projection(path: Path, x: float, y: float, projection) -> None:
    values = [projection.x_m, projection.y_m, projection.s_m, projection.distance_m]
    values += [projection.lateral_m, projection.beyond_m]
    assert all(map(math.isfinite, values)), (x, y, projection)
    assert 0.0 <= projection.s_m <= path.length_m, projection
    assert 0 <= projection.segment < path.num_segments
    assert projection.distance_m >= 0.0


def _check_path(path: Path, rng: random.Random) -> None:
    assert math.isfinite(path.length_m) and 0.0 < path.length_m <= MAX_EXTENT_M
    assert np.all(np.diff(path.s_m) > 0.0)
    assert segment_lengths(path.points).min() > 1e-12  # closer points are one point
    ox, oy = path.points[0]
    tracker = ProgressTracker(path)
    for _ in range(3):
        x = float(ox) + rng.choice([1.0, 1e3, 1e6]) * rng.uniform(-1.0, 1.0)
        y = float(oy) + rng.choice([1.0, 1e3, 1e6]) * rng.uniform(-1.0, 1.0)
        _check_projection(path, x, y, path.project(x, y, rng.choice([0.0, 0.5])))
        _check_projection(path, x, y, tracker.update(x, y))
        s = rng.choice([rng.uniform(-1.0, 1.1) * path.length_m, math.inf, -math.inf])
        px, py = path.point_at(s)
        assert math.isfinite(px) and math.isfinite(py)
        assert math.isfinite(path.heading_at(s)) and math.isfinite(path.curvature_at(s))
    with pytest.raises(PoseError):
        path.project(rng.choice([math.nan, math.inf]), 0.0)
    resampled = path.resampled(rng.randint(2, 40))
    rounding = len(resampled) * 4.0 * float(np.spacing(np.abs(path.points).max()))
    assert resampled.length_m <= path.length_m * (1.0 + 1e-12) + rounding  # chords are shorter
    reversals = near_reversals(path.points, min_section_m=rng.choice([0.0, 0.1, 1.0]))
    sections = split_at_cusps(Path(path.points, cusps_m=reversals))
    end = 0
    for section in sections:
        start, end = end, end + len(section.path) - 1
        assert section.s_start_m == path.s_m[start]
        assert section.path.length_m == path.s_m[end] - path.s_m[start]
    assert end == len(path) - 1


def test_paths_are_valid_or_rejected_and_answer_finitely(rng: random.Random) -> None:
    rejected = 0
    for _ in range(PATH_CASES):
        try:
            path = Path(_waypoints(rng))
        except PathError as error:
            message = str(error)
            assert message.startswith("waypoints") and "\n" not in message
            rejected += 1
            continue
        _check_path(path, rng)
    assert 0.05 * PATH_CASES < rejected < 0.5 * PATH_CASES  # both branches are exercised


def _limit(rng: random.Random, low_exp: float, high_exp: float, inf_share: float) -> float:
    return math.inf if rng.random() < inf_share else _magnitude(rng, low_exp, high_exp)


def _vehicle(rng: random.Random) -> UnicycleConfig | BicycleConfig:
    common = {
        "max_speed_mps": _magnitude(rng, -2, 2.5),
        "max_reverse_speed_mps": rng.choice([0.0, _magnitude(rng, -2, 1.5)]),
        "max_accel_mps2": _magnitude(rng, -2, 2),
        "max_decel_mps2": _magnitude(rng, -2, 2),
        "max_curvature_1pm": _limit(rng, -2, 3, 0.5),
    }
    if rng.random() < 0.5:
        return UnicycleConfig(**common, max_yaw_rate_radps=_limit(rng, -2, 2, 0.5))
    return BicycleConfig(
        **common,
        wheelbase_m=_magnitude(rng, -2, 1),
        max_steer_rad=rng.uniform(1e-3, math.pi / 2 - 1e-3),
        max_steer_rate_radps=_limit(rng, -2, 2, 0.5),
    )


def _state(rng: random.Random, vehicle: UnicycleConfig | BicycleConfig, pose: Pose2D):
    speed = rng.uniform(-vehicle.max_reverse_speed_mps, vehicle.max_speed_mps)
    speed = rng.choice([speed, 0.0, vehicle.max_speed_mps, -vehicle.max_reverse_speed_mps])
    steer = 0.0
    if isinstance(vehicle, BicycleConfig):
        steer = rng.choice([rng.uniform(-1.0, 1.0), 1.0, -1.0]) * vehicle.max_steer_rad
    return VehicleState(pose, speed, rng.uniform(0.0, 100.0), steer)


def _command_value(rng: random.Random) -> float:
    sign = rng.choice([-1.0, 1.0])
    return rng.choice([0.0, sign * rng.uniform(0.0, 5.0), sign * _magnitude(rng, -12, 12)])


def _check_step(vehicle, before: VehicleState, after: VehicleState, dt_s: float) -> None:
    """Every limit holds exactly, as the float comparisons below compute it."""
    assert -vehicle.max_reverse_speed_mps <= after.speed_mps <= vehicle.max_speed_mps
    change = abs(after.speed_mps - before.speed_mps)
    speeding_up = abs(after.speed_mps) > abs(before.speed_mps) and (
        after.speed_mps * before.speed_mps >= 0.0
    )
    if speeding_up:
        assert change <= vehicle.max_accel_mps2 * dt_s, (before, after)
    else:
        assert change <= vehicle.max_decel_mps2 * dt_s, (before, after)
    # a change of direction stops first, unless it starts from rest (`vehicle.through_rest`)
    assert after.speed_mps * before.speed_mps >= 0.0 or abs(before.speed_mps) <= AT_REST_MPS
    kappa_max = vehicle.spec().max_curvature_1pm
    if kappa_max < math.inf:
        assert abs(after.yaw_rate_radps) <= abs(after.speed_mps) * kappa_max, (before, after)
    if isinstance(vehicle, UnicycleConfig):
        assert abs(after.yaw_rate_radps) <= vehicle.max_yaw_rate_radps
    else:
        assert abs(after.steer_rad) <= vehicle.max_steer_rad
        rate_step = vehicle.max_steer_rate_radps * dt_s
        assert abs(after.steer_rad - before.steer_rad) <= rate_step, (before, after)
    assert -math.pi <= after.pose.yaw_rad < math.pi


def test_vehicle_models_keep_every_limit_to_the_last_ulp(rng: random.Random) -> None:
    for _ in range(VEHICLE_CASES):
        vehicle = _vehicle(rng)
        pose = Pose2D(rng.uniform(-1e6, 1e6), rng.uniform(-1e6, 1e6), rng.uniform(-1e3, 1e3))
        before = _state(rng, vehicle, pose)
        dt_s = _magnitude(rng, -4, 0)
        after = vehicle.step(before, Command(_command_value(rng), _command_value(rng)), dt_s)
        _check_step(vehicle, before, after, dt_s)  # VehicleState itself rejects NaN and inf


def _near(rng: random.Random, path: Path) -> Pose2D:
    """A pose near the path, far from it, behind its start or past its end, facing anywhere."""
    x, y = path.point_at(rng.uniform(-0.2, 1.2) * path.length_m)
    offset = rng.choice([0.0, rng.uniform(0.0, 2.0), _magnitude(rng, -12, 6)])
    angle = rng.uniform(-math.pi, math.pi)
    return Pose2D(x + offset * math.cos(angle), y + offset * math.sin(angle), rng.uniform(-10, 10))


def _config(rng: random.Random, model: type[BaseModel]) -> BaseModel:
    """The controller's defaults with some float fields drawn at random; a value the config
    rejects (a documented `ValidationError`: NaN, out of range) keeps that field's default."""
    values: dict[str, float] = {}
    for name, field in model.model_fields.items():
        if field.annotation is float and rng.random() < 0.5:
            value = _magnitude(rng, -3, 3) if rng.random() < 0.8 else None
            value = rng.choice([0.0, -1.0, math.inf, math.nan]) if value is None else value
            try:
                model(**values, **{name: value})
            except ValidationError:
                continue
            values[name] = value
    return model(**values)


def test_every_controller_commands_finite_values_anywhere(rng: random.Random) -> None:
    entries = list(controllers())
    assert len(entries) >= 5  # every built-in, and any installed plugin
    for case in range(CONTROLLER_CASES):
        entry = entries[case % len(entries)]
        path, vehicle = _valid_path(rng), _vehicle(rng)
        controller = entry.cls(_config(rng, entry.config))
        controller.reset(path, vehicle.spec())
        state = _state(rng, vehicle, _near(rng, path))
        dt_s = rng.choice([0.02, 0.05, 0.1])
        for _ in range(TICKS):
            command = controller.compute(state)  # Command itself rejects NaN and inf
            assert isinstance(command.goal_reached, bool), entry.name
            after = vehicle.step(state, command, dt_s)
            _check_step(vehicle, state, after, dt_s)
            state = after


def _at_the_end(rng: random.Random, path: Path) -> Pose2D:
    """A pose where the goal logic acts: near the path's end (within a few goal tolerances,
    before or past its end line), or within a rounding unit of a vertex, facing anywhere."""
    if rng.random() < 0.2:
        s = float(np.nextafter(rng.choice(list(path.s_m)), rng.choice([-math.inf, math.inf])))
    else:
        s = path.length_m * rng.uniform(0.9, 1.0) + rng.choice([0.0, rng.uniform(0.0, 1.0)])
    x, y = path.point_at(s)
    if s > path.length_m:  # past the end line, along the last segment
        heading = path.heading_at(path.length_m)
        over = s - path.length_m
        x, y = x + over * math.cos(heading), y + over * math.sin(heading)
    offset, angle = rng.choice([0.0, rng.uniform(0.0, 0.5)]), rng.uniform(-math.pi, math.pi)
    return Pose2D(x + offset * math.cos(angle), y + offset * math.sin(angle), rng.uniform(-4, 4))


def _check_headings_at_vertices(path: Path) -> None:
    """The blended heading a rounding unit either side of every vertex of every cusp section
    (where rounding can put s outside the segment that holds it) is finite."""
    for section in split_at_cusps(path):
        part = section.path
        for s_m in part.s_m:
            for side in (-math.inf, math.inf):
                assert math.isfinite(part.blended_heading_at(float(np.nextafter(s_m, side))))


def test_every_controller_arrives_at_a_standstill_within_its_limits(rng: random.Random) -> None:
    """10,000 random paths (cusps included) × the registered controllers, ticks at the end:
    a `goal_reached` command has zero speed, no curvature exceeds the vehicle's limit, and
    nothing raises (the blended heading within a rounding unit of a vertex, for one)."""
    entries = list(controllers())
    arrivals = 0
    for case in range(GOAL_CASES):
        entry = entries[case % len(entries)]
        path, vehicle = _valid_path(rng), _vehicle(rng)
        _check_headings_at_vertices(path)
        spec = vehicle.spec()
        controller = entry.cls(_config(rng, entry.config))
        controller.reset(path, spec)
        speed = rng.choice([0.0, 0.01, rng.uniform(-0.05, 0.05), rng.uniform(-1.0, 1.0)])
        speed = max(-vehicle.max_reverse_speed_mps, min(vehicle.max_speed_mps, speed))
        state = VehicleState(_at_the_end(rng, path), speed, 0.0)
        for _ in range(TICKS):
            command = controller.compute(state)
            where = (entry.name, path, state, command)
            assert abs(command.curvature_1pm) <= spec.max_curvature_1pm, where
            if command.goal_reached:
                arrivals += 1
                assert command.speed_mps == 0.0, where
            state = vehicle.step(state, command, 0.02)
    assert arrivals > 0.05 * GOAL_CASES  # the arrival branch is exercised


def test_controller_configs_refuse_non_finite_numbers_unless_inf_means_no_limit() -> None:
    pursuit = controllers().get("pure_pursuit").config
    for value in (math.inf, math.nan):
        with pytest.raises(ValidationError, match="finite number"):
            pursuit(lookahead_m=value)
    regulated = controllers().get("regulated_pure_pursuit").config
    assert regulated(max_accel_mps2=math.inf).max_accel_mps2 == math.inf  # "inf for none"
    with pytest.raises(ValidationError):
        regulated(max_accel_mps2=math.nan)
