"""The traffic layer of the episode loop, and the traffic metrics of a logged episode.

The loop passes the surroundings to controllers that read them (`TrafficGuard` says which).
On a tick with surroundings, the guard caps the command's speed by the law's bound
(`localmotion.interfaces.traffic.speed_bound`) unless the controller handles traffic itself,
and gives the tick's `TRAFFIC_COLUMNS`, from which `traffic_metrics` are computed.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from localmotion.control import Command, Controller, VehicleSpec
from localmotion.control.traffic import DriverConfig
from localmotion.interfaces import Observation, ScenarioConfig, StopReason
from localmotion.interfaces.traffic import (
    StopPoint,
    allowed_speed_here,
    handles_traffic,
    must_stop,
    reads_surroundings,
    speed_bound,
)

NAN = math.nan
# Per-tick log columns of the surroundings (NaN where nothing is known), after LOG_COLUMNS'
# state and command columns. The speed actually commanded is min(cmd_speed_mps, speed_bound_mps).
TRAFFIC_COLUMNS: tuple[str, ...] = (
    "leader_gap_m",
    "leader_speed_mps",
    "stop_distance_m",
    "stop_reason",
    "speed_limit_mps",
    "speed_bound_mps",
    "follower_gap_m",
)
NO_TRAFFIC_ROW = (NAN,) * len(TRAFFIC_COLUMNS)
HARD_BRAKE_MPS2 = 4.0  # deceleration counted as hard braking (≈ 0.4 g) [m/s²]
STANDSTILL_MPS = 0.1  # below this the ego is stopped [m/s]
CLOSING_MPS = 0.1  # time-to-collision only while closing in faster than this [m/s]


# Lines whose stop-or-go is decided once, by kind: a light stays one line from amber to red.
LIGHT, YIELD = 0.0, 1.0  # the kinds of line
LINE_KINDS = {
    StopReason.RED_LIGHT: LIGHT,
    StopReason.AMBER_LIGHT: LIGHT,
    StopReason.YIELD: YIELD,
}
LINE_MATCH_M = 1.0  # a line reported this much off where last tick's one should be is another [m]
UNDECIDED = -1  # `held_decision`: no line held matches


class LineDecisions:
    """Stop or go at each line (a light, a yield line), decided once: when the line is first
    reported, by `must_stop`, and kept while it is reported tick after tick. Deciding anew
    each tick flips at the braking limit: braking for a red light, the ego comes within its
    margin still moving, stopping there then needs more than the braking limit, and it would
    clear the line on red. A line no longer reported (the light turned green) is forgotten."""

    def __init__(self, driver: DriverConfig, vehicle: VehicleSpec, dt_s: float) -> None:
        self._driver, self._vehicle, self._dt_s = driver, vehicle, dt_s
        self._tolerance_m = line_tolerance(vehicle.max_decel_mps2, dt_s)
        # (kind, expected distance [m], 1.0: stops, 0.0: goes) of last tick's lines and this's
        self._held: list[tuple[float, float, float]] = []
        self._seen: list[tuple[float, float, float]] = []
        self._speed_mps = 0.0

    def start_tick(self, speed_mps: float) -> None:
        """Begin a tick at the ego's `speed_mps`: last tick's lines are what is held now."""
        self._held, self._seen = self._seen, []
        self._speed_mps = speed_mps

    def __call__(self, stop: StopPoint) -> bool:
        """Whether the ego stops for `stop` (every stop that is not a line: always)."""
        kind = LINE_KINDS.get(stop.reason)
        if kind is None:
            return must_stop(stop, self._speed_mps, self._driver, self._vehicle)
        held = self._held
        decision = held_decision(held, len(held), kind, stop.distance_m, self._tolerance_m)
        stops = (
            must_stop(stop, self._speed_mps, self._driver, self._vehicle)
            if decision == UNDECIDED
            else decision == 1
        )
        expected_m = expected_distance(stop.distance_m, self._speed_mps, self._dt_s)
        self._seen.append((kind, expected_m, 1.0 if stops else 0.0))
        return stops


def line_tolerance(max_decel_mps2: float, dt_s: float) -> float:
    """How far off a line may be reported from where it was expected and still be it [m]."""
    return LINE_MATCH_M + max_decel_mps2 * dt_s * dt_s


def expected_distance(distance_m: float, speed_mps: float, dt_s: float) -> float:
    """Where a line `distance_m` ahead is expected at the next tick [m]."""
    return distance_m - max(speed_mps, 0.0) * dt_s


def held_decision(
    held: Sequence[Sequence[float]], count: int, kind: float, distance_m: float, tolerance_m: float
) -> int:
    """The decision (1 stop, 0 go) of the first of the `count` lines `held` (kind, expected
    distance [m], 1.0: stops) of the `kind` expected within `tolerance_m` of `distance_m`;
    `UNDECIDED` if none."""
    for k in range(count):
        if held[k][0] == kind and abs(held[k][1] - distance_m) <= tolerance_m:
            return 1 if held[k][2] > 0.0 else 0
    return UNDECIDED


class TrafficGuard:
    """Bounds a controller's speed in traffic by the law; says whether the controller reads
    the surroundings."""

    def __init__(
        self, controller: Controller, scenario: ScenarioConfig, vehicle: VehicleSpec, dt_s: float
    ) -> None:
        cls = type(controller)
        self.reads_surroundings = reads_surroundings(cls)  # compute(state, surroundings)
        self._bounds = not handles_traffic(cls)
        self._driver = scenario.driver
        self._vehicle = vehicle
        self._dt_s = dt_s
        self._lines = LineDecisions(scenario.driver, vehicle, dt_s)

    def bound(self, obs: Observation, command: Command) -> tuple[Command, tuple[float, ...]]:
        """(the command to apply, the tick's `TRAFFIC_COLUMNS` values)."""
        around = obs.surroundings
        self._lines.start_tick(obs.state.speed_mps)
        if around.empty and around.follower is None:
            return command, NO_TRAFFIC_ROW
        allowed_mps = allowed_speed_here(around, self._driver)
        limit = NAN
        if self._bounds and not around.empty:  # a follower alone bounds nothing
            limit = speed_bound(
                around, obs.state, self._driver, self._vehicle, self._dt_s, allowed_mps, self._lines
            )
            if command.speed_mps > limit:
                command = Command(
                    limit, command.curvature_1pm, command.goal_reached, command.diagnostics
                )
        leader, stop, follower = around.leader, around.nearest_stop(), around.follower
        row = (
            NAN if leader is None else leader.gap_m,
            NAN if leader is None else leader.speed_mps,
            NAN if stop is None else stop.distance_m,
            NAN if stop is None else float(stop.reason.code),
            allowed_mps if around.speed_limits else NAN,
            limit,
            NAN if follower is None else follower.gap_m,
        )
        return command, row


def _onsets(flags: np.ndarray) -> int:
    """How many times `flags` turns from false to true (true from the start does not count)."""
    return int(np.count_nonzero(flags[1:] & ~flags[:-1]))


def _nanmin(values: np.ndarray) -> float:
    finite = values[np.isfinite(values)]
    return float(np.min(finite)) if finite.size else NAN


def traffic_metrics(cols: dict[str, np.ndarray]) -> dict[str, float | int]:
    """Minimum gap and time-to-collision to the leader, minimum gap to the vehicle behind,
    hard brakes, stops at red lights."""
    speed, t = cols["speed_mps"], cols["time_s"]
    gap, lead = cols["leader_gap_m"], cols["leader_speed_mps"]
    closing = speed - lead
    with np.errstate(invalid="ignore", divide="ignore"):
        ttc = np.where(closing > CLOSING_MPS, gap / closing, NAN)
    stop_m = cols["stop_distance_m"]
    light_first = (cols["stop_reason"] == StopReason.RED_LIGHT.code) & ~(gap < stop_m)
    at_red = (speed < STANDSTILL_MPS) & light_first
    return {
        "min_gap_m": _nanmin(gap),
        "min_ttc_s": _nanmin(ttc),
        "min_gap_behind_m": _nanmin(cols["follower_gap_m"]),
        "hard_brakes": hard_brakes(speed, t),
        "red_light_stops": _onsets(at_red),
    }


def hard_brakes(speed_mps: np.ndarray, time_s: np.ndarray) -> int:
    """How many times the ego starts braking harder than `HARD_BRAKE_MPS2`."""
    if len(time_s) < 2:
        return 0
    decel = -np.diff(speed_mps) / np.maximum(np.diff(time_s), 1e-12)
    return _onsets(decel > HARD_BRAKE_MPS2)


def quiet_traffic_metrics(hard_brake_count: int) -> dict[str, float | int]:
    """`traffic_metrics` of an episode that logged no traffic (every traffic column NaN):
    only the hard brakes, which the ego's own speed gives, are counted."""
    return {
        "min_gap_m": NAN,
        "min_ttc_s": NAN,
        "min_gap_behind_m": NAN,
        "hard_brakes": hard_brake_count,
        "red_light_stops": 0,
    }
