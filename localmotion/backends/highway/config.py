"""Scenario configuration of the `highway` backend: which highway-env environment, and a typed,
validated subset of its configuration.

highway-env's own `config` dict accepts any key silently; here each environment family has its
own pydantic model (`extra="forbid"`), selected by the gymnasium id in `env.id`, and only the
keys below reach the environment. The backend sets the action, observation and frequency keys
itself (see `HighwayBackend`).
"""

from __future__ import annotations

import math
from pathlib import Path as FilePath
from typing import Annotated, Any, ClassVar, Literal, Union, get_args

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from localmotion.backends.highway.actuation import ReferencePoint
from localmotion.backends.highway.lanes import LaneIndex, RoadNetwork, route_to
from localmotion.backends.highway.lanes import reference_path as lane_path
from localmotion.backends.highway.traffic import HighwayDriverConfig
from localmotion.backends.recording import RECORD_SUFFIXES
from localmotion.geometry import Path
from localmotion.geometry.polyline import cut_at
from localmotion.interfaces import ScenarioConfig
from localmotion.interfaces.backend import (
    ROAD_GOAL_DESCRIPTION,
    GoalConfig,
    doc_sentence,
    drive_through_goal,
)

HIGHWAY_ENV_MAX_SPEED_MPS = 40.0  # highway-env's Vehicle.MAX_SPEED [m/s]
HIGHWAY_ENV_LENGTH_M = 5.0  # highway-env's Vehicle.LENGTH: lf = lr = LENGTH / 2 [m]
# How far into its exit road highway-env's intersection counts a vehicle arrived
# (`IntersectionEnv.has_arrived`'s `exit_distance`) [m].
HIGHWAY_ENV_EXIT_DISTANCE_M = 25.0
ROUNDABOUT_EXIT_NODES = {"east": "exr", "north": "nxr", "west": "wxr", "south": "sxr"}


class _EnvBase(BaseModel):
    """Keys every environment shares."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    # How the backend may advance this environment, preferred first (see HighwayScenario).
    stepping_modes: ClassVar[tuple[Literal["env", "road"], ...]] = ("road", "env")
    # Whether highway-env's action includes acceleration (roundabout's reward code fails on a
    # 2-D action: it gets steering only and is stepped through the road).
    longitudinal_action: ClassVar[bool] = True
    # highway-env 1.12's own simulation_frequency, in force when frequency_hz is None [Hz]
    # (tests/backends/test_control_periods.py checks it against highway-env).
    default_frequency_hz: ClassVar[int] = 15
    # Whether the environment brings traffic in and out as it runs (`refresh_traffic`).
    refreshes_traffic: ClassVar[bool] = False

    id: str = Field(description="gymnasium id of the environment (a Literal in each family).")
    frequency_hz: int | None = Field(
        None,
        gt=0,
        le=200,
        description="Simulation frequency = policy frequency = control frequency [Hz]; "
        "None keeps the environment's own simulation_frequency.",
    )
    screen_width_px: int = Field(600, gt=0, le=4096, description="Rendered frame width [px].")
    screen_height_px: int = Field(600, gt=0, le=4096, description="Rendered frame height [px].")
    scaling_px_per_m: float | None = Field(
        None, gt=0, description="Rendering zoom [px/m]; None keeps the environment's."
    )

    @property
    def control_frequency_hz(self) -> int:
        """The simulation (= policy = control) frequency in force [Hz]."""
        return self.frequency_hz or self.default_frequency_hz

    def env_overrides(self) -> dict[str, Any]:
        """The highway-env config keys this model sets (frequencies are set by the backend)."""
        overrides: dict[str, Any] = {
            "screen_width": self.screen_width_px,
            "screen_height": self.screen_height_px,
        }
        if self.scaling_px_per_m is not None:
            overrides["scaling"] = self.scaling_px_per_m
        return overrides

    def reference_path(
        self, network: RoadNetwork, start: LaneIndex, start_s_m: float, spacing_m: float
    ) -> Path:
        """The ego's reference path from `start_s_m` [m] along lane `start`: its lane chain."""
        return lane_path(network, start, start_s_m, spacing_m)

    def refresh_traffic(self, env: Any) -> None:
        """What the environment's own step does to its traffic besides simulating it (called
        once a policy step of the environment's own, only if `refreshes_traffic`)."""


