"""The `sumo` backend: a controller drives the ego vehicle of a SUMO simulation, in traffic.

Each step: the driver law (`driver.py`) bounds the controller's speed by the leader, red lights
and the lanes' limits; the kinematic bicycle moves the rear axle; the front bumper (SUMO's
reference point) is placed with `moveToXY(..., keepRoute=2)` and the speed reported with
`setPreviousSpeed` after each step (SUMO's own figure would be the bumper's displacement / dt),
so other drivers react to the ego's true speed.

Observation extras, per tick: `lane_offset_m` (SUMO's lateral offset of the ego from the centre
of the lane it is mapped to, + left; NaN off every lane), `leader_gap_m` and
`leader_speed_mps` (bumper-to-bumper gap to SUMO's leader and its speed; NaN without one),
`tls_distance_m` (to the next traffic light's stop line), `tls_stop` (1 when that light is a
stop line now), `allowed_speed_mps` (the lanes' limits ahead, braked for comfortably).
Events: `collision`, `teleport`, `removed`, `arrived`, `off_lane`, `goal`.

libsumo runs one simulation per process, so only one `SumoBackend` may be open at a time.
"""

from __future__ import annotations

import contextlib
import math
import os
import subprocess
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path as FilePath
from types import MappingProxyType, ModuleType
from typing import Any, ClassVar

from localmotion.backends.sumo.errors import SumoInputError, import_sumo
from localmotion.backends.sumo.inputs import Inputs, prepare, reference_trim_m
from localmotion.backends.sumo.network import Reference, build_reference
from localmotion.backends.sumo.scenario import EgoConfig, SumoOptions, SumoScenario
from localmotion.backends.sumo.scene import net_scenery, vehicle_boxes
from localmotion.control import BicycleConfig, Command, VehicleSpec, VehicleState
from localmotion.errors import SimulatorError
from localmotion.geometry import Pose2D, ProgressTracker, wrap_angle
from localmotion.interfaces import (
    NO_SURROUNDINGS,
    Leader,
    Observation,
    ScenarioConfig,
    Status,
    StopPoint,
    StopReason,
    Surroundings,
)
from localmotion.interfaces.scene import Scenery, VehicleBox

TRACI_RETRIES = 10  # seconds traci waits for SUMO to accept its connection
MAX_INSERT_WAIT_S = 60.0  # how long an added ego may wait for room to be inserted [s]
_open_backend: SumoBackend | None = None  # the one simulation of this process


class SumoStartError(SimulatorError):
    """SUMO refused the scenario's files or options (the message holds SUMO's own error)."""


def _sumo_binary(gui: bool) -> str:
    name = "sumo-gui" if gui else "sumo"
    with contextlib.suppress(ImportError):
        import sumo  # the eclipse-sumo wheel

        candidate = FilePath(sumo.SUMO_HOME) / "bin" / name
        if candidate.exists():
            return str(candidate)
    return str(import_sumo("sumolib").checkBinary(name))


