"""Scripted traffic on the kinematic backend: a lead vehicle, timed lights, obstacles.

Everything moves along the reference path, so the traffic layer can be tested without a
simulator: a lead vehicle and a vehicle behind whose speeds follow time profiles (a negative
speed backs up), stop lines with a red → green → amber cycle, and obstacles standing on the
path (for ever, or until a given time). The ego's front is `ego_front_m` ahead of its pose
along the path, its back `ego_back_m` behind. The ego's front passing the leader's back or a
standing obstacle, or its back reaching the follower's front, is a `collision` (the episode
ends); crossing a stop line while its light is red is a `red_light_violation` event.

On a path with cusps the ego is tracked section by section (as the controllers track it), so
traffic on every section is where the ego meets it; on a section driven in reverse the end of
the ego that leads along the path is its back.
"""

from __future__ import annotations

import itertools
import math
from bisect import bisect_right
from collections.abc import Sequence
from functools import cached_property

from pydantic import BaseModel, ConfigDict, Field, field_validator

from localmotion.geometry import Path
from localmotion.geometry.cusps import SectionTracker
from localmotion.interfaces import Follower, Leader, StopPoint, StopReason, Surroundings


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class ScriptedVehicleConfig(_Model):
    """A vehicle on the path whose speed follows a time profile."""

    start_s_m: float = Field(description="Where it is along the path at the start [m].")
    speed_profile: tuple[tuple[float, float], ...] = Field(
        ((0.0, 5.0),),
        min_length=1,
        description="(time [s], speed [m/s]) points, linear in between and held after the "
        "last; times strictly increasing from 0, speeds finite (negative: backing up).",
    )

    @field_validator("speed_profile")
    @classmethod
    def _check_profile(cls, profile: tuple[tuple[float, float], ...]) -> tuple:
        if profile[0][0] != 0.0:
            raise ValueError(f"the first time must be 0, got {profile[0][0]}")
        for (t0, _), (t1, _) in itertools.pairwise(profile):
            if t1 <= t0:
                raise ValueError(f"times must increase strictly, got {t0} then {t1}")
        for t, v in profile:
            if not math.isfinite(v):
                raise ValueError(f"speed at {t} s is {v}; speeds must be finite")
        return profile

    @cached_property
    def breaks(self) -> tuple[tuple[float, ...], tuple[float, ...], tuple[float, ...]]:
        """(times [s], speeds [m/s], arclength [m]) at the profile's points."""
        times, speeds = zip(*self.speed_profile, strict=True)
        s_m = [self.start_s_m]
        for (t0, v0), (t1, v1) in itertools.pairwise(self.speed_profile):
            s_m.append(s_m[-1] + 0.5 * (v0 + v1) * (t1 - t0))
        return times, speeds, tuple(s_m)


def profile_at(
    times: Sequence[float], speeds: Sequence[float], s_m: Sequence[float], time_s: float
) -> tuple[float, float]:
    """(arclength [m], speed [m/s]) at `time_s` of a speed profile with the arclengths `s_m` at
    its points (`ScriptedVehicleConfig.breaks`): the speed linear between the points and held
    after the last, the arclength its exact integral."""
    k = bisect_right(times, time_s) - 1
    last = len(times) - 1
    if k >= last:
        speed_mps = speeds[last]
        position_m = s_m[last] + speed_mps * max(time_s - times[last], 0.0)
    else:
        t0, v0 = times[k], speeds[k]
        speed_mps = v0 + (speeds[k + 1] - v0) * (time_s - t0) / (times[k + 1] - t0)
        position_m = s_m[k] + 0.5 * (v0 + speed_mps) * (time_s - t0)
    return (s_m[0] if time_s <= 0.0 else position_m), speed_mps


class LeadVehicleConfig(ScriptedVehicleConfig):
    """A vehicle ahead on the path; its position is that of its back."""

    start_s_m: float = Field(gt=0, description="Where its back is along the path at the start [m].")


class FollowingVehicleConfig(ScriptedVehicleConfig):
    """A vehicle behind the ego on the path; its position is that of its front."""

    start_s_m: float = Field(
        ge=0, description="Where its front is along the path at the start [m]."
    )
    speed_profile: tuple[tuple[float, float], ...] = Field(
        ((0.0, 0.0),),
        min_length=1,
        description="(time [s], speed [m/s]) points as the leader's; default: standing.",
    )


class TrafficLightConfig(_Model):
    """A stop line on the path with a light cycling red → green → amber."""

    s_m: float = Field(gt=0, description="Where the stop line is along the path [m].")
    red_s: float = Field(10.0, gt=0, description="Red phase [s].")
    green_s: float = Field(10.0, gt=0, description="Green phase [s].")
    amber_s: float = Field(3.0, ge=0, description="Amber phase [s].")
    offset_s: float = Field(
        0.0, ge=0, description="Time into the cycle at the start (0: red begins) [s]."
    )


RED, GREEN, AMBER = 0, 1, 2  # a light's phases, as `light_phase` gives them
_PHASES = (StopReason.RED_LIGHT, None, StopReason.AMBER_LIGHT)


