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
from collections.abc import Sequence
from functools import cached_property

from pydantic import BaseModel, ConfigDict, Field, field_validator

from localmotion.geometry import Path
from localmotion.geometry.arrays import last_at_or_before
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

    def position_m(self, time_s: float) -> float:
        """Its arclength at `time_s` [m] (the profile integrated exactly)."""
        return profile_position(*self.breaks, time_s)

    def speed_mps(self, time_s: float) -> float:
        """Its speed at `time_s` [m/s]."""
        times, speeds, _ = self.breaks
        return profile_speed(times, speeds, time_s)


def profile_position(
    times: Sequence[float], speeds: Sequence[float], s_m: Sequence[float], time_s: float
) -> float:
    """The arclength at `time_s` [m] of a speed profile with the arclengths `s_m` at its
    points (`ScriptedVehicleConfig.breaks`)."""
    if time_s <= 0.0:
        return s_m[0]
    k = last_at_or_before(times, time_s)
    if k == len(times) - 1:
        return s_m[k] + speeds[k] * max(time_s - times[k], 0.0)
    t0, v0 = times[k], speeds[k]
    v_end = v0 + (speeds[k + 1] - v0) * (time_s - t0) / (times[k + 1] - t0)
    return s_m[k] + 0.5 * (v0 + v_end) * (time_s - t0)


def profile_speed(times: Sequence[float], speeds: Sequence[float], time_s: float) -> float:
    """The speed at `time_s` [m/s] of a speed profile: linear between its points, held after."""
    k = last_at_or_before(times, time_s)
    if k >= len(times) - 1:
        return speeds[len(speeds) - 1]
    t0, v0 = times[k], speeds[k]
    return v0 + (speeds[k + 1] - v0) * (time_s - t0) / (times[k + 1] - t0)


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

    def phase(self, time_s: float) -> StopReason | None:
        """RED_LIGHT or AMBER_LIGHT while the light says stop, else None (green)."""
        phase = light_phase(self.red_s, self.green_s, self.amber_s, self.offset_s, time_s)
        return _PHASES[phase]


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

    def present(self, time_s: float) -> bool:
        """Whether it stands on the path at `time_s`."""
        return stands(math.inf if self.until_s is None else self.until_s, time_s)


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


NO_EVENTS: frozenset[str] = frozenset()


class ScriptedTraffic:
    """The scripted traffic of one episode: surroundings and events from the ego's progress."""

    def __init__(self, config: KinematicTraffic, path: Path) -> None:
        self.config = config
        self._length_m = path.length_m
        self._tracker = SectionTracker(path)
        self._front_m = -math.inf  # the ego front's arclength at the last update [m]

    def update(
        self, x_m: float, y_m: float, time_s: float, speed_mps: float = 0.0
    ) -> tuple[Surroundings, frozenset[str]]:
        """The surroundings at `time_s` with the ego at (x, y) moving at `speed_mps` (signed,
        negative reversing: it moves on to the next section at a cusp), and what happened
        since."""
        c = self.config
        previous_m = self._front_m
        pose_m = self._tracker.update(x_m, y_m, speed_mps).s_m
        reverse = self._tracker.section.reverse
        front_m = pose_m + (c.ego_back_m if reverse else c.ego_front_m)
        self._front_m = front_m
        events: set[str] = set()
        leader = follower = None
        if c.leader is not None:
            back_m = c.leader.position_m(time_s)
            if back_m < self._length_m:  # still on the path
                leader = Leader(back_m - front_m, c.leader.speed_mps(time_s))
                if front_m >= back_m:
                    events.add("collision")
        if c.follower is not None:
            gap_m = pose_m - (c.ego_front_m if reverse else c.ego_back_m)
            gap_m -= c.follower.position_m(time_s)
            follower = Follower(gap_m, c.follower.speed_mps(time_s))
            if gap_m <= 0.0:
                events.add("collision")
        stops: list[StopPoint] = []
        for light in c.lights:
            phase = light.phase(time_s)
            if phase is StopReason.RED_LIGHT and previous_m < light.s_m <= front_m:
                events.add("red_light_violation")
            if phase is not None and front_m < light.s_m:
                stops.append(StopPoint(light.s_m - front_m, phase))
        for obstacle in c.obstacles:
            if obstacle.present(time_s):
                if front_m >= obstacle.s_m:
                    events.add("collision")
                stops.append(StopPoint(obstacle.s_m - front_m, StopReason.OBSTACLE))
        surroundings = Surroundings(leader, tuple(stops), follower=follower)
        return surroundings, frozenset(events) if events else NO_EVENTS