class RacetrackEnvConfig(_EnvBase):
    """The racetrack family: a closed circuit; the reference path is one lap of the ego's lane."""

    id: Literal[
        "racetrack-v0",
        "racetrack-v1",
        "racetrack-large-v0",
        "racetrack-large-v1",
        "racetrack-oval-v0",
        "racetrack-oval-v1",
    ] = Field(description="gymnasium id of the environment.")
    other_vehicles: int = Field(
        0,
        ge=0,
        le=50,
        description="highway-env's `other_vehicles`: 0 for an empty track; otherwise one car "
        "ahead plus up to this many more at random places.",
    )

    def env_overrides(self) -> dict[str, Any]:
        """Track keys plus the shared ones."""
        return {**super().env_overrides(), "other_vehicles": self.other_vehicles}

    def reference_path(
        self, network: RoadNetwork, start: LaneIndex, start_s_m: float, spacing_m: float
    ) -> Path:
        """One lap of the ego's lane."""
        return lane_path(network, start, start_s_m, spacing_m, loop=True)


class LaneKeepingEnvConfig(_EnvBase):
    """lane-keeping: a straight lead-in and a 500 m sine lane; the ego starts 4 m off centre.

    The environment's default ego is its dynamic (tyre-friction) bicycle; this backend drives
    its kinematic vehicle so that the curvature-to-steering map is exact.
    """

    stepping_modes: ClassVar[tuple[Literal["env", "road"], ...]] = ("road",)
    default_frequency_hz: ClassVar[int] = 10

    id: Literal["lane-keeping-v0"] = Field(description="gymnasium id of the environment.")
    screen_height_px: int = Field(250, gt=0, le=4096, description="Rendered frame height [px].")

    def env_overrides(self) -> dict[str, Any]:
        """The shared keys, and an observation the kinematic vehicle supports (the default
        one reads the dynamic vehicle's state)."""
        return {**super().env_overrides(), "observation": {"type": "Kinematics"}}


class HighwayEnvConfig(_EnvBase):
    """highway: a straight multi-lane road with traffic; the ego tracks its starting lane."""

    id: Literal["highway-v0", "highway-fast-v0"] = Field(
        description="gymnasium id of the environment."
    )
    screen_height_px: int = Field(150, gt=0, le=4096, description="Rendered frame height [px].")
    lanes_count: int = Field(4, ge=1, le=10, description="Number of lanes.")
    vehicles_count: int = Field(50, ge=0, le=200, description="Number of other vehicles.")
    vehicles_density: float = Field(
        1.0, gt=0, le=10, description="Traffic density (1 is highway-env's default spacing)."
    )
    initial_lane_id: int | None = Field(
        None, ge=0, description="Ego's starting lane (0 leftmost); None for a random lane."
    )
    ego_spacing: float = Field(
        2.0, gt=0, description="Ego's gap to the vehicle ahead, as a multiple of the default."
    )
    path_length_m: float = Field(
        2000.0, gt=10, description="Length of the reference path along the lane [m]."
    )

    @property
    def control_frequency_hz(self) -> int:
        """As for every environment; highway-fast-v0's own frequency is 5 Hz."""
        return self.frequency_hz or (5 if self.id == "highway-fast-v0" else 15)

    @model_validator(mode="after")
    def _lane_exists(self) -> HighwayEnvConfig:
        if self.initial_lane_id is not None and self.initial_lane_id >= self.lanes_count:
            raise ValueError(
                f"initial_lane_id: {self.initial_lane_id} is not a lane of a "
                f"{self.lanes_count}-lane road; allowed 0..{self.lanes_count - 1} or null"
            )
        return self

    def env_overrides(self) -> dict[str, Any]:
        """Road and traffic keys plus the shared ones."""
        return {
            **super().env_overrides(),
            "lanes_count": self.lanes_count,
            "vehicles_count": self.vehicles_count,
            "vehicles_density": self.vehicles_density,
            "initial_lane_id": self.initial_lane_id,
            "ego_spacing": self.ego_spacing,
        }

    def reference_path(
        self, network: RoadNetwork, start: LaneIndex, start_s_m: float, spacing_m: float
    ) -> Path:
        """The ego's lane, `path_length_m` long."""
        return lane_path(network, start, start_s_m, spacing_m, max_length_m=self.path_length_m)


