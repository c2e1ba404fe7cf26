"""Cusps: where a path reverses its direction of travel, as in a parking manoeuvre.

The direction of travel is declared by the path (`Path.cusp_vertices`): it is driven forwards
from its start and flips at every cusp. The waypoints of a reversing section run in the
direction the vehicle moves, so its tangent points out of the vehicle's rear. A sharp corner is
a corner: only a caller that asks for it (`near_reversals`) reads cusps from the geometry, and
then only where the path nearly turns back on itself.
"""

from __future__ import annotations

import itertools
import math
import weakref
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from localmotion.geometry.path import Path, ProgressTracker, Projection
from localmotion.geometry.polyline import arclengths

NEAR_REVERSAL_RAD = 5.0 * math.pi / 6.0  # default turn read as a reversal: 150° [rad]
MIN_REVERSAL_RAD = 3.0 * math.pi / 4.0  # the least turn that may be read as one: 135° [rad]
MIN_SECTION_M = 0.1  # a back-and-forth shorter than this is noise, not a manoeuvre [m]
SWITCH_M = 1.0  # a tracker moves on to the next section within this of a section's end [m]


@dataclass(frozen=True, slots=True)
class PathSection:
    """A stretch of a path between cusps, driven in one direction."""

    path: Path  # the section's waypoints, in the direction of travel
    s_start_m: float  # arclength of the section's start on the whole path [m]
    reverse: bool  # driven backwards (the vehicle's rear leads)


def near_reversals(
    waypoints_m: ArrayLike,
    min_turn_rad: float = NEAR_REVERSAL_RAD,
    min_section_m: float = MIN_SECTION_M,
) -> list[float]:
    """Arclengths [m] of the waypoints where a polyline nearly turns back on itself.

    A waypoint counts when the segments on either side differ in direction by more than
    `min_turn_rad`, at least `MIN_REVERSAL_RAD` (135°): a sharper corner than that is still a
    corner. Reversals closer than `min_section_m` to the start, to the end or to each other
    are dropped (pairs of close ones both): such jitter is noise in the waypoints. Repeated
    points count as one. For `Path(waypoints, cusps_m=near_reversals(waypoints))`.
    """
    if min_turn_rad < MIN_REVERSAL_RAD:
        raise ValueError(
            f"min_turn_rad: {min_turn_rad!r} reads a corner as a reversal; at least "
            f"{MIN_REVERSAL_RAD:.4f} rad (135°)"
        )
    points = np.asarray(waypoints_m, dtype=float)
    deltas = np.diff(points, axis=0)
    moving = np.hypot(deltas[:, 0], deltas[:, 1]) > 0.0
    points = points[np.concatenate([[True], moving])]
    s = arclengths(points)
    deltas = np.diff(points, axis=0)
    heading = np.arctan2(deltas[:, 1], deltas[:, 0])
    turn = np.abs((np.diff(heading) + math.pi) % (2.0 * math.pi) - math.pi)
    kept: list[int] = []
    for k in (np.flatnonzero(turn > min_turn_rad) + 1).tolist():
        if s[k] - (s[kept[-1]] if kept else 0.0) < min_section_m:
            if kept:
                kept.pop()
            continue
        kept.append(k)
    while kept and s[-1] - s[kept[-1]] < min_section_m:
        kept.pop()
    return [float(s[k]) for k in kept]


def cusp_arclengths(path: Path) -> list[float]:
    """Arclengths of the path's declared cusps [m]."""
    return [float(path.s_m[k]) for k in path.cusp_vertices]


# Each path's sections, split once: every tracker of a path tracks the same section objects,
# so one tracker's progress on a section is recognisably another's (`Progress.section`).
_SECTIONS: weakref.WeakKeyDictionary[Path, list[PathSection]] = weakref.WeakKeyDictionary()


def split_at_cusps(path: Path) -> list[PathSection]:
    """The path's sections between its declared cusps, alternately forwards and in reverse.

    A path without cusps is one forward section holding the path itself (the same object).
    Each section's arclengths are the whole path's measured from the section's start, so a
    section's `length_m` is exactly the difference of the whole path's arclengths at its ends.
    The sections are the same objects at every call for the same path.
    """
    if not path.cusp_vertices:  # not kept: the entry would hold its own key alive
        return [PathSection(path, 0.0, False)]
    sections = _SECTIONS.get(path)
    if sections is None:
        bounds = [0, *path.cusp_vertices, len(path) - 1]
        sections = [
            PathSection(path.sub_path(a, b), float(path.s_m[a]), k % 2 == 1)
            for k, (a, b) in enumerate(itertools.pairwise(bounds))
        ]
        _SECTIONS[path] = sections
    return list(sections)


