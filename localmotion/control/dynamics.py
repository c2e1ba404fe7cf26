"""Dynamic vehicle models: CommonRoad's single-track models, integrated with RK4 sub-steps.

`commonroad-vehicle-models` (package `vehiclemodels`, the `dynamics` extra) states the
right-hand sides: the kinematic single-track model (`vehicle_dynamics_ks`, about the rear
axle) and the single-track model with linear tyres (`vehicle_dynamics_st`, about the centre of
mass; kinematic below 0.1 m/s). Their inputs are the steering rate and the longitudinal
acceleration. Each control period holds both constant: the rate that brings the wheels to the
angle the kinematic bicycle would reach (`steer_towards`, so the angle and rate limits are the
same), and the acceleration that brings the speed to the limited command (`next_speed`).
The period is integrated with classic fourth-order Runge–Kutta in equal sub-steps of at most
`substep_s`; below a few m/s the tyre dynamics are stiff (their fastest rate grows as 1/v),
and the sub-steps shrink so that rate × sub-step stays under 2 (RK4 is stable to 2.78).

The controller sees the rear-axle pose, as every controller here assumes, and the longitudinal
speed (the same at every point of the body; `single_track`'s own speed state is along the
velocity of the centre of mass, v = v_x / cos β), with the yaw rate and the side slip β.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import lru_cache
from types import SimpleNamespace
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from localmotion.control.types import Command, VehicleSpec, VehicleState
from localmotion.control.vehicle import VehicleConfigBase, steer_towards
from localmotion.errors import import_extra
from localmotion.geometry import Pose2D, wrap_angle

EXTRA = "dynamics"  # the localmotion extra that installs vehiclemodels
GRAVITY_MPS2 = 9.81  # as vehiclemodels' own equations take it
CARS = {"ford_escort": 1, "bmw_320i": 2, "vw_vanagon": 3, "semi_trailer_truck": 4}
CarName = Literal["ford_escort", "bmw_320i", "vw_vanagon", "semi_trailer_truck"]
RK4_STABLE_STEP = 2.0  # largest rate × sub-step taken (RK4's real stability bound is 2.785)

Derivative = Callable[[Sequence[float], Sequence[float], Any], list[float]]


class CarParameters(BaseModel):
    """A car's parameters in CommonRoad's model (its symbols in brackets)."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    front_axle_m: float = Field(gt=0, description="Centre of mass to front axle (a) [m].")
    rear_axle_m: float = Field(gt=0, description="Centre of mass to rear axle (b) [m].")
    mass_kg: float | None = Field(None, gt=0, description="Mass (m) [kg]; needed with tyres.")
    yaw_inertia_kgm2: float | None = Field(
        None, gt=0, description="Yaw moment of inertia (I_z) [kg m²]; needed with tyres."
    )
    cg_height_m: float | None = Field(
        None, ge=0, description="Height of the centre of mass (h_s) [m]; needed with tyres."
    )
    friction: float = Field(1.0489, gt=0, description="Tyre-road friction coefficient (p_dy1).")
    cornering_stiffness_1prad: float = Field(
        20.898,
        gt=0,
        description="Lateral force per unit of normal load and friction, per rad of tyre slip "
        "(C_S = -p_ky1/p_dy1), front and rear [1/rad].",
    )
    max_steer_rad: float = Field(gt=0, lt=math.pi / 2, description="Steering limit [rad].")
    max_steer_rate_radps: float = Field(gt=0, description="Steering-rate limit [rad/s].")
    max_accel_mps2: float = Field(gt=0, description="Acceleration and braking limit (a_max).")
    switching_speed_mps: float = Field(
        gt=0, description="Above it the acceleration limit falls as a_max·v_switch/v [m/s]."
    )
    max_speed_mps: float = Field(gt=0, description="Top speed (v_max) [m/s].")
    max_reverse_speed_mps: float = Field(ge=0, description="Top reverse speed (−v_min) [m/s].")

    @property
    def wheelbase_m(self) -> float:
        """Axle-to-axle distance [m]."""
        return self.front_axle_m + self.rear_axle_m


