"""Conformance checks a controller plugin must pass; plugin authors run them in their own tests.

    from localmotion.testing import check_controller
    def test_my_controller():
        check_controller("my_controller")

Each check drives the real kinematic backend; failures are collected and raised together.
Besides the config, the turn towards the path and reset, the battery `EDGE_CASES` drives the
controller at the edges of its domain, on a unicycle and on a bicycle: facing away from the
path, behind its start, past its end facing it, far off it (10× the lookahead the controller
reports, or 10 m), round a closed loop started just behind its start (the whole lap), along a
path with cusps (left out for a class that declares `reverses = False`), from standstill, and
on a path shorter than half the lookahead. The battery `speed_cases` drives it over the speed
range, at its default speed, at 3× it and at `ROAD_SPEED_MPS` on `CAR` (for a controller that
declares a `speed_field`; the default alone otherwise), from 0.5 m off a straight and along an
S-curve whose bends suit the speed. Each episode must reach the goal (arrival is a standstill,
so a controller that never stops fails), without steering chatter (`steer_rate_reversals_per_s`
below `MAX_REVERSALS_PER_S`) and without a command beyond the vehicle's limits
(`limit_violations`); a non-finite command ends it with an error.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from pydantic import ValidationError

from localmotion.backends.kinematic import KinematicBackend, KinematicScenario
from localmotion.backends.kinematic.backend import OffsetConfig, PoseConfig
from localmotion.backends.kinematic.shapes import (
    CirclePath,
    SCurvePath,
    StraightPath,
    ThreePointTurnPath,
)
from localmotion.control import (
    BicycleConfig,
    Command,
    Controller,
    ControllerConfig,
    UnicycleConfig,
    VehicleSpec,
    VehicleState,
)
from localmotion.geometry import Path, Pose2D
from localmotion.interfaces import Status
from localmotion.plugins.registry import ControllerEntry, controllers
from localmotion.run.episode import EpisodeResult, run_episode

MAX_REVERSALS_PER_S = 2.0  # steering chatter: more steering-rate reversals per second than this
EDGE_VEHICLES = (UnicycleConfig(), BicycleConfig())
DEFAULT_LOOKAHEAD_M = 1.0  # for controllers that report no lookahead distance [m]
ROAD_SPEED_MPS = 20.0  # the speed battery's road speed, on `CAR` [m/s]
CAR = BicycleConfig(  # a car-sized vehicle
    wheelbase_m=2.7,
    max_steer_rad=0.6,
    max_steer_rate_radps=0.8,
    max_speed_mps=40.0,
    max_accel_mps2=3.0,
    max_decel_mps2=6.0,
)
BEND_ACCEL_MPS2 = 2.0  # the speed battery's S-curve: lateral acceleration at its speed [m/s²]


class ConformanceError(AssertionError):
    """A controller failed one or more conformance checks."""


def _default_config(name: str) -> ControllerConfig:
    config = controllers().get(name).config
    return config()  # type: ignore[call-arg]


def _make(name: str) -> Controller:
    return controllers().get(name).cls(_default_config(name))


def _finite(command: Command) -> bool:
    return math.isfinite(command.speed_mps) and math.isfinite(command.curvature_1pm)


def limit_violations(result: EpisodeResult, vehicle: VehicleSpec) -> list[str]:
    """What the episode's commands asked beyond the vehicle's limits: a speed above its top
    speed, a curvature beyond its limit, or a speed below what it can brake to in one tick."""
    cols = result.log.columns()
    speed, cmd_speed = cols["speed_mps"], cols["cmd_speed_mps"]
    cmd_kappa = cols["cmd_curvature_1pm"]
    found = []
    if len(speed) and np.max(np.abs(cmd_speed)) > vehicle.max_speed_mps * (1 + 1e-9):
        found.append(f"speed {np.max(np.abs(cmd_speed)):.3g} m/s > {vehicle.max_speed_mps} m/s")
    if len(speed) and np.max(np.abs(cmd_kappa)) > vehicle.max_curvature_1pm * (1 + 1e-9):
        found.append(
            f"curvature {np.max(np.abs(cmd_kappa)):.3g} 1/m > {vehicle.max_curvature_1pm:.3g} 1/m"
        )
    if len(speed) > 1:
        dt_s = float(np.median(np.diff(cols["time_s"])))
        # The speed the command leaves in the direction of travel (0 when it turns back).
        kept = np.maximum(cmd_speed * np.sign(speed), 0.0)
        braking = (np.abs(speed) - kept) / dt_s
        worst = int(np.argmax(braking))
        if braking[worst] > vehicle.max_decel_mps2 * (1 + 1e-6) + 1e-9:
            found.append(
                f"at t = {cols['time_s'][worst]:.2f} s a stop from {abs(speed[worst]):.3g} to "
                f"{kept[worst]:.3g} m/s in one tick: {braking[worst]:.3g} m/s² > "
                f"{vehicle.max_decel_mps2} m/s²"
            )
    return found


def _check_config(name: str) -> None:
    config_cls = controllers().get(name).config
    config = _default_config(name)
    if config.type != name:
        raise ConformanceError(f"default config has type {config.type!r}, expected {name!r}")
    try:
        config_cls.model_validate({"type": name, "no_such_field_xyz": 1})
    except ValidationError:
        pass
    else:
        raise ConformanceError("Config accepts unknown keys; set extra='forbid'")
    round_trip = config_cls.model_validate(config.model_dump())
    if round_trip != config:
        raise ConformanceError("Config does not survive model_dump -> model_validate")


def _offset_straight() -> KinematicScenario:
    return KinematicScenario(path=StraightPath(), initial_offset=OffsetConfig(lateral_m=0.3))


def _check_turns_towards_path(name: str) -> None:
    backend = KinematicBackend()
    for side in (1.0, -1.0):
        controller = _make(name)
        path = Path([(0.0, side), (20.0, side)])
        controller.reset(path, backend.vehicle)
        command = controller.compute(VehicleState(Pose2D(0.0, 0.0, 0.0), 1.0, 0.0))
        if not _finite(command) or command.curvature_1pm * side <= 0:
            raise ConformanceError(
                f"with the path {'left' if side > 0 else 'right'} of the vehicle the curvature is "
                f"{command.curvature_1pm}; it must turn towards the path"
            )


def _check_standstill_and_determinism(name: str) -> None:
    backend = KinematicBackend()
    path = Path([(0.0, 0.0), (5.0, 0.0), (8.0, 2.0), (10.0, 5.0)])
    state = VehicleState(Pose2D(1.0, -1.0, 0.0), 0.0, 0.0)
    first = _make(name)
    first.reset(path, backend.vehicle)
    a = first.compute(state)
    if not _finite(a):
        raise ConformanceError(f"at standstill the command is not finite: {a}")
    first.reset(Path([(0.0, 0.0), (1.0, 5.0)]), backend.vehicle)  # another path, then back
    first.compute(state)
    first.reset(path, backend.vehicle)
    if first.compute(state) != a:
        raise ConformanceError("reset() does not forget earlier progress (commands differ)")


def _check_closed_loop(name: str) -> None:
    for scenario in (_offset_straight(), KinematicScenario(path=CirclePath(radius_m=4.0))):
        result = run_episode(KinematicBackend(), scenario, _make(name))
        shape = scenario.path.type
        if result.status is not Status.GOAL:
            raise ConformanceError(
                f"on the {shape} shape the episode ended with {result.status.value!r} "
                f"({result.error or 'no error'}), not 'goal'"
            )
        if not math.isfinite(float(result.metrics["rms_cross_track_m"])):
            raise ConformanceError(f"on the {shape} shape the cross-track error is not finite")


def edge_cases(
    lookahead_m: float, vehicle: UnicycleConfig | BicycleConfig
) -> dict[str, KinematicScenario]:
    """The battery's situations on `vehicle`, for a controller whose lookahead is `lookahead_m`."""
    straight = StraightPath()
    start = PoseConfig(x_m=-0.6, y_m=0.0)
    return {
        "facing away": KinematicScenario(
            path=straight, vehicle=vehicle, initial_offset=OffsetConfig(yaw_rad=math.pi)
        ),
        "behind the start": KinematicScenario(
            path=straight, vehicle=vehicle, initial_pose=PoseConfig(x_m=-3.0, y_m=0.0)
        ),
        "past the end": KinematicScenario(
            path=straight,
            vehicle=vehicle,
            initial_pose=PoseConfig(x_m=straight.length_m + 5.0, y_m=0.0, yaw_rad=math.pi),
        ),
        "far off the path": KinematicScenario(
            path=StraightPath(length_m=40.0),
            vehicle=vehicle,
            initial_offset=OffsetConfig(lateral_m=10.0 * lookahead_m),
        ),
        "closed loop": KinematicScenario(path=CirclePath(), vehicle=vehicle, initial_pose=start),
        "cusps": KinematicScenario(
            path=ThreePointTurnPath(),
            vehicle=vehicle.model_copy(update={"max_reverse_speed_mps": 1.0}),
        ),
        "standstill": KinematicScenario(path=SCurvePath(), vehicle=vehicle),
        "short path": KinematicScenario(
            path=StraightPath(length_m=0.5 * lookahead_m), vehicle=vehicle
        ),
    }