class Progress(NamedTuple):
    """A vehicle's progress at one tick, as a `SectionTracker` found it: computed once by
    whoever tracks the path (the episode loop) and handed to whoever needs it (a path
    follower, its law) instead of searching again."""

    section: Path  # the section it lies on (`PathSection.path`, the same object)
    whole: Projection  # on the whole path
    local: Projection  # on the section


class SectionTracker:
    """Follows a vehicle's progress along a path with cusps, one section at a time.

    With `reverses` False the whole path is one forward section, its cusps ignored. Within a
    section it is a `ProgressTracker`. It moves on to the next section when told to
    (`advance`), or, given the vehicle's speed, once the vehicle is within `switch_m` of the
    section's end and moving in the next section's direction. `update` returns the projection
    on the whole path; `local` holds the one on the current section.
    """

    def __init__(
        self, path: Path, reverses: bool = True, window_m: float = 10.0, switch_m: float = SWITCH_M
    ) -> None:
        self.path = path
        self.sections = split_at_cusps(path) if reverses else [PathSection(path, 0.0, False)]
        self.window_m = window_m
        self.switch_m = switch_m
        self.local: Projection | None = None  # the last projection on the current section
        self._enter(0)
        self._first_vertex = [0]
        for section in self.sections[:-1]:
            self._first_vertex.append(self._first_vertex[-1] + len(section.path) - 1)

    def _enter(self, index: int) -> None:
        """Start tracking section `index` (acquired at the next update)."""
        self.index = index
        self.section: PathSection = self.sections[index]  # the section being tracked
        self.is_last: bool = index + 1 == len(self.sections)  # whether it is the path's last
        self._tracker = ProgressTracker(self.section.path, self.window_m)

    def reset(self) -> None:
        """Back to the first section; the next update acquires it again."""
        self._enter(0)
        self.local = None

    def advance(self) -> None:
        """Move on to the next section (acquired at the next update)."""
        if self.is_last:
            raise IndexError("SectionTracker.advance(): already on the last section")
        self._enter(self.index + 1)

    def update(
        self,
        x_m: float,
        y_m: float,
        speed_mps: float | None = None,
        given: Progress | None = None,
    ) -> Projection:
        """Projection of (x, y) on the whole path, continuing from the previous one.

        With `speed_mps` (signed, negative reversing), switches sections on its own.
        `lateral_m` and `beyond_m` are measured on the current section: past a cusp, against
        the line of the section's end segment. `given`: the progress at (x, y) that another
        tracker of the path found; taken as this update's where it lies on this tracker's
        section (the trackers then search the same way from the same place).
        """
        if given is not None and given.section is self.section.path:
            self._tracker.last = self.local = given.local
            return given.whole
        local = self._tracker.update(x_m, y_m)
        if speed_mps is not None and not self.is_last:
            reverse_next = self.sections[self.index + 1].reverse
            moving_on = speed_mps < 0.0 if reverse_next else speed_mps > 0.0
            if moving_on and self.section.path.length_m - local.s_m <= self.switch_m:
                self.advance()
                local = self._tracker.update(x_m, y_m)
        self.local = local
        if self.index == 0:
            return local
        return Projection(
            local.x_m,
            local.y_m,
            self.section.s_start_m + local.s_m,
            self._first_vertex[self.index] + local.segment,
            local.distance_m,
            local.lateral_m,
            local.beyond_m,
        )

    def progress(self, x_m: float, y_m: float, speed_mps: float | None = None) -> Progress:
        """`update`, as the `Progress` to hand on."""
        whole = self.update(x_m, y_m, speed_mps)
        # tuple.__new__: a third of the named tuple's own constructor's time, every tick
        return tuple.__new__(Progress, (self.section.path, whole, self.local))

    def travel_heading(self) -> float:
        """Direction the vehicle should face at the last update [rad]: that of the segment
        holding the closest point, flipped by π on a section driven in reverse."""
        if self.local is None:
            raise RuntimeError("SectionTracker.travel_heading() before update()")
        heading = self.section.path.segment_heading_rad[self.local.segment]
        return heading + math.pi if self.section.reverse else heading