@lru_cache(maxsize=len(CARS))
def car_parameters(name: str) -> CarParameters:
    """The parameter set `name` of CommonRoad's vehicles (`parameters_vehicle1..4`)."""
    params = import_extra("vehiclemodels.vehicle_parameters", f"vehicle '{name}'", EXTRA)
    p = params.setup_vehicle_parameters(vehicle_id=CARS[name])
    return CarParameters(
        front_axle_m=p.a,
        rear_axle_m=p.b,
        mass_kg=p.m,
        yaw_inertia_kgm2=p.I_z,
        cg_height_m=p.h_s,
        friction=p.tire.p_dy1,
        cornering_stiffness_1prad=-p.tire.p_ky1 / p.tire.p_dy1,
        max_steer_rad=p.steering.max,
        max_steer_rate_radps=p.steering.v_max,
        max_accel_mps2=p.longitudinal.a_max,
        switching_speed_mps=p.longitudinal.v_switch,
        max_speed_mps=p.longitudinal.v_max,
        max_reverse_speed_mps=-p.longitudinal.v_min,
    )


@dataclass(frozen=True, slots=True)
class SteeringBounds:
    """The steering limits in force (the config's, or the car's where the config sets none)."""

    max_curvature_1pm: float  # [1/m]
    max_steer_rad: float  # [rad]
    max_steer_rate_radps: float  # [rad/s]


@dataclass(frozen=True)
class Plant:
    """A configured model ready to step: its right-hand side, parameters and limits."""

    derivative: Derivative  # vehiclemodels' f(x, u, p)
    params: SimpleNamespace  # p, with the limits in force
    car: CarParameters
    steering: SteeringBounds
    stiff_rate_mps: float  # the tyre dynamics' fastest rate × speed (0: not stiff) [m/s²]


class _SingleTrackBase(VehicleConfigBase):
    parameters: CarName | CarParameters = Field(
        "bmw_320i",
        description="A CommonRoad car (ford_escort, bmw_320i, vw_vanagon, semi_trailer_truck) "
        "or its parameters in full.",
    )
    max_speed_mps: float = Field(30.0, gt=0, description="Top forward speed [m/s].")
    max_accel_mps2: float = Field(3.0, gt=0, description="Acceleration limit [m/s²].")
    max_decel_mps2: float = Field(6.0, gt=0, description="Braking limit (positive) [m/s²].")
    max_steer_rad: float | None = Field(
        None, gt=0, lt=math.pi / 2, description="Steering limit |δ| [rad]; default: the car's."
    )
    max_steer_rate_radps: float | None = Field(
        None, gt=0, description="Steering-rate limit |dδ/dt| [rad/s]; default: the car's."
    )
    substep_s: float = Field(
        0.02, gt=0, le=0.1, description="Longest RK4 sub-step within a control period [s]."
    )

    @property
    def car(self) -> CarParameters:
        """The car's parameters."""
        p = self.parameters
        return car_parameters(p) if isinstance(p, str) else p

    @property
    def batchable(self) -> bool:
        """The batched and compiled engines state kinematic models only."""
        return False

    @model_validator(mode="after")
    def _within_the_car(self) -> _SingleTrackBase:
        car = self.car
        checks = (
            ("max_speed_mps", self.max_speed_mps, car.max_speed_mps, "m/s"),
            ("max_reverse_speed_mps", self.max_reverse_speed_mps, car.max_reverse_speed_mps, "m/s"),
            ("max_accel_mps2", self.max_accel_mps2, car.max_accel_mps2, "m/s²"),
            ("max_decel_mps2", self.max_decel_mps2, car.max_accel_mps2, "m/s²"),
            ("max_steer_rad", self.max_steer_rad, car.max_steer_rad, "rad"),
            ("max_steer_rate_radps", self.max_steer_rate_radps, car.max_steer_rate_radps, "rad/s"),
        )
        for name, value, limit, unit in checks:
            if value is not None and value > limit:
                raise ValueError(
                    f"{name}: {value:g} {unit} is beyond the car's limit ({limit:g} {unit}); "
                    f"allowed: up to {limit:g}"
                )
        return self

    def spec(self) -> VehicleSpec:
        """What controllers are told: a bicycle with the car's wheelbase, posed at its rear axle."""
        wheelbase = self.car.wheelbase_m
        return VehicleSpec(
            "bicycle",
            wheelbase,
            self.max_speed_mps,
            min(self.max_curvature_1pm, math.tan(plant(self).steering.max_steer_rad) / wheelbase),
            self.max_accel_mps2,
            self.max_decel_mps2,
        )

    def step(self, state: VehicleState, command: Command, dt_s: float) -> VehicleState:
        """Advance `dt_s`: the steering rate and acceleration of the limited command, held over
        the period, integrated with RK4 sub-steps."""
        model = plant(self)
        car = model.car
        steer = steer_towards(model.steering, car.wheelbase_m, state, command, dt_s)
        # The limits act on the longitudinal speed; the model's speed is along its velocity.
        x = self._to_model(state, car)
        speed = self._model_speed(self.next_speed(state, command, dt_s), state.slip_rad)
        inputs = ((steer - state.steer_rad) / dt_s, (speed - x[3]) / dt_s)
        count = substeps(dt_s, self.substep_s, model.stiff_rate_mps, x[3])
        x = rk4(model.derivative, x, inputs, model.params, dt_s, count)
        return self._from_model(x, car, state.time_s + dt_s)

    def _to_model(self, state: VehicleState, car: CarParameters) -> list[float]:
        raise NotImplementedError

    def _model_speed(self, longitudinal_mps: float, slip_rad: float) -> float:
        """The model's speed state for a longitudinal speed [m/s]."""
        return longitudinal_mps

    def _from_model(self, x: Sequence[float], car: CarParameters, time_s: float) -> VehicleState:
        raise NotImplementedError