class SumoBackend:
    """SUMO co-simulation: the ego follows the controller, everyone else follows SUMO."""

    Scenario: ClassVar[type[SumoScenario]] = SumoScenario
    runs_in_own_process: ClassVar[bool] = True  # libsumo: one simulation per process
    extra: ClassVar[str] = "sumo"
    requires: ClassVar[tuple[str, ...]] = ("sumolib", "libsumo")
    length_extras: ClassVar[tuple[str, ...]] = ("lane_offset_m",)

    def __init__(self) -> None:
        self._scenario: SumoScenario | None = None
        self._sim: ModuleType | None = None
        self._error: type[Exception] = Exception
        self._ref: Reference | None = None
        self._model: BicycleConfig = EgoConfig().bicycle()
        self._state: VehicleState | None = None
        self._tracker: ProgressTracker | None = None
        self._t0_s = 0.0
        self._off_lane_s = 0.0
        self._min_gap_m = 0.0
        self._net: Any = None  # sumolib network of the last episode (for `scenery`)

    # --- Backend protocol -------------------------------------------------------------------

    @property
    def vehicle(self) -> VehicleSpec:
        """The ego as controllers see it (kinematic bicycle with the ego's limits)."""
        return self._model.spec()

    @property
    def dt_s(self) -> float:
        """Control period = SUMO's step length [s]."""
        return (self._scenario.sumo if self._scenario else SumoOptions()).step_length_s

    @property
    def _sc(self) -> SumoScenario:
        if self._scenario is None:
            raise RuntimeError("SumoBackend: call reset() first")
        return self._scenario

    @property
    def simulation(self) -> ModuleType:
        """The running libsumo/traci module (to inspect or change the simulation)."""
        if self._sim is None:
            raise RuntimeError("SumoBackend: no simulation is running; call reset() first")
        return self._sim

    @property
    def reference(self) -> Reference:
        """The reference path of the current episode and the speed limits along it."""
        if self._ref is None:
            raise RuntimeError("SumoBackend: call reset() first")
        return self._ref

    def reset(self, scenario: ScenarioConfig, seed: int) -> Observation:
        """Start SUMO on the scenario, insert (or wait for) the ego and take control of it."""
        if not isinstance(scenario, SumoScenario):
            raise TypeError(f"SumoBackend needs a SumoScenario, got {type(scenario).__name__}")
        self.close()
        global _open_backend
        if _open_backend is not None:
            raise RuntimeError(
                "libsumo runs one simulation per process and another SumoBackend is open; "
                "close it first or run episodes in separate processes"
            )
        self._scenario = scenario
        self._model = scenario.ego.bicycle()
        prepared = prepare(scenario)
        self._net = prepared.net
        self._ref = prepared.reference
        self._start(prepared.inputs, seed)
        _open_backend = self
        try:
            if scenario.adds_ego:
                self._add_ego()
            else:
                self._ref = self._take_over(prepared.net, reference_trim_m(scenario))
            return self._first_observation()
        except BaseException:
            self.close()
            raise

    def step(self, command: Command) -> Observation:
        """Drive the ego for one SUMO step."""
        sim, state, ref = self._sim, self._state, self._ref
        if sim is None or state is None or ref is None or self._tracker is None:
            raise RuntimeError("SumoBackend.step() before reset()")
        sc = self._sc
        ego = sc.ego_vehicle_id
        progress = self._tracker.last
        assert progress is not None
        extras: dict[str, float] = {}
        old_speed_mps = state.speed_mps
        if sc.ego_driver == "controller":
            moved = self._model.step(state, command, self.dt_s)
            fx, fy = moved.pose.to_world(sc.ego.bumper_ahead_m, 0.0)
            angle_deg = (90.0 - math.degrees(moved.pose.yaw_rad)) % 360.0
            try:
                sim.vehicle.moveToXY(ego, "", -1, fx, fy, angle_deg, keepRoute=2)
            except self._error:  # removed by someone else since the last step
                return self._without_ego({"removed"}, state)
            state = moved
        sim.simulationStep()
        events: set[str] = set()
        status: Status | None = None
        if ego in sim.simulation.getStartingTeleportIDList():
            events.add("teleport")
            status = Status.REMOVED
        for collision in sim.simulation.getCollisions():
            if ego in (collision.collider, collision.victim):
                events.add("collision")
                status = Status.COLLISION
        try:
            lane_id = sim.vehicle.getLaneID(ego)
            if sc.ego_driver == "sumo":
                state = self._read_state()
            else:
                # After the step: during it SUMO set the speed to the bumper's displacement / dt;
                # other drivers plan the next step with the speed set here.
                sim.vehicle.setPreviousSpeed(
                    ego, state.speed_mps, (state.speed_mps - old_speed_mps) / self.dt_s
                )
                state = VehicleState(
                    state.pose,
                    state.speed_mps,
                    sim.simulation.getTime() - self._t0_s,
                    state.steer_rad,
                    state.yaw_rate_radps,
                )
            offset = sim.vehicle.getLateralLanePosition(ego) if lane_id else math.nan
        except self._error:  # gone during the step: arrived, teleported away, removed
            if ego in sim.simulation.getArrivedIDList():
                return self._without_ego(events | {"arrived"}, state, status or Status.GOAL)
            return self._without_ego(events | {"removed"}, state, status)
        self._state = state
        if not lane_id:
            events.add("off_lane")
            self._off_lane_s += self.dt_s
            if self._off_lane_s > sc.max_off_lane_s and status is None:
                status = Status.OFF_ROAD
        else:
            self._off_lane_s = 0.0
        extras["lane_offset_m"] = offset
        progress = self._tracker.update(state.pose.x_m, state.pose.y_m)
        if status is None and progress.s_m >= ref.path.length_m - sc.goal_tolerance_m:
            events.add("goal")
            status = Status.GOAL
        return self._observation(events, status, extras)

    def _without_ego(
        self, events: set[str], state: VehicleState, status: Status | None = None
    ) -> Observation:
        """The last observation once SUMO no longer has the ego: goal if it got there."""
        assert self._tracker is not None
        self._state = VehicleState(
            state.pose, state.speed_mps, self.simulation.simulation.getTime() - self._t0_s
        )
        progress = self._tracker.update(state.pose.x_m, state.pose.y_m)
        done = progress.s_m >= self.reference.path.length_m - self._sc.goal_tolerance_m
        if status is None:
            status = Status.GOAL if done else Status.REMOVED
        return self._observation(events, status, {"lane_offset_m": math.nan})

    def scenery(self) -> Scenery:
        """The network's lanes and junctions around the last episode's route (sumolib)."""
        if self._net is None or self._ref is None:
            raise RuntimeError("SumoBackend: call reset() first")
        return net_scenery(self._net, self._ref.path)

    def vehicles(self) -> tuple[VehicleBox, ...]:
        """Every vehicle in the simulation now, the ego flagged."""
        return vehicle_boxes(self.simulation, self._sc.ego_vehicle_id)

    def close(self) -> None:
        """Close SUMO (safe to call more than once, and after errors)."""
        global _open_backend
        sim, self._sim = self._sim, None
        if sim is not None:
            with contextlib.suppress(Exception):
                sim.close()
        if _open_backend is self:
            _open_backend = None

    # --- internals --------------------------------------------------------------------------

    def _start(self, inputs: Inputs, seed: int) -> None:
        sc = self._sc
        options = sc.sumo
        if sc.gui and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
            raise SumoInputError(
                "gui",
                True,
                "needs a display, and none is set (DISPLAY)",
                "run without --gui, or where a display exists",
            )
        module = import_sumo("traci" if sc.uses_traci else "libsumo")
        self._error = module.TraCIException
        with tempfile.TemporaryDirectory(prefix="localmotion-sumo-") as tmp:
            error_log = os.path.join(tmp, "errors.txt")
            cmd = [_sumo_binary(sc.gui)]
            cmd += ["-c", str(inputs.sumocfg)] if inputs.sumocfg else []
            cmd += ["--net-file", str(inputs.net_file)]
            if inputs.routes_files:
                cmd += ["--route-files", ",".join(map(str, inputs.routes_files))]
            if inputs.additional_files:
                cmd += ["--additional-files", ",".join(map(str, inputs.additional_files))]
            cmd += [
                "--step-length",
                f"{options.step_length_s}",
                "--seed",
                str(options.seed if options.seed is not None else seed),
                "--collision.action",
                "warn",
                "--collision.check-junctions",
                "true",
                "--no-step-log",
                "true",
                "--error-log",
                error_log,
                *([] if options.warnings else ["--no-warnings", "true"]),
                *options.extra_args,
            ]
            # traci retries its connection for a minute if SUMO quits: check the options first.
            probe = list(cmd)  # without the GUI's own options, which plain sumo refuses
            refused = _diagnose(probe, tmp) if sc.uses_traci else ""
            if sc.gui:
                cmd += ["--start", "true", "--quit-on-end", "true"]
            try:
                if refused:
                    raise RuntimeError(refused)
                if sc.uses_traci:
                    module.start(cmd, numRetries=TRACI_RETRIES, stdout=subprocess.DEVNULL)
                else:
                    with _stderr_to(os.path.join(tmp, "stderr.txt")):
                        module.start(cmd)
            except Exception as exc:
                with contextlib.suppress(Exception):
                    module.close()
                reason = refused or (
                    _first_error(error_log)
                    or _first_error(os.path.join(tmp, "stderr.txt"))
                    or _diagnose(probe, tmp)
                    or str(exc)
                )
                raise SumoStartError(
                    f"SUMO did not start: {reason}; check net_file, routes_files, "
                    "additional_files and sumo.extra_args"
                ) from None
            if not sc.uses_traci and options.warnings:
                with contextlib.suppress(OSError):
                    sys.stderr.write(FilePath(tmp, "stderr.txt").read_text(errors="replace"))
        self._sim = module

    def _add_ego(self) -> None:
        sim, sc, ref = self.simulation, self._sc, self.reference
        assert sc.route_edges is not None
        ego = sc.ego_vehicle_id
        if sc.depart_time_s > 0:
            sim.simulationStep(sc.depart_time_s)
        if ego in sim.vehicle.getIDList() or ego in sim.simulation.getPendingVehicles():
            raise SumoInputError(
                "ego_id",
                ego,
                "is already a vehicle of the routes files",
                "choose an ego_id no routes file uses",
            )
        type_id = f"{ego}_type"
        sim.vehicletype.copy("DEFAULT_VEHTYPE", type_id)
        ego_cfg = sc.ego
        sim.vehicletype.setLength(type_id, ego_cfg.length_m)
        sim.vehicletype.setWidth(type_id, ego_cfg.width_m)
        sim.vehicletype.setMaxSpeed(type_id, ego_cfg.max_speed_mps)
        sim.vehicletype.setAccel(type_id, ego_cfg.max_accel_mps2)
        sim.vehicletype.setDecel(type_id, sc.driver.comfort_decel_mps2)
        sim.vehicletype.setEmergencyDecel(type_id, ego_cfg.max_decel_mps2)
        sim.vehicletype.setColor(type_id, tuple(int(c) for c in ego_cfg.color.split(",")))
        route_id = f"{ego}_route"
        sim.route.add(route_id, list(sc.route_edges))
        depart_pos = sc.depart_pos_m if sc.depart_pos_m is not None else ego_cfg.length_m + 1.0
        sim.vehicle.add(
            ego,
            route_id,
            typeID=type_id,
            depart="now",
            departLane=str(ref.first_lane_index),
            departPos=f"{depart_pos}",
            departSpeed=f"{sc.depart_speed_mps}",
        )
        deadline = sim.simulation.getTime() + MAX_INSERT_WAIT_S
        sim.simulationStep()
        while ego not in sim.vehicle.getIDList():
            if sim.simulation.getTime() >= deadline:
                raise SumoInputError(
                    "depart_pos_m",
                    depart_pos,
                    f"left no room to insert the ego within {MAX_INSERT_WAIT_S:.0f} s",
                    "choose a free spot or an earlier depart_time_s",
                )
            sim.simulationStep()
        self._control_ego()

    def _take_over(self, net: Any, trim_m: float) -> Reference:
        sim, sc = self.simulation, self._sc
        ego = sc.ego_vehicle_id
        deadline = sc.time_limit_s
        while ego not in sim.vehicle.getIDList():
            if sim.simulation.getTime() >= deadline:
                raise SumoInputError(
                    "ego_id",
                    ego,
                    f"did not depart within the time limit ({deadline:.0f} s)",
                    "raise time_limit_s or pick a vehicle that departs earlier",
                )
            sim.simulationStep()
        route = sim.vehicle.getRoute(ego)[sim.vehicle.getRouteIndex(ego) :]
        ref = build_reference(net, route, sim.vehicle.getLaneIndex(ego), trim_m, "ego_id")
        sim.vehicle.setLength(ego, sc.ego.length_m)
        sim.vehicle.setWidth(ego, sc.ego.width_m)
        self._control_ego()
        return ref

    def _control_ego(self) -> None:
        sim, sc = self.simulation, self._sc
        ego = sc.ego_vehicle_id
        self._min_gap_m = sim.vehicle.getMinGap(ego)
        if sc.ego_driver == "controller":
            sim.vehicle.setSpeedMode(ego, 0)
            sim.vehicle.setLaneChangeMode(ego, 0)

    def _read_state(self) -> VehicleState:
        """The ego's rear-axle state from SUMO's front-bumper position and angle."""
        sim, sc = self.simulation, self._sc
        ego = sc.ego_vehicle_id
        fx, fy = sim.vehicle.getPosition(ego)
        yaw = math.radians(90.0 - sim.vehicle.getAngle(ego))
        back = sc.ego.bumper_ahead_m
        pose = Pose2D(fx - back * math.cos(yaw), fy - back * math.sin(yaw), wrap_angle(yaw))
        return VehicleState(pose, sim.vehicle.getSpeed(ego), sim.simulation.getTime() - self._t0_s)

    def _first_observation(self) -> Observation:
        sim = self.simulation
        self._t0_s = sim.simulation.getTime()
        self._off_lane_s = 0.0
        self._state = self._read_state()
        self._tracker = ProgressTracker(self.reference.path)
        self._tracker.update(self._state.pose.x_m, self._state.pose.y_m)
        offset = sim.vehicle.getLateralLanePosition(self._sc.ego_vehicle_id)
        return self._observation(set(), None, {"lane_offset_m": offset})

    def _observation(
        self, events: set[str], status: Status | None, extras: dict[str, float]
    ) -> Observation:
        assert self._state is not None and self._tracker is not None
        around = NO_SURROUNDINGS
        if status is None:
            around = self._surroundings(self._tracker.last.s_m, self._state.speed_mps)
        return Observation(
            self._state,
            self.reference.path,
            frozenset(events),
            status,
            MappingProxyType(extras),
            around,
        )

    def _surroundings(self, s_m: float, speed_mps: float) -> Surroundings:
        """SUMO's leader, the next light when it is red or amber, the lanes' limits ahead."""
        sim, sc = self.simulation, self._sc
        ego, driver = sc.ego_vehicle_id, sc.driver
        horizon_m = max(driver.leader_horizon_m, speed_mps**2 / (2.0 * driver.comfort_decel_mps2))
        front_m = s_m + sc.ego.bumper_ahead_m
        limits = self.reference.limits_ahead(front_m, horizon_m, driver.speed_limit_factor)
        leader = None
        found = sim.vehicle.getLeader(ego, driver.leader_horizon_m)
        if found and found[0]:
            leader = Leader(found[1] + self._min_gap_m, sim.vehicle.getSpeed(found[0]))
        stops: tuple[StopPoint, ...] = ()
        lights = sim.vehicle.getNextTLS(ego) if driver.obey_traffic_lights else ()
        if lights:
            _, _, distance_m, letter = lights[0]
            if letter in "ru":
                stops = (StopPoint(distance_m, StopReason.RED_LIGHT),)
            elif letter in "yY":
                stops = (StopPoint(distance_m, StopReason.AMBER_LIGHT),)
        return Surroundings(leader, stops, limits)