def edge_failures(make: Callable[[], Controller]) -> list[str]:
    """What goes wrong in the battery of `edge_cases` for the controllers `make` builds.

    The lookahead is the one the controller reports at rest on a straight (else
    `DEFAULT_LOOKAHEAD_M`); paths with cusps are left out for a class that declares
    `reverses = False`. Empty when every episode reaches the goal without chatter and
    without a command beyond the vehicle's limits.
    """
    controller = make()
    controller.reset(StraightPath().build(), BicycleConfig().spec())
    reported = controller.compute(VehicleState(Pose2D(0.0, 0.0, 0.0), 0.0, 0.0))
    lookahead_m = reported.diagnostics.lookahead_m
    if not (math.isfinite(lookahead_m) and lookahead_m > 0.0):
        lookahead_m = DEFAULT_LOOKAHEAD_M
    failures = []
    for vehicle in EDGE_VEHICLES:
        for case, scenario in edge_cases(lookahead_m, vehicle).items():
            if case != "cusps" or ControllerEntry.of(type(controller)).reverses:
                failures += _edge_failures(make(), case, scenario)
    return failures


def _edge_failures(controller: Controller, case: str, scenario: KinematicScenario) -> list[str]:
    where = f"{case} ({scenario.vehicle.type})"
    result, found = _episode_failures(controller, where, scenario)
    lap_m = float(result.metrics["distance_m"])
    if case == "closed loop" and result.status is Status.GOAL and lap_m < result.path.length_m:
        found.append(f"{where}: goal after {lap_m:.2f} m of the lap")
    return found


