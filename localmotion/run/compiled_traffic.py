"""Scripted traffic in the compiled loop (`localmotion.run.kernel`): the kinematic backend's
lead vehicle, vehicle behind, lights and obstacles, and the traffic guard's speed bound.

`observe` is `ScriptedTraffic.update` and `bound` is `TrafficGuard.bound` with its
`LineDecisions`, for one tick, on arrays: they call the scalar code's own float functions
(the profiles, the light phases and the obstacle windows of
`localmotion.backends.kinematic.traffic`, the line decisions of `localmotion.run.traffic`,
IDM+ of `localmotion.control.traffic`), which numba compiles with the loop. `traffic_inputs`
lays an episode's traffic out as they read it (`NO_TRAFFIC` for an episode without); the
loop writes a tick's `TRAFFIC_COLUMNS` and its events into the rows `ROWS` of a log of its
own.
"""

from __future__ import annotations

import math
from bisect import bisect_right

import numba
import numpy as np
from numba.extending import overload

from localmotion.backends.kinematic import KinematicScenario
from localmotion.backends.kinematic.traffic import (
    GREEN,
    RED,
    light_phase,
    profile_at,
    stands,
)
from localmotion.control import VehicleSpec
from localmotion.control.traffic import DriverLaw, bounded_speed, line_gap, room_to_stop
from localmotion.geometry.arrays import last_at_or_before
from localmotion.interfaces import StopReason
from localmotion.run.episode import STOPPED_MPS
from localmotion.run.traffic import (
    LIGHT,
    TRAFFIC_COLUMNS,
    UNDECIDED,
    expected_distance,
    held_decision,
    line_tolerance,
)

# The episode's traffic parameters, in the order of the `head` vector.
HEAD = (
    "on",  # 1.0: the episode has scripted traffic
    "ego_front_m",
    "ego_back_m",
    *DriverLaw._fields,
    "line_tolerance_m",  # `LineDecisions`' match
    "max_accel_mps2",  # the vehicle spec's
    "max_decel_mps2",
    "length_m",  # the path's
    "dt_s",
)
_H = {name: k for k, name in enumerate(HEAD)}
_ON, _FRONT_M, _BACK_M, _DRIVER = _H["on"], _H["ego_front_m"], _H["ego_back_m"], 3
_TOLERANCE, _ACCEL, _DECEL = _H["line_tolerance_m"], _H["max_accel_mps2"], _H["max_decel_mps2"]
_LENGTH, _DT = _H["length_m"], _H["dt_s"]
# The rows of the traffic log: `TRAFFIC_COLUMNS`, then the tick's flags (sums of `FLAGS`).
ROWS = (*TRAFFIC_COLUMNS, "flags")
LOGGED, COLLIDED, CROSSED_RED = 1.0, 2.0, 4.0  # the row was logged; the tick's events
EVENTS = ((COLLIDED, "collision"), (CROSSED_RED, "red_light_violation"))  # in name order
_LEADER_GAP, _LEADER_MPS, _STOP_M, _REASON, _LIMIT, _BOUND, _BEHIND_GAP, _FLAGS = range(8)
_RED_CODE, _AMBER_CODE = float(StopReason.RED_LIGHT.code), float(StopReason.AMBER_LIGHT.code)
_OBSTACLE_CODE = float(StopReason.OBSTACLE.code)
# `memo`: the ego front's arclength at the last tick, the tick's stop count, the speed of the
# vehicle behind, the lines held (from the last tick) and seen (this tick), which of the two
# rows of `lines` holds the held ones.
_PREVIOUS_M, _STOPS, _BEHIND_MPS, _HELD, _SEEN, _HELD_ROW = range(6)
MEMO_SIZE = 6


_search = numba.njit(cache=True, nogil=True)(last_at_or_before)


@overload(bisect_right)
def _bisect_right(values, x):
    """`bisect.bisect_right` on an array as numba compiles it, for the profiles'
    `profile_at` (which runs the standard library's in the scalar code)."""
    return lambda values, x: _search(values, x) + 1


