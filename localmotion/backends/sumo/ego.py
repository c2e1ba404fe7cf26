"""The ego in SUMO: added on its route (or taken over from the routes files), placed where the
kinematic bicycle puts it, and its true speed reported to the other drivers."""

from __future__ import annotations

import math
from types import ModuleType
from typing import Any

from localmotion.backends.sumo.errors import SumoInputError, SumoStartError
from localmotion.backends.sumo.inputs import ego_names
from localmotion.backends.sumo.network import Reference, build_reference
from localmotion.backends.sumo.scenario import SumoScenario
from localmotion.control import VehicleState
from localmotion.geometry import Pose2D, wrap_angle

MAX_INSERT_WAIT_S = 60.0  # how long an added ego may wait for room to be inserted [s]


class Ego:
    """The ego vehicle of one SUMO simulation, as the backend moves and reads it."""

    def __init__(self, sim: ModuleType, scenario: SumoScenario) -> None:
        self.sim = sim
        self.scenario = scenario
        self.id = scenario.ego_vehicle_id
        self.min_gap_m = 0.0  # SUMO's minGap of the ego, added back to its leader gaps [m]
        self._errors = (sim.TraCIException, sim.FatalTraCIError)

    def add(self, ref: Reference) -> None:
        """Add the ego on the scenario's route and wait until SUMO has inserted it."""
        sim, sc = self.sim, self.scenario
        assert sc.route_edges is not None
        if sc.depart_time_s > 0:
            sim.simulationStep(sc.depart_time_s)
        type_id = route_id = ego_names(self.id)
        self._add_type(type_id)
        depart_pos = sc.depart_pos_m if sc.depart_pos_m is not None else sc.ego.length_m + 1.0
        try:
            sim.route.add(route_id, list(sc.route_edges))
            sim.vehicle.add(
                self.id,
                route_id,
                typeID=type_id,
                depart="now",
                departLane=str(ref.first_lane_index),
                departPos=f"{depart_pos}",
                departSpeed=f"{sc.depart_speed_mps}",
            )
        except self._errors as exc:
            raise SumoStartError(f"SUMO refused the ego {self.id!r}: {_one_line(exc)}") from None
        self._wait_until_inserted(depart_pos)
        self._control()

    def _add_type(self, type_id: str) -> None:
        sim, ego = self.sim, self.scenario.ego
        sim.vehicletype.copy("DEFAULT_VEHTYPE", type_id)
        sim.vehicletype.setLength(type_id, ego.length_m)
        sim.vehicletype.setWidth(type_id, ego.width_m)
        sim.vehicletype.setMaxSpeed(type_id, ego.max_speed_mps)
        sim.vehicletype.setAccel(type_id, ego.max_accel_mps2)
        sim.vehicletype.setDecel(type_id, self.scenario.driver.comfort_decel_mps2)
        sim.vehicletype.setEmergencyDecel(type_id, ego.max_decel_mps2)
        sim.vehicletype.setColor(type_id, tuple(int(c) for c in ego.color.split(",")))

    def _wait_until_inserted(self, depart_pos_m: float) -> None:
        sim = self.sim
        deadline = sim.simulation.getTime() + MAX_INSERT_WAIT_S
        self._step()
        while self.id not in sim.vehicle.getIDList():
            if sim.simulation.getTime() >= deadline:
                raise SumoInputError(
                    "depart_pos_m",
                    depart_pos_m,
                    f"left no room to insert the ego within {MAX_INSERT_WAIT_S:.0f} s",
                    "choose a free spot or an earlier depart_time_s",
                )
            self._step()

    def take_over(self, net: Any, trim_m: float) -> Reference:
        """Wait for the routes files' vehicle `ego_id` to depart, then take control of it."""
        sim, sc = self.sim, self.scenario
        while self.id not in sim.vehicle.getIDList():
            if sim.simulation.getTime() >= sc.time_limit_s:
                raise SumoInputError(
                    "ego_id",
                    self.id,
                    f"did not depart within the time limit ({sc.time_limit_s:.0f} s)",
                    "raise time_limit_s or pick a vehicle that departs earlier",
                )
            self._step()
        route = sim.vehicle.getRoute(self.id)[sim.vehicle.getRouteIndex(self.id) :]
        lane = sim.vehicle.getLaneIndex(self.id)
        ref = build_reference(net, route, lane, trim_m, "ego_id", sc.ego.turning())
        sim.vehicle.setLength(self.id, sc.ego.length_m)
        sim.vehicle.setWidth(self.id, sc.ego.width_m)
        self._control()
        return ref

    def _step(self) -> None:
        """One SUMO step before the episode starts; SUMO's complaints become one line."""
        try:
            self.sim.simulationStep()
        except self._errors as exc:
            reason = _one_line(exc)
            if repr(self.id) in reason:  # e.g. "Vehicle 'me' has no valid route"
                raise SumoInputError(
                    "ego_id",
                    self.id,
                    f"cannot start: SUMO says {reason!r}",
                    "give it a route SUMO can drive (its trip's from/to edges must connect)",
                ) from None
            raise SumoStartError(f"SUMO stopped before the ego could start: {reason}") from None

    def _control(self) -> None:
        """Take the ego over; whoever drives it, with the driver's `impatience` and at the
        lanes' limits times its `speed_limit_factor`: SUMO draws each vehicle's own speed
        factor at insertion from its type's mean and spread (`speedDev` 0.1 for SUMO's
        default type), so SUMO's driver would otherwise keep to a limit up to a fifth above
        the lanes' (`getAllowedSpeed`)."""
        sim = self.sim
        self.min_gap_m = sim.vehicle.getMinGap(self.id)
        sim.vehicle.setSpeedFactor(self.id, self.scenario.driver.speed_limit_factor)
        sim.vehicle.setImpatience(self.id, self.scenario.driver.impatience)
        if self.scenario.ego_driver == "controller":
            sim.vehicle.setSpeedMode(self.id, 0)
            sim.vehicle.setLaneChangeMode(self.id, 0)

    def read_state(self, t0_s: float) -> VehicleState:
        """The ego's rear-axle state from SUMO's front-bumper position and angle."""
        sim = self.sim
        fx, fy = sim.vehicle.getPosition(self.id)
        yaw = math.radians(90.0 - sim.vehicle.getAngle(self.id))
        back = self.scenario.ego.bumper_ahead_m
        pose = Pose2D(fx - back * math.cos(yaw), fy - back * math.sin(yaw), wrap_angle(yaw))
        return VehicleState(pose, sim.vehicle.getSpeed(self.id), sim.simulation.getTime() - t0_s)

    def place(self, state: VehicleState) -> bool:
        """Put the front bumper where `state`'s rear axle implies (applies at the next step);
        False when SUMO no longer has the ego."""
        fx, fy = state.pose.to_world(self.scenario.ego.bumper_ahead_m, 0.0)
        angle_deg = (90.0 - math.degrees(state.pose.yaw_rad)) % 360.0
        try:  # keepRoute 3: on its own route's lanes (SUMO keeps the route), at exactly x, y
            self.sim.vehicle.moveToXY(self.id, "", -1, fx, fy, angle_deg, keepRoute=3)
        except self.sim.TraCIException:
            return False
        return True

    def report_speed(self, speed_mps: float, accel_mps2: float) -> None:
        """Tell SUMO the ego's true speed (during a step it set the bumper's displacement / dt);
        other drivers plan the next step with it."""
        self.sim.vehicle.setPreviousSpeed(self.id, speed_mps, accel_mps2)


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split()).rstrip(".")
    return text or type(exc).__name__