class KinematicSingleTrackConfig(_SingleTrackBase):
    """CommonRoad's kinematic single-track model (about the rear axle, no tyre slip)."""

    type: Literal["kinematic_single_track"] = "kinematic_single_track"

    def _to_model(self, state: VehicleState, car: CarParameters) -> list[float]:
        pose = state.pose
        return [pose.x_m, pose.y_m, state.steer_rad, state.speed_mps, pose.yaw_rad]

    def _from_model(self, x: Sequence[float], car: CarParameters, time_s: float) -> VehicleState:
        x_m, y_m, steer, speed, yaw = x
        yaw_rate = speed * math.tan(steer) / car.wheelbase_m
        slip = math.atan(car.rear_axle_m * math.tan(steer) / car.wheelbase_m)
        return VehicleState(Pose2D(x_m, y_m, wrap_angle(yaw)), speed, time_s, steer, yaw_rate, slip)


class SingleTrackConfig(_SingleTrackBase):
    """CommonRoad's single-track model with linear tyres (slip, yaw inertia, load transfer)."""

    type: Literal["single_track"] = "single_track"

    @model_validator(mode="after")
    def _has_tyres(self) -> SingleTrackConfig:
        car = self.car
        if None in (car.mass_kg, car.yaw_inertia_kgm2, car.cg_height_m):
            raise ValueError(
                f"parameters: {self.parameters if isinstance(self.parameters, str) else 'this car'}"
                " has no mass_kg, yaw_inertia_kgm2 or cg_height_m; the single-track model needs "
                "all three (kinematic_single_track does not)"
            )
        if self.max_reverse_speed_mps:
            raise ValueError(
                f"max_reverse_speed_mps: {self.max_reverse_speed_mps:g}; the single-track model "
                "with tyres drives forwards only: allowed: 0 (kinematic_single_track reverses)"
            )
        return self

    def _model_speed(self, longitudinal_mps: float, slip_rad: float) -> float:
        """The speed along the centre of mass's velocity [m/s]: v = v_x / cos β."""
        return longitudinal_mps / math.cos(slip_rad)

    def _to_model(self, state: VehicleState, car: CarParameters) -> list[float]:
        pose = state.pose
        b = car.rear_axle_m
        return [
            pose.x_m + b * math.cos(pose.yaw_rad),
            pose.y_m + b * math.sin(pose.yaw_rad),
            state.steer_rad,
            self._model_speed(state.speed_mps, state.slip_rad),
            pose.yaw_rad,
            state.yaw_rate_radps,
            state.slip_rad,
        ]

    def _from_model(self, x: Sequence[float], car: CarParameters, time_s: float) -> VehicleState:
        x_m, y_m, steer, speed, yaw, yaw_rate, slip = x
        b = car.rear_axle_m
        pose = Pose2D(x_m - b * math.cos(yaw), y_m - b * math.sin(yaw), wrap_angle(yaw))
        return VehicleState(pose, speed * math.cos(slip), time_s, steer, yaw_rate, slip)


DynamicConfig = KinematicSingleTrackConfig | SingleTrackConfig