def _episode_failures(
    controller: Controller, where: str, scenario: KinematicScenario
) -> tuple[EpisodeResult, list[str]]:
    """One episode, and what goes wrong in it: no goal, a command beyond the limits, chatter."""
    result = run_episode(KinematicBackend(), scenario, controller)
    if result.status is not Status.GOAL:
        return result, [f"{where}: ended with {result.status.value!r} ({_why(result)})"]
    found = [f"{where}: {issue}" for issue in limit_violations(result, scenario.vehicle.spec())]
    reversals = float(result.metrics["steer_rate_reversals_per_s"])
    if reversals >= MAX_REVERSALS_PER_S:
        found.append(f"{where}: steering chatter, {reversals:.1f} reversals/s")
    return result, found


def speed_cases(
    default_speed_mps: float | None,
) -> dict[str, tuple[float | None, KinematicScenario]]:
    """The speed battery: {case: (speed to set, or None for the default; scenario)}.

    With `default_speed_mps` None (no speed field), the default speed alone, on the default
    bicycle; else it, 3× it (each on the default bicycle, its top speed raised to suit) and
    `ROAD_SPEED_MPS` on `CAR`. Each from 0.5 m off a straight, and along an S-curve with bends
    of radius v²/`BEND_ACCEL_MPS2` (at least 4 m) and straights of 2 s.
    """
    speeds: list[tuple[str, float | None, BicycleConfig]] = [
        ("default speed", None, BicycleConfig())
    ]
    if default_speed_mps is not None:
        v0 = default_speed_mps
        speeds = [
            (f"default speed {v0:g} m/s", v0, _bicycle_for(v0)),
            (f"3x default speed {3 * v0:g} m/s", 3 * v0, _bicycle_for(3 * v0)),
            (f"road speed {ROAD_SPEED_MPS:g} m/s on a car", ROAD_SPEED_MPS, CAR),
        ]
    cases: dict[str, tuple[float | None, KinematicScenario]] = {}
    for label, speed, vehicle in speeds:
        v = 1.5 if speed is None else speed
        length_m, radius_m = max(20.0, 15.0 * v), max(4.0, v * v / BEND_ACCEL_MPS2)
        time_limit_s = 60.0 + 6.0 * (length_m + 4.0 * radius_m) / v
        cases[f"{label}, 0.5 m off a straight"] = (
            speed,
            KinematicScenario(
                path=StraightPath(length_m=length_m),
                vehicle=vehicle,
                initial_offset=OffsetConfig(lateral_m=0.5),
                initial_speed_mps=min(v, vehicle.max_speed_mps),
                time_limit_s=time_limit_s,
            ),
        )
        cases[f"{label}, S-curve of radius {radius_m:.3g} m"] = (
            speed,
            KinematicScenario(
                path=SCurvePath(radius_m=radius_m, straight_m=max(5.0, 2.0 * v)),
                vehicle=vehicle,
                time_limit_s=time_limit_s,
            ),
        )
    return cases