@contextlib.contextmanager
def _stderr_to(file: str) -> Iterator[None]:
    """Send this process's stderr (file descriptor 2, where libsumo writes) to `file`."""
    sys.stderr.flush()
    saved = os.dup(2)
    try:
        with open(file, "wb") as sink:
            os.dup2(sink.fileno(), 2)
            yield
    finally:
        os.dup2(saved, 2)
        os.close(saved)


def _diagnose(cmd: list[str], tmp: str) -> str:
    """SUMO's own complaint about `cmd`, from a subprocess that only parses the options."""
    probe = [_sumo_binary(False), *cmd[1:], "--save-configuration", os.path.join(tmp, "p.cfg")]
    with contextlib.suppress(OSError, subprocess.SubprocessError):
        done = subprocess.run(probe, capture_output=True, text=True, timeout=60)
        log = os.path.join(tmp, "probe.txt")
        FilePath(log).write_text(done.stderr + done.stdout)
        return _first_error(log)
    return ""


def _first_error(error_log: str) -> str:
    """SUMO's first error message in its error log, on one line."""
    try:
        text = FilePath(error_log).read_text(errors="replace")
    except OSError:
        return ""
    lines = [line.strip() for line in text.splitlines() if line.strip()]
    for k, line in enumerate(lines):
        if line.startswith("Error:"):
            rest = [m for m in lines[k + 1 : k + 2] if not m.startswith(("Error:", "Warning:"))]
            return " ".join([line.removeprefix("Error:").strip(), *rest])
    return ""