def rk4(
    f: Derivative, x: list[float], u: Sequence[float], p: Any, dt_s: float, count: int
) -> list[float]:
    """`x` after `dt_s` of x' = f(x, u, p) with `u` held: `count` classic RK4 steps."""
    h = dt_s / count
    for _ in range(count):
        k1 = f(x, u, p)
        k2 = f([xi + 0.5 * h * k for xi, k in zip(x, k1, strict=True)], u, p)
        k3 = f([xi + 0.5 * h * k for xi, k in zip(x, k2, strict=True)], u, p)
        k4 = f([xi + h * k for xi, k in zip(x, k3, strict=True)], u, p)
        x = [
            xi + h / 6.0 * (a + 2.0 * b + 2.0 * c + d)
            for xi, a, b, c, d in zip(x, k1, k2, k3, k4, strict=True)
        ]
    return x


def substeps(dt_s: float, substep_s: float, stiff_rate_mps: float, speed_mps: float) -> int:
    """Sub-steps for one period: of at most `substep_s`, and short enough for the tyres'
    fastest rate (`stiff_rate_mps` / |v|) where the model is dynamic (|v| ≥ 0.1 m/s)."""
    count = math.ceil(dt_s / substep_s - 1e-9)
    if stiff_rate_mps and abs(speed_mps) >= 0.05:
        count = max(count, math.ceil(dt_s * stiff_rate_mps / abs(speed_mps) / RK4_STABLE_STEP))
    return count


_PLANTS: dict[int, tuple[DynamicConfig, Plant]] = {}  # by id, the config kept alive with it
MAX_PLANTS = 256


def plant(config: DynamicConfig) -> Plant:
    """The configured model, made once per config object (a frozen config always makes the
    same one; looked up by identity, which costs far less than hashing it every step)."""
    entry = _PLANTS.get(id(config))
    if entry is not None and entry[0] is config:
        return entry[1]
    if len(_PLANTS) >= MAX_PLANTS:
        _PLANTS.clear()
    made = _make_plant(config)
    _PLANTS[id(config)] = (config, made)
    return made


def _make_plant(config: DynamicConfig) -> Plant:
    """vehiclemodels' right-hand side and its parameters, with the config's limits in force."""
    car = config.car
    steering = SteeringBounds(
        config.max_curvature_1pm,
        config.max_steer_rad or car.max_steer_rad,
        config.max_steer_rate_radps or car.max_steer_rate_radps,
    )
    params = SimpleNamespace(
        a=car.front_axle_m,
        b=car.rear_axle_m,
        m=car.mass_kg,
        I_z=car.yaw_inertia_kgm2,
        h_s=car.cg_height_m,
        tire=SimpleNamespace(
            p_dy1=car.friction, p_ky1=-car.cornering_stiffness_1prad * car.friction
        ),
        steering=SimpleNamespace(
            min=-steering.max_steer_rad,
            max=steering.max_steer_rad,
            v_min=-steering.max_steer_rate_radps,
            v_max=steering.max_steer_rate_radps,
        ),
        longitudinal=SimpleNamespace(
            a_max=max(config.max_accel_mps2, config.max_decel_mps2),
            v_switch=car.switching_speed_mps,
            v_min=-config.max_reverse_speed_mps,
            v_max=config.max_speed_mps,
        ),
    )
    if isinstance(config, SingleTrackConfig):
        module = import_extra("vehiclemodels.vehicle_dynamics_st", "the single_track model", EXTRA)
        return Plant(module.vehicle_dynamics_st, params, car, steering, _stiff_rate(config))
    module = import_extra("vehiclemodels.vehicle_dynamics_ks", "kinematic_single_track", EXTRA)
    return Plant(module.vehicle_dynamics_ks, params, car, steering, 0.0)


def _stiff_rate(config: SingleTrackConfig) -> float:
    """A bound on the fastest rate × speed of the single-track tyre dynamics [m/s²]: the
    larger diagonal term of their linearisation in (yaw rate, slip), plus the coupling term,
    at the largest acceleration's load transfer."""
    car = config.car
    assert car.mass_kg and car.yaw_inertia_kgm2 and car.cg_height_m is not None
    lf, lr, length = car.front_axle_m, car.rear_axle_m, car.wheelbase_m
    m, inertia = car.mass_kg, car.yaw_inertia_kgm2
    transfer = max(config.max_accel_mps2, config.max_decel_mps2) * car.cg_height_m
    load_f, load_r = GRAVITY_MPS2 * lr + transfer, GRAVITY_MPS2 * lf + transfer
    mu_c = car.friction * car.cornering_stiffness_1prad
    yaw_term = mu_c * m * (lf * lf * load_f + lr * lr * load_r) / (inertia * length)
    slip_term = mu_c * (load_f + load_r) / length
    return max(yaw_term, slip_term) + mu_c * transfer * math.sqrt(m / inertia)