class RoundaboutEnvConfig(_EnvBase):
    """roundabout: enter from the south and leave by the chosen exit."""

    stepping_modes: ClassVar[tuple[Literal["env", "road"], ...]] = ("road",)
    longitudinal_action: ClassVar[bool] = False

    id: Literal["roundabout-v0", "roundabout-v1"] = Field(
        description="gymnasium id of the environment."
    )
    exit: Literal["east", "north", "west", "south"] = Field(
        "north", description="Exit the ego takes (south is a U-turn)."
    )
    incoming_vehicle_destination: int | None = Field(
        None,
        ge=0,
        le=2,
        description="Exit (0 east, 1 south, 2 north) of the car already in "
        "the ring; None for random.",
    )

    def env_overrides(self) -> dict[str, Any]:
        """Traffic keys plus the shared ones."""
        return {
            **super().env_overrides(),
            "incoming_vehicle_destination": self.incoming_vehicle_destination,
        }

    def reference_path(
        self, network: RoadNetwork, start: LaneIndex, start_s_m: float, spacing_m: float
    ) -> Path:
        """Into the ring and out by `exit`."""
        route = route_to(network, start, ROUNDABOUT_EXIT_NODES[self.exit])
        return lane_path(network, start, start_s_m, spacing_m, route=route)


class IntersectionEnvConfig(_EnvBase):
    """intersection: cross a four-way junction with traffic, to the chosen exit."""

    # env.step spawns a vehicle each call, meant once a policy step (1 s); at one call per
    # control tick it would spawn 15 times a second. So the backend steps the road and calls
    # `refresh_traffic` at the environment's own policy frequency.
    stepping_modes: ClassVar[tuple[Literal["env", "road"], ...]] = ("road",)
    refreshes_traffic: ClassVar[bool] = True

    id: Literal["intersection-v0", "intersection-v1", "intersection-v2"] = Field(
        description="gymnasium id of the environment."
    )
    destination: Literal["o1", "o2", "o3"] = Field(
        "o1", description="Exit road: o1 left turn, o2 straight on, o3 right turn."
    )
    initial_vehicle_count: int = Field(
        10, ge=1, le=50, description="Vehicles placed before the start."
    )
    spawn_probability: float = Field(
        0.6,
        ge=0,
        le=1,
        description="Chance of a new vehicle entering at each of the environment's own policy "
        "steps (once a second), whatever the control period.",
    )
    exit_distance_m: float | None = Field(
        HIGHWAY_ENV_EXIT_DISTANCE_M,
        gt=0,
        le=100,
        description="How far into the exit road the reference path ends [m]: by default where "
        "highway-env's intersection counts a vehicle arrived (`has_arrived`, 25 m); null: the "
        "whole exit lane (100 m), on which highway-env's own traffic brakes into reverse as it "
        "meets oncoming cars.",
    )

    def env_overrides(self) -> dict[str, Any]:
        """Traffic keys plus the shared ones."""
        return {
            **super().env_overrides(),
            "destination": self.destination,
            "initial_vehicle_count": self.initial_vehicle_count,
            "spawn_probability": self.spawn_probability,
        }

    def reference_path(
        self, network: RoadNetwork, start: LaneIndex, start_s_m: float, spacing_m: float
    ) -> Path:
        """Across the junction to `destination`, `exit_distance_m` into the exit road."""
        route = route_to(network, start, self.destination)
        path = lane_path(network, start, start_s_m, spacing_m, route=route)
        if self.exit_distance_m is None:
            return path
        arrival = network.get_lane(route[-1]).position(self.exit_distance_m, 0.0)
        end_m = path.project(float(arrival[0]), float(arrival[1])).s_m
        return Path(cut_at(path.points, end_m, path.s_m))

    def refresh_traffic(self, env: Any) -> None:
        """intersection's step after simulating: vehicles that left are removed, and one
        enters with `spawn_probability`."""
        env._clear_vehicles()
        env._spawn_vehicle(spawn_probability=env.config["spawn_probability"])


