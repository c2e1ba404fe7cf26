"""The `highway` backend: a controller drives the ego vehicle of a highway-env environment.

Reference point (`HighwayScenario.reference_point`): by default `VehicleState.pose` is the
rear axle, 2.5 m behind highway-env's vehicle position (the centre of gravity), which moves
along the heading without slip, and a command's curvature becomes δ = atan(L·κ): the pose every
bicycle of the project reports, the front axle a wheelbase ahead of it (where Stanley steers
from). With `centre` the pose is highway-env's position with yaw its body heading, and a
command's curvature is the curvature of the centre's path: it becomes the steering angle of
highway-env's centre-of-gravity bicycle, δ = atan(2·tan(asin(κ·L/2))), saturated to the
steering range. The centre moves at the slip angle β = atan(tan(δ)/2) off the heading, so in a
steady turn the logged heading error includes β (≈ κ·L/2); reporting heading + the last tick's
β as yaw instead makes the loop weave, since β follows each new command at once.
`speed_mps` is highway-env's speed (of the centre).
The speed command becomes an acceleration (`acceleration_for_speed`) that brakes to standstill
and reverses only for a negative command, down to `vehicle.max_reverse_speed_mps`. Simulation
and policy frequency are equal, so each `step` is exactly one simulation step of `dt_s` and
simulated time is ticks × dt_s. An environment that brings traffic in as it runs
(intersection) does so at its own policy frequency (once a second), whatever the control period.

highway-env and gymnasium are imported when an episode starts, never at import time.
"""

from __future__ import annotations

import contextlib
import math
import os
from collections.abc import Callable, Iterator
from typing import Any, ClassVar

import numpy as np

from localmotion.backends.highway.actuation import (
    acceleration_for_speed,
    max_curvature_1pm,
    reference_xy,
    slip_angle_rad,
    steering_for,
)
from localmotion.backends.highway.config import HIGHWAY_ENV_LENGTH_M, HighwayScenario
from localmotion.backends.highway.ego import share_road_in_copies
from localmotion.backends.highway.environment import keep_traffic_class, make_env
from localmotion.backends.highway.scene import road_scenery
from localmotion.backends.highway.traffic import RoadPerception
from localmotion.backends.recording import FrameWriter
from localmotion.control.types import Command, VehicleSpec, VehicleState
from localmotion.geometry import Path, Pose2D, wrap_angle
from localmotion.interfaces import NO_SURROUNDINGS, Observation, ScenarioConfig, Status
from localmotion.interfaces.scene import Scenery
from localmotion.interfaces.traffic import Surroundings

SDL_DRIVER_VAR = "SDL_VIDEODRIVER"


@contextlib.contextmanager
def _offscreen_video() -> Iterator[None]:
    """SDL's "offscreen" video driver while highway-env's viewer starts pygame's display.

    pygame takes its driver only from $SDL_VIDEODRIVER, read when the display starts, and
    highway-env has no config key for it: so the variable is set for that moment and then
    restored. Not "dummy": under it highway-env's viewer disables itself and every frame is
    black. A driver the user chose (other than "dummy") is kept.
    """
    previous = os.environ.get(SDL_DRIVER_VAR)
    if previous not in (None, "", "dummy"):
        yield
        return
    os.environ[SDL_DRIVER_VAR] = "offscreen"
    try:
        yield
    finally:
        if previous is None:
            del os.environ[SDL_DRIVER_VAR]
        else:
            os.environ[SDL_DRIVER_VAR] = previous


def ends_policy_step(ticks: int, policy_hz: int, frequency_hz: int) -> bool:
    """Whether simulation step `ticks` (1 the first) at `frequency_hz` [Hz] ends a policy step
    of `policy_hz` [Hz]: simulated time crosses a multiple of 1 / `policy_hz` in it."""
    return ticks * policy_hz // frequency_hz > (ticks - 1) * policy_hz // frequency_hz


def _to_unit(value: float, low: float, high: float) -> float:
    """Inverse of highway-env's `lmap(action, [-1, 1], [low, high])`."""
    return 2.0 * (value - low) / (high - low) - 1.0