def traffic_inputs(
    scenario: KinematicScenario, spec: VehicleSpec, length_m: float
) -> tuple[np.ndarray, ...]:
    """An episode's traffic as `observe` and `bound` read it: its `head` (`HEAD`), the
    leader's and the vehicle behind's breaks (times, speeds, arclengths; none: no column),
    the lights (s, red, green, amber, offset) and obstacles (s, until), then scratch: the
    tick's stops, the law's obstacles, the lines held and seen, `memo`."""
    traffic, driver = scenario.traffic, scenario.driver
    values = {
        "on": 1.0,
        "ego_front_m": traffic.ego_front_m,
        "ego_back_m": traffic.ego_back_m,
        **driver.law._asdict(),
        "line_tolerance_m": line_tolerance(spec.max_decel_mps2, scenario.dt_s),
        "max_accel_mps2": spec.max_accel_mps2,
        "max_decel_mps2": spec.max_decel_mps2,
        "length_m": length_m,
        "dt_s": scenario.dt_s,
    }
    vehicles = [
        np.empty((3, 0)) if v is None else np.array(v.breaks, dtype=float)
        for v in (traffic.leader, traffic.follower)
    ]
    lights = np.array(traffic.light_rows, dtype=float).reshape(-1, 5)
    obstacles = np.array(traffic.obstacle_rows, dtype=float).reshape(-1, 2)
    stops = len(lights) + len(obstacles)
    memo = np.zeros(MEMO_SIZE)
    memo[_PREVIOUS_M] = -math.inf
    scratch = (np.empty((stops, 2)), np.empty((stops + 1, 2)), np.empty((2, len(lights), 3)))
    head = np.array([values[name] for name in HEAD])
    return head, *vehicles, lights, obstacles, *scratch, memo


def no_traffic() -> tuple[np.ndarray, ...]:
    """The traffic of an episode without (of `traffic_inputs`' types: the loop skips it)."""
    empty = np.empty((0, 2))
    return (
        np.zeros(len(HEAD)),
        np.empty((3, 0)),
        np.empty((3, 0)),
        np.empty((0, 5)),
        empty,
        empty,
        empty,
        np.empty((2, 0, 3)),
        np.zeros(MEMO_SIZE),
    )


def has_traffic(traffic) -> bool:
    """Whether the episode has scripted traffic."""
    return traffic[0][_ON] > 0.0


def observe(traffic, pose_m: float, reverse: bool, time_s: float, tlog, tick: int) -> bool:
    """`ScriptedTraffic.update` with the ego's pose at `pose_m` along the whole path on a
    section driven in reverse or not: the tick's surroundings into the traffic log's column
    `tick` (the speed bound: `bound`'s), its stops into the scratch; whether it collided."""
    head, leader, behind, lights, obstacles, stops, _, _, memo = traffic
    previous_m = memo[_PREVIOUS_M]
    front_m = pose_m + (head[_BACK_M] if reverse else head[_FRONT_M])
    memo[_PREVIOUS_M] = front_m
    flags, gap_m, lead_mps, behind_m = 0.0, math.nan, math.nan, math.nan
    memo[_BEHIND_MPS] = math.nan
    if leader.shape[1] > 0:
        back_m, speed_mps = profile_at(leader[0], leader[1], leader[2], time_s)
        if back_m < head[_LENGTH]:  # still on the path
            gap_m, lead_mps = back_m - front_m, speed_mps
            flags = COLLIDED if front_m >= back_m else 0.0
    if behind.shape[1] > 0:
        its_front_m, its_mps = profile_at(behind[0], behind[1], behind[2], time_s)
        behind_m = pose_m - (head[_FRONT_M] if reverse else head[_BACK_M]) - its_front_m
        memo[_BEHIND_MPS] = its_mps
        flags = COLLIDED if behind_m <= 0.0 else flags
    n, crossed = 0, False
    for j in range(lights.shape[0]):
        phase = light_phase(lights[j, 1], lights[j, 2], lights[j, 3], lights[j, 4], time_s)
        line_m = lights[j, 0]
        crossed = crossed or (phase == RED and previous_m < line_m <= front_m)
        if phase != GREEN and front_m < line_m:
            stops[n, 0], stops[n, 1] = line_m - front_m, _RED_CODE if phase == RED else _AMBER_CODE
            n += 1
    for j in range(obstacles.shape[0]):
        if stands(obstacles[j, 1], time_s):
            flags = COLLIDED if front_m >= obstacles[j, 0] else flags
            stops[n, 0], stops[n, 1] = obstacles[j, 0] - front_m, _OBSTACLE_CODE
            n += 1
    memo[_STOPS] = n
    _log_surroundings(stops, n, gap_m, lead_mps, behind_m, tlog, tick)
    tlog[_FLAGS, tick] += CROSSED_RED if crossed else 0.0
    tlog[_FLAGS, tick] += flags
    return flags > 0.0