ENV_CONFIGS: tuple[type[_EnvBase], ...] = (
    RacetrackEnvConfig,
    LaneKeepingEnvConfig,
    HighwayEnvConfig,
    RoundaboutEnvConfig,
    IntersectionEnvConfig,
)
EnvConfig = Annotated[Union[ENV_CONFIGS], Field(discriminator="id")]  # noqa: UP007


def supported_env_ids() -> list[str]:
    """Every gymnasium id the backend accepts."""
    return [
        env_id for model in ENV_CONFIGS for env_id in get_args(model.model_fields["id"].annotation)
    ]


class HighwayVehicleConfig(BaseModel):
    """Limits of the ego: highway-env's kinematic vehicle (centre-of-gravity bicycle,
    lf = lr = 2.5 m)."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    max_speed_mps: float = Field(
        30.0,
        gt=0,
        description="Top speed [m/s]; at most highway-env's Vehicle.MAX_SPEED (40 m/s).",
    )
    max_accel_mps2: float = Field(5.0, gt=0, le=20, description="Acceleration limit [m/s²].")
    max_decel_mps2: float = Field(5.0, gt=0, le=20, description="Braking limit (positive) [m/s²].")
    max_reverse_speed_mps: float = Field(
        5.0,
        ge=0,
        le=HIGHWAY_ENV_MAX_SPEED_MPS,
        description="Top reverse speed [m/s]; 0 never reverses. The ego only reverses when a "
        "speed below 0 is commanded: the traffic law does so to back away from a leader "
        "backing towards it (highway-env's own vehicles brake into reverse).",
    )
    max_steer_rad: float = Field(
        math.pi / 4,
        gt=0,
        lt=math.pi / 2,
        description="Front-wheel angle limit |δ| [rad] (highway-env's default π/4).",
    )

    @field_validator("max_speed_mps")
    @classmethod
    def _below_simulator_max(cls, value: float) -> float:
        if value > HIGHWAY_ENV_MAX_SPEED_MPS:
            raise ValueError(
                f"{value} m/s is above highway-env's Vehicle.MAX_SPEED; allowed: "
                f"0 < max_speed_mps <= {HIGHWAY_ENV_MAX_SPEED_MPS}"
            )
        return value


class HighwayScenario(ScenarioConfig):
    """A highway-env episode: environment, ego limits, stepping mode and optional recording."""

    type: Literal["highway"] = "highway"
    env: EnvConfig = Field(
        description="The environment: `id` (gymnasium id) plus that environment's keys; a "
        "bare id string is accepted."
    )
    vehicle: HighwayVehicleConfig = Field(
        default_factory=HighwayVehicleConfig, description="Ego limits."
    )
    driver: HighwayDriverConfig = Field(
        default_factory=HighwayDriverConfig,
        description="The longitudinal law (IDM+) that bounds every controller's speed, and "
        "what the backend reads of the road's vehicles for it.",
    )
    reference_point: ReferencePoint = Field(
        "rear_axle",
        description="The point the controller tracks (VehicleState.pose) and whose path a "
        "command's curvature describes: `rear_axle` (2.5 m behind highway-env's position, "
        "δ = atan(L·κ): the pose of the project's other bicycles, a wheelbase behind the "
        "front axle that laws such as Stanley steer from) or `centre` (highway-env's "
        "position, steering δ = atan(2·tan(asin(κ·L/2)))).",
    )
    initial_speed_mps: float | None = Field(
        None, ge=0, description="Ego speed at the start [m/s]; None keeps the environment's."
    )
    road_speed_mps: float | None = Field(
        None,
        gt=0,
        description="The scenario's cruise speed: a controller whose speed is not set drives "
        "at it [m/s]; None: the speed limit highway-env gives the lane the ego starts in, at "
        "most vehicle.max_speed_mps.",
    )
    stepping: Literal["env", "road"] | None = Field(
        None,
        description="`env`: gymnasium's env.step (observation, reward, env bookkeeping). "
        "`road`: act on the ego and step highway-env's Road directly - the same simulation, "
        "faster. Not every environment allows both: intersection's env.step spawns traffic "
        "at each call, lane-keeping's needs its dynamic vehicle and roundabout's rejects a "
        "two-axis continuous action (road only; intersection's traffic then enters at the "
        "environment's own rate). None picks `road` where allowed, else `env`.",
    )
    env_observation: Literal["none", "default"] = Field(
        "none",
        description="`none`: highway-env computes an empty observation (the backend reads the "
        "simulator's state directly; an observation nobody reads only costs time). `default`: "
        "the environment's own observation, as shipped.",
    )
    path_spacing_m: float = Field(
        0.5, gt=0, le=5, description="Spacing of the reference path's points [m]."
    )
    goal_tolerance_m: float = Field(
        0.5, gt=0, description="Progress short of the path's end that counts as the goal [m]."
    )
    goal: GoalConfig = Field(default_factory=drive_through_goal, description=ROAD_GOAL_DESCRIPTION)
    record_path: FilePath | None = Field(
        None,
        description="Write an offscreen rendering of the episode here (.gif or .mp4; relative "
        "to the working directory): the initial frame, then one every `stride` ticks, played "
        "at the speed of simulated time.",
    )
    record_fps: float | None = Field(
        None,
        gt=0,
        le=120,
        description="Highest frame rate of the recording: every k-th tick is kept, the smallest "
        "k with 1/(k·dt) at most this [1/s]; None keeps every tick.",
    )

    control_period_field: ClassVar[str] = "env.frequency_hz"

    @property
    def control_period_s(self) -> float:
        """One simulation step of the environment [s]."""
        return 1.0 / self.env.control_frequency_hz

    def top_speed(self) -> tuple[str, float]:
        """The ego's top speed [m/s]."""
        return "vehicle.max_speed_mps", self.vehicle.max_speed_mps

    def describe(self) -> str:
        """highway-env's id and its family's first docstring line."""
        return f"highway-env {self.env.id}: {doc_sentence(type(self.env))}"

    @field_validator("env", mode="before")
    @classmethod
    def _bare_id(cls, value: object) -> object:
        """A bare id stands for {"id": ...}."""
        return {"id": value} if isinstance(value, str) else value

    @field_validator("record_path")
    @classmethod
    def _record_suffix(cls, value: FilePath | None) -> FilePath | None:
        if value is not None and value.suffix.lower() not in RECORD_SUFFIXES:
            raise ValueError(
                f"{str(value)!r} has suffix {value.suffix!r}; allowed: {', '.join(RECORD_SUFFIXES)}"
            )
        return value

    def cruise_speed_mps(self) -> float | None:
        """`road_speed_mps` if set, else the speed limit highway-env gives the lane the ego
        starts in (the environment is built once, seed 0), at most `vehicle.max_speed_mps`
        [m/s]; None if it gives none."""
        if self.road_speed_mps is not None:
            return self.road_speed_mps
        from localmotion.backends.highway.environment import start_speed_limit_mps

        return start_speed_limit_mps(self)

    @property
    def stepping_mode(self) -> Literal["env", "road"]:
        """The stepping mode in force (`stepping`, or the environment's first allowed one)."""
        return self.stepping or self.env.stepping_modes[0]

    @model_validator(mode="after")
    def _consistent(self) -> HighwayScenario:
        top_mps = self.vehicle.max_speed_mps
        for name in ("initial_speed_mps", "road_speed_mps"):
            speed_mps = getattr(self, name)
            if speed_mps is not None and speed_mps > top_mps:
                raise ValueError(
                    f"{name}: {speed_mps} m/s is above the vehicle's maximum "
                    f"vehicle.max_speed_mps = {top_mps} m/s"
                )
        allowed = self.env.stepping_modes
        if self.stepping is not None and self.stepping not in allowed:
            raise ValueError(
                f"stepping: {self.stepping!r} is not possible for {self.env.id}; allowed: "
                f"{', '.join(allowed)}"
            )
        return self