def _bicycle_for(speed_mps: float) -> BicycleConfig:
    """The default bicycle, its top speed at least 1.2 × `speed_mps`."""
    return BicycleConfig(max_speed_mps=max(BicycleConfig().max_speed_mps, 1.2 * speed_mps))


def speed_failures(name: str) -> list[str]:
    """What goes wrong in the battery of `speed_cases` for the registered controller `name`."""
    entry = controllers().get(name)
    field = entry.speed_field
    default = None if field is None else float(getattr(_default_config(name), field))
    failures = []
    for case, (speed, scenario) in speed_cases(default).items():
        fields = {} if speed is None or field is None else {field: speed}
        controller = entry.cls(entry.config(**fields))  # type: ignore[call-arg]
        failures += _episode_failures(controller, case, scenario)[1]
    return failures


def _why(result: EpisodeResult) -> str:
    """The error, or the reason the loop logged for the episode's end."""
    if result.error:
        return result.error
    ends = [event for _, event in result.log.events if event.startswith(result.status.value)]
    return ends[-1] if ends else "no error"


def _check_speeds(name: str) -> None:
    failures = speed_failures(name)
    if failures:
        raise ConformanceError("; ".join(failures))


def _check_edges(name: str) -> None:
    failures = edge_failures(lambda: _make(name))
    if failures:
        raise ConformanceError("; ".join(failures))


CHECKS: tuple[Callable[[str], None], ...] = (
    _check_config,
    _check_turns_towards_path,
    _check_standstill_and_determinism,
    _check_closed_loop,
    _check_edges,
    _check_speeds,
)


def check_controller(name: str) -> None:
    """Run every conformance check on the registered controller `name`; raise on failures."""
    failures = []
    for check in CHECKS:
        try:
            check(name)
        except Exception as exc:
            failures.append(f"{check.__name__.lstrip('_')}: {type(exc).__name__}: {exc}")
    if failures:
        raise ConformanceError(f"controller '{name}' failed:\n  " + "\n  ".join(failures))
