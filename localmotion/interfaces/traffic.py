"""What a backend knows of the ego's surroundings, in one backend-neutral form.

Every backend reports, with each `Observation`, a `Surroundings`: the nearest leader on the
reference path, the points the ego must stop before (with why), the speed limits ahead and,
where the ego can back up, the nearest vehicle behind it.
Distances are free distances along the reference path from the ego's **front** (the backend
knows the body), in metres; speeds are along the path, in m/s. An empty `Surroundings`
(`NO_SURROUNDINGS`, the default) means nothing is known to be in the way.

The episode loop turns the surroundings into a speed bound with one law (IDM+,
`localmotion.control.traffic`), via `speed_bound` here, and caps every controller's commanded
speed with it, so a controller is traffic-safe without writing any of it. A controller class
can declare, as class attributes (read from the class, never from a list of names):

- `reads_surroundings = True`: `compute(state, surroundings)` gets them as a second argument
  (its speed is still bounded);
- `handles_traffic = True`: it gets them too and its speed is **not** bounded — it answers
  for traffic itself.

A backend writer fills `Surroundings` from the simulator each step; stop points are only
reported while they hold (a red light, a foe with right of way), and the law decides whether
there is still room to stop for them (`must_stop`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from enum import StrEnum
from typing import ClassVar, NamedTuple, Protocol, runtime_checkable

from localmotion.control.traffic import (
    DriverConfig,
    allowed_speed,
    bounded_speed,
    line_gap,
    room_to_stop,
)
from localmotion.control.types import Command, VehicleSpec, VehicleState


class StopReason(StrEnum):
    """Why the ego must stop before a point of its path."""

    RED_LIGHT = "red_light"  # stop unless that is beyond the braking limit (then clear it)
    AMBER_LIGHT = "amber_light"  # stop if that is possible at comfortable braking
    YIELD = "yield"  # a foe with right of way: stop at the line unless it is too late
    CROSSING = "crossing"  # traffic crossing the path ahead: always stop short of it
    OBSTACLE = "obstacle"  # something standing on the path: always stop short of it
    END_OF_PATH = "end_of_path"  # the path ends (a dead end): always stop at it
    LANE_CHANGE = "lane_change"  # a car behind on the lane changed to: hold until it is by

    @property
    def code(self) -> int:
        """The reason's number in the episode log's `stop_reason` column (0 = red light…)."""
        return _REASON_CODES[self]


_REASON_CODES = {reason: k for k, reason in enumerate(StopReason)}
# Stop points that are lines: the law stops `stop_line_margin_m` before them (else s0 before).
LINES = frozenset(
    {StopReason.RED_LIGHT, StopReason.AMBER_LIGHT, StopReason.YIELD, StopReason.END_OF_PATH}
)


class Leader(NamedTuple):
    """The nearest vehicle ahead on the reference path."""

    gap_m: float  # ego front to the leader's back, along the path [m]
    speed_mps: float  # the leader's speed along the path [m/s]


class Follower(NamedTuple):
    """The nearest vehicle behind on the reference path (reported by backends whose ego can
    back up: it is what the ego backs towards)."""

    gap_m: float  # its front to the ego's back, along the path [m]
    speed_mps: float  # its speed along the path [m/s]; positive: towards the ego's back


class StopPoint(NamedTuple):
    """A point of the path the ego must not pass now."""

    distance_m: float  # ego front to the point, along the path [m]
    reason: StopReason


class SpeedLimit(NamedTuple):
    """A speed limit that starts `distance_m` ahead (≤ 0: in force here)."""

    distance_m: float  # [m]
    speed_mps: float  # [m/s]


class Surroundings(NamedTuple):
    """What is around the ego this tick, as far as the backend knows (immutable, and cheap
    to build each tick: a named tuple, like its parts)."""

    leader: Leader | None = None
    stops: tuple[StopPoint, ...] = ()  # any order
    speed_limits: tuple[SpeedLimit, ...] = ()
    follower: Follower | None = None

    @property
    def empty(self) -> bool:
        """Nothing in the way and no limits (a follower alone bounds nothing: the ego only
        minds it while backing away from something ahead)."""
        return self.leader is None and not self.stops and not self.speed_limits

    def nearest_stop(self) -> StopPoint | None:
        """The stop point closest ahead, or None."""
        stops = self.stops
        if len(stops) == 1:  # the usual case: no key function to call
            return stops[0]
        return min(stops, key=_distance, default=None)


NO_SURROUNDINGS = Surroundings()


def _distance(stop: StopPoint) -> float:
    return stop.distance_m


def must_stop(
    stop: StopPoint, speed_mps: float, driver: DriverConfig, vehicle: VehicleSpec
) -> bool:
    """Whether the ego stops for `stop` now: red lights and yield lines only while there is
    room at the braking limit (else it clears them), amber only at comfortable braking."""
    if stop.reason not in LINES or stop.reason is StopReason.END_OF_PATH:
        return True
    amber = stop.reason is StopReason.AMBER_LIGHT
    decel_mps2 = driver.comfort_decel_mps2 if amber else vehicle.max_decel_mps2
    return room_to_stop(driver, stop.distance_m, speed_mps, decel_mps2)


def allowed_speed_here(surroundings: Surroundings, driver: DriverConfig) -> float:
    """The speed the limits ahead allow here, braking comfortably for lower ones [m/s]."""
    return allowed_speed(surroundings.speed_limits, driver.comfort_decel_mps2)


def speed_bound(
    surroundings: Surroundings,
    state: VehicleState,
    driver: DriverConfig,
    vehicle: VehicleSpec,
    dt_s: float,
    allowed_mps: float | None = None,
    stops_for: Callable[[StopPoint], bool] | None = None,
) -> float:
    """The highest speed the law allows for the next period [m/s]; inf when nothing is known,
    negative to back away from something coming towards the ego (the vehicle's own reverse
    limit applies). `allowed_mps` is `allowed_speed_here(surroundings, driver)` if the caller
    has it; `stops_for` says whether the ego stops for a stop point (default: `must_stop` now;
    the episode loop decides each line once, `localmotion.run.traffic.LineDecisions`)."""
    if surroundings.empty:
        return math.inf
    v = state.speed_mps
    leader = surroundings.leader
    obstacles = [] if leader is None else [leader]  # a Leader is a (gap, speed) pair
    for stop in surroundings.stops:
        if must_stop(stop, v, driver, vehicle) if stops_for is None else stops_for(stop):
            gap = line_gap(driver, stop.distance_m) if stop.reason in LINES else stop.distance_m
            obstacles.append((gap, 0.0))
    if allowed_mps is None:
        allowed_mps = allowed_speed_here(surroundings, driver)
    behind = surroundings.follower or _NOTHING_BEHIND
    return bounded_speed(driver, vehicle.max_accel_mps2, v, allowed_mps, obstacles, dt_s, behind)


_NOTHING_BEHIND = (math.nan, math.nan)  # `bounded_speed`'s vehicle behind when none is known


@runtime_checkable
class TrafficController(Protocol):
    """A controller that reads the surroundings (see the module docstring)."""

    reads_surroundings: ClassVar[bool]  # True: `compute` takes the surroundings
    handles_traffic: ClassVar[bool]  # True: its speed is not bounded by the law

    def compute(self, state: VehicleState, surroundings: Surroundings = NO_SURROUNDINGS) -> Command:
        """The command for this tick, knowing the surroundings."""
        ...


def handles_traffic(controller_cls: type) -> bool:
    """Whether a controller class answers for traffic itself (its speed is not bounded)."""
    return bool(getattr(controller_cls, "handles_traffic", False))


def reads_surroundings(controller_cls: type) -> bool:
    """Whether a controller class's `compute` takes the surroundings as second argument."""
    return handles_traffic(controller_cls) or bool(
        getattr(controller_cls, "reads_surroundings", False)
    )