def _log_surroundings(stops, n: int, gap_m, lead_mps, behind_m, tlog, tick: int) -> None:
    """`TrafficGuard.bound`'s row of the tick (but the bound), NaN where nothing is known,
    and whether it was logged (a leader, a stop or a vehicle behind) into the flags."""
    nearest = -1
    for j in range(n):  # `Surroundings.nearest_stop`: the first closest
        if nearest < 0 or stops[j, 0] < stops[nearest, 0]:
            nearest = j
    tlog[_LEADER_GAP, tick], tlog[_LEADER_MPS, tick] = gap_m, lead_mps
    tlog[_STOP_M, tick] = math.nan if nearest < 0 else stops[nearest, 0]
    tlog[_REASON, tick] = math.nan if nearest < 0 else stops[nearest, 1]
    tlog[_LIMIT, tick] = tlog[_BOUND, tick] = math.nan  # no speed limits on the path
    tlog[_BEHIND_GAP, tick] = behind_m
    logged = not (math.isnan(gap_m) and n == 0 and math.isnan(behind_m))
    tlog[_FLAGS, tick] = LOGGED if logged else 0.0


def bound(traffic, speed_mps: float, command_mps: float, tlog, tick: int):
    """`TrafficGuard.bound` after `observe`: (the speed to apply, whether traffic holds the
    ego, as `run.episode._held` says), the speed bound into the traffic log."""
    head, _, _, _, _, stops, pairs, lines, memo = traffic
    held_row = 1 - int(memo[_HELD_ROW])  # `LineDecisions.start_tick`: last tick's seen
    memo[_HELD_ROW], memo[_HELD], memo[_SEEN] = held_row, memo[_SEEN], 0.0
    n, gap_m = int(memo[_STOPS]), tlog[_LEADER_GAP, tick]
    if math.isnan(gap_m) and n == 0:  # nothing ahead: no bound, held by nothing
        return command_mps, False
    driver = DriverLaw(head[3], head[4], head[5], head[6], head[7])
    m = 0
    if not math.isnan(gap_m):
        pairs[0, 0], pairs[0, 1], m = gap_m, tlog[_LEADER_MPS, tick], 1
    for j in range(n):
        distance_m, reason = stops[j, 0], stops[j, 1]
        stops_here = True  # an obstacle: always
        if reason != _OBSTACLE_CODE:  # a light: decided once (`LineDecisions`)
            stops_here = _line(driver, head, lines, held_row, memo, distance_m, reason, speed_mps)
        if stops_here:
            gap = line_gap(driver, distance_m) if reason != _OBSTACLE_CODE else distance_m
            pairs[m, 0], pairs[m, 1] = gap, 0.0
            m += 1
    behind = (tlog[_BEHIND_GAP, tick], memo[_BEHIND_MPS])
    limit = bounded_speed(driver, head[_ACCEL], speed_mps, math.inf, pairs[:m], head[_DT], behind)
    tlog[_BOUND, tick] = limit
    held = limit <= max(command_mps, STOPPED_MPS)
    return (limit if command_mps > limit else command_mps), held


def _line(driver, head, lines, held_row: int, memo, distance_m, reason, speed_mps) -> bool:
    """`LineDecisions.__call__` for a light `distance_m` ahead: its decision, kept."""
    held, seen = lines[held_row], lines[1 - held_row]
    decision = held_decision(held, int(memo[_HELD]), LIGHT, distance_m, head[_TOLERANCE])
    if decision == UNDECIDED:
        decel = head[_DRIVER + 2] if reason == _AMBER_CODE else head[_DECEL]
        stops_here = room_to_stop(driver, distance_m, speed_mps, decel)
    else:
        stops_here = decision == 1
    k = int(memo[_SEEN])
    seen[k, 0], seen[k, 2] = LIGHT, 1.0 if stops_here else 0.0
    seen[k, 1] = expected_distance(distance_m, speed_mps, head[_DT])
    memo[_SEEN] = k + 1
    return stops_here