class HighwayBackend:
    """highway-env: racetrack, lane-keeping, highway, roundabout and intersection environments."""

    Scenario: ClassVar[type[ScenarioConfig]] = HighwayScenario
    extra: ClassVar[str] = "highway"
    requires: ClassVar[tuple[str, ...]] = ("highway_env", "gymnasium")
    length_extras: ClassVar[tuple[str, ...]] = ("lane_lateral_m",)

    def __init__(self) -> None:
        self._env: Any = None  # the gymnasium env (wrapped)
        self._restore_traffic_class: Callable[[], None] | None = None  # after the env closes
        self._ego: Any = None  # highway-env's controlled Vehicle
        self._scenario: HighwayScenario | None = None
        self._path: Path | None = None
        self._writer: FrameWriter | None = None
        self._spec: VehicleSpec | None = None
        self._network: Any = None  # the last episode's road network (kept after close)
        self._perception: RoadPerception | None = None  # None: the ego sees no traffic
        self._dt_s = 0.0
        self._ticks = 0
        self._frequency_hz = 1  # simulation = control frequency [Hz]
        self._own_policy_hz = 1  # the environment's own policy frequency [Hz]

    # --- Backend protocol -------------------------------------------------------------------

    @property
    def vehicle(self) -> VehicleSpec:
        """highway-env's kinematic vehicle: a centre-of-gravity bicycle, wheelbase 5 m."""
        if self._spec is None:
            raise RuntimeError("HighwayBackend.reset() was not called")
        return self._spec

    @property
    def dt_s(self) -> float:
        """Control period = simulation step [s]."""
        return self._dt_s

    @property
    def env(self) -> Any:
        """The gymnasium environment of the current episode (for inspection and rendering)."""
        return self._env

    def reset(self, scenario: ScenarioConfig, seed: int) -> Observation:
        """Build the environment, the ego's reference path and limits; start recording."""
        if not isinstance(scenario, HighwayScenario):
            raise TypeError(f"expected a HighwayScenario, got {type(scenario).__name__}")
        self.close()
        self._scenario = scenario
        limits = scenario.vehicle
        self._restore_traffic_class = keep_traffic_class(scenario)
        self._env = make_env(scenario)
        unwrapped = self._env.unwrapped
        frequency_hz = self._frequency_hz = int(unwrapped.config["simulation_frequency"])
        self._own_policy_hz = int(unwrapped.config["policy_frequency"])
        unwrapped.configure({"policy_frequency": frequency_hz})
        if scenario.record_path is not None:
            unwrapped.render_mode = "rgb_array"
        self._env.reset(seed=seed)
        self._dt_s = 1.0 / frequency_hz
        self._ticks = 0

        ego = self._ego = unwrapped.vehicle
        ego.MIN_SPEED, ego.MAX_SPEED = -limits.max_reverse_speed_mps, limits.max_speed_mps
        share_road_in_copies(ego)
        if scenario.initial_speed_mps is not None:
            ego.speed = scenario.initial_speed_mps
        self._spec = VehicleSpec(
            "bicycle",
            HIGHWAY_ENV_LENGTH_M,
            limits.max_speed_mps,
            max_curvature_1pm(HIGHWAY_ENV_LENGTH_M, limits.max_steer_rad, scenario.reference_point),
            limits.max_accel_mps2,
            limits.max_decel_mps2,
        )
        self._network = unwrapped.road.network
        self._path = self._reference_path(self._network)
        self._perception = None
        if scenario.driver.report_surroundings:
            self._perception = RoadPerception(
                self._network,
                self._path,
                scenario.driver,
                HIGHWAY_ENV_LENGTH_M,
                limits.max_accel_mps2,
            )
        if scenario.record_path is not None:
            max_fps = scenario.record_fps or frequency_hz
            self._writer = FrameWriter(scenario.record_path, self._dt_s, max_fps)
            with _offscreen_video():  # the first frame starts pygame's display
                self._writer.append(self._env.unwrapped.render())
        return self._observe(accel_mps2=0.0)

    def step(self, command: Command) -> Observation:
        """Steer and accelerate the ego for one simulation step."""
        if self._scenario is None or self._env is None:
            raise RuntimeError("HighwayBackend.reset() was not called")
        limits = self._scenario.vehicle
        ego = self._ego
        steer = steering_for(
            command.curvature_1pm,
            HIGHWAY_ENV_LENGTH_M,
            limits.max_steer_rad,
            self._scenario.reference_point,
        )
        accel = acceleration_for_speed(
            command.speed_mps,
            float(ego.speed),
            self._dt_s,
            max_speed_mps=limits.max_speed_mps,
            max_accel_mps2=limits.max_accel_mps2,
            max_decel_mps2=limits.max_decel_mps2,
            max_reverse_speed_mps=limits.max_reverse_speed_mps,
        )
        if self._scenario.stepping_mode == "env":
            action = np.array(
                [
                    _to_unit(accel, -limits.max_decel_mps2, limits.max_accel_mps2),
                    _to_unit(steer, -limits.max_steer_rad, limits.max_steer_rad),
                ]
            )
            self._env.step(action)
        else:
            road = self._env.unwrapped.road
            ego.act({"acceleration": accel, "steering": steer})
            road.act()
            road.step(self._dt_s)
        self._ticks += 1
        env_config = self._scenario.env
        if env_config.refreshes_traffic and ends_policy_step(
            self._ticks, self._own_policy_hz, self._frequency_hz
        ):
            env_config.refresh_traffic(self._env.unwrapped)
        if self._writer is not None and self._writer.due(self._ticks):
            self._writer.append(self._env.unwrapped.render())
        observation = self._observe(accel_mps2=accel)
        if observation.status is not None and self._writer is not None:
            self._writer.close()  # the file is complete as soon as the episode ends
            self._writer = None
        return observation

    def scenery(self) -> Scenery:
        """The road's lanes around the last episode's reference path."""
        if self._network is None or self._path is None:
            raise RuntimeError("HighwayBackend.reset() was not called")
        return road_scenery(self._network, self._path)

    def close(self) -> None:
        """Finish any recording and close the environment (safe to call more than once)."""
        if self._writer is not None:
            self._writer.close()
            self._writer = None
        if self._env is not None:
            self._env.close()
            self._env = None
            self._ego = None
        if self._restore_traffic_class is not None:
            self._restore_traffic_class()
            self._restore_traffic_class = None

    # --- internals --------------------------------------------------------------------------

    def _reference_path(self, network: Any) -> Path:
        scenario = self._scenario
        assert scenario is not None
        ego = self._ego
        start = tuple(ego.lane_index)
        x_m, y_m = self._reference_xy()
        start_lane = network.get_lane(start)
        start_s_m = max(0.0, float(start_lane.local_coordinates(np.array([x_m, y_m]))[0]))
        return scenario.env.reference_path(network, start, start_s_m, scenario.path_spacing_m)

    def _reference_xy(self) -> tuple[float, float]:
        assert self._scenario is not None
        ego = self._ego
        return reference_xy(
            float(ego.position[0]),
            float(ego.position[1]),
            float(ego.heading),
            HIGHWAY_ENV_LENGTH_M,
            self._scenario.reference_point,
        )

    def _observe(self, accel_mps2: float) -> Observation:
        path, ego = self._path, self._ego
        assert path is not None
        steer = float(ego.action["steering"])
        beta = slip_angle_rad(steer)
        speed = float(ego.speed)
        x_m, y_m = self._reference_xy()
        time_s = self._ticks * self._dt_s
        state = VehicleState(
            Pose2D(x_m, y_m, wrap_angle(float(ego.heading))),
            speed,
            time_s,
            steer,
            speed * math.sin(beta) / (0.5 * HIGHWAY_ENV_LENGTH_M),
        )
        events: set[str] = set()
        if ego.crashed:
            events.add("collision")
        if not ego.on_road:
            events.add("off_road")
        status = next((status for event, status in _STATUS_BY_EVENT if event in events), None)
        _, lane_lateral_m = ego.lane.local_coordinates(ego.position)
        extras = {
            "lane_lateral_m": float(lane_lateral_m),
            "accel_mps2": accel_mps2,
            "other_vehicles": float(len(self._env.unwrapped.road.vehicles) - 1),
        }
        return Observation(state, path, frozenset(events), status, extras, self._surroundings())

    def _surroundings(self) -> Surroundings:
        if self._perception is None:
            return NO_SURROUNDINGS
        assert self._scenario is not None
        road = self._env.unwrapped.road
        return self._perception.read(road, self._ego, self._scenario.vehicle.max_speed_mps)


# Which event ends the episode first when several happen in one step.
_STATUS_BY_EVENT = (
    ("collision", Status.COLLISION),
    ("off_road", Status.OFF_ROAD),
)