def light_phase(
    red_s: float, green_s: float, amber_s: float, offset_s: float, time_s: float
) -> int:
    """The phase (RED, GREEN or AMBER) at `time_s` of a light cycling red → green → amber,
    `offset_s` into its cycle at the start."""
    t = (time_s + offset_s) % (red_s + green_s + amber_s)
    if t < red_s:
        return RED
    if t < red_s + green_s:
        return GREEN
    return AMBER


class ObstacleConfig(_Model):
    """Something standing on the path."""

    s_m: float = Field(gt=0, description="Where its near side is along the path [m].")
    until_s: float | None = Field(
        None, gt=0, description="When it leaves the path [s]; default: it stays."
    )


def stands(until_s: float, time_s: float) -> bool:
    """Whether an obstacle that leaves the path at `until_s` (inf: never) stands at `time_s`."""
    return time_s < until_s


class KinematicTraffic(_Model):
    """Scripted traffic along the reference path (none by default)."""

    ego_front_m: float = Field(
        0.0, ge=0, description="From the ego's pose to its front, along the path [m]."
    )
    ego_back_m: float = Field(
        0.0, ge=0, description="From the ego's pose back to its rear, along the path [m]."
    )
    leader: LeadVehicleConfig | None = Field(None, description="A lead vehicle, optional.")
    follower: FollowingVehicleConfig | None = Field(
        None, description="A vehicle behind the ego, optional (what the ego backs towards)."
    )
    lights: tuple[TrafficLightConfig, ...] = Field((), description="Timed stop lines.")
    obstacles: tuple[ObstacleConfig, ...] = Field((), description="Obstacles on the path.")

    @property
    def empty(self) -> bool:
        """No traffic at all."""
        return (
            self.leader is None and self.follower is None and not self.lights and not self.obstacles
        )

    @cached_property
    def light_rows(self) -> tuple[tuple[float, float, float, float, float], ...]:
        """The lights as (stop line [m], red [s], green [s], amber [s], offset [s]) rows."""
        return tuple((t.s_m, t.red_s, t.green_s, t.amber_s, t.offset_s) for t in self.lights)

    @cached_property
    def obstacle_rows(self) -> tuple[tuple[float, float], ...]:
        """The obstacles as (near side [m], when it leaves [s]; inf: never) rows."""
        return tuple((o.s_m, math.inf if o.until_s is None else o.until_s) for o in self.obstacles)


NO_EVENTS: frozenset[str] = frozenset()


class ScriptedTraffic:
    """The scripted traffic of one episode: surroundings and events from the ego's progress."""

    def __init__(self, config: KinematicTraffic, path: Path) -> None:
        self.config = config
        self._length_m = path.length_m
        self._tracker = SectionTracker(path)
        self._front_m = -math.inf  # the ego front's arclength at the last update [m]
        self._ends_m = (config.ego_front_m, config.ego_back_m)  # ahead of the pose and behind
        self._leader = None if config.leader is None else config.leader.breaks
        self._follower = None if config.follower is None else config.follower.breaks
        self._lights, self._obstacles = config.light_rows, config.obstacle_rows

    def update(
        self, x_m: float, y_m: float, time_s: float, speed_mps: float = 0.0
    ) -> tuple[Surroundings, frozenset[str]]:
        """The surroundings at `time_s` with the ego at (x, y) moving at `speed_mps` (signed,
        negative reversing: it moves on to the next section at a cusp), and what happened
        since."""
        previous_m = self._front_m
        pose_m = self._tracker.update(x_m, y_m, speed_mps).s_m
        ahead_m, behind_m = self._ends_m
        if self._tracker.section.reverse:  # the back leads along the path
            ahead_m, behind_m = behind_m, ahead_m
        front_m = self._front_m = pose_m + ahead_m
        events: set[str] = set()
        leader = follower = None
        if self._leader is not None:
            back_m, lead_mps = profile_at(*self._leader, time_s)
            if back_m < self._length_m:  # still on the path
                leader = Leader(back_m - front_m, lead_mps)
                if front_m >= back_m:
                    events.add("collision")
        if self._follower is not None:
            its_front_m, its_mps = profile_at(*self._follower, time_s)
            follower = Follower(pose_m - behind_m - its_front_m, its_mps)
            if follower.gap_m <= 0.0:
                events.add("collision")
        stops: list[StopPoint] = []
        for line_m, red_s, green_s, amber_s, offset_s in self._lights:
            phase = light_phase(red_s, green_s, amber_s, offset_s, time_s)
            if phase == RED and previous_m < line_m <= front_m:
                events.add("red_light_violation")
            if phase != GREEN and front_m < line_m:
                stops.append(StopPoint(line_m - front_m, _PHASES[phase]))
        for near_m, until_s in self._obstacles:
            if stands(until_s, time_s):
                if front_m >= near_m:
                    events.add("collision")
                stops.append(StopPoint(near_m - front_m, StopReason.OBSTACLE))
        surroundings = Surroundings(leader, tuple(stops), follower=follower)
        return surroundings, frozenset(events) if events else NO_EVENTS
