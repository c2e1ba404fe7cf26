"""Cusps: where a path reverses its direction of travel, as in a parking manoeuvre.

A path is driven forwards from its start and its direction of travel flips at every cusp: a
vertex where consecutive segment directions turn by more than `min_turn_rad` (default 90°).
The waypoints of a reversing section run in the direction the vehicle moves, so its tangent
points out of the vehicle's rear.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

from localmotion.geometry.path import Path, ProgressTracker, Projection

CUSP_TURN_RAD = math.pi / 2  # a vertex turning by more than this reverses the travel [rad]
MIN_SECTION_M = 0.1  # a back-and-forth shorter than this is noise, not a manoeuvre [m]


@dataclass(frozen=True, slots=True)
class PathSection:
    """A stretch of a path between cusps, driven in one direction."""

    path: Path  # the section's waypoints, in the direction of travel
    s_start_m: float  # arclength of the section's start on the whole path [m]
    reverse: bool  # driven backwards (the vehicle's rear leads)


def cusp_vertices(
    path: Path, min_turn_rad: float = CUSP_TURN_RAD, min_section_m: float = MIN_SECTION_M
) -> list[int]:
    """Indices of the path's vertices where its direction of travel reverses.

    A vertex is a cusp when the segments on either side of it differ in direction by more than
    `min_turn_rad`. Cusps closer than `min_section_m` to the start, to the end or to each
    other are dropped (pairs of close cusps both): such jitter is noise in the waypoints.
    """
    deltas = np.diff(path.points, axis=0)
    heading = np.arctan2(deltas[:, 1], deltas[:, 0])
    turn = np.abs((np.diff(heading) + math.pi) % (2.0 * math.pi) - math.pi)
    candidates = (np.flatnonzero(turn > min_turn_rad) + 1).tolist()
    s = path.s_m
    kept: list[int] = []
    for k in candidates:
        if s[k] - (s[kept[-1]] if kept else 0.0) < min_section_m:
            if kept:
                kept.pop()
            continue
        kept.append(k)
    while kept and path.length_m - s[kept[-1]] < min_section_m:
        kept.pop()
    return kept


def cusp_arclengths(
    path: Path, min_turn_rad: float = CUSP_TURN_RAD, min_section_m: float = MIN_SECTION_M
) -> list[float]:
    """Arclengths of the path's cusps [m] (see `cusp_vertices`)."""
    return [float(path.s_m[k]) for k in cusp_vertices(path, min_turn_rad, min_section_m)]


def split_at_cusps(
    path: Path, min_turn_rad: float = CUSP_TURN_RAD, min_section_m: float = MIN_SECTION_M
) -> list[PathSection]:
    """The path's sections between cusps, alternately forwards and in reverse.

    A path without cusps is one forward section holding the path itself (the same object).
    Each section's arclengths are the whole path's measured from the section's start, so a
    section's `length_m` is exactly the difference of the whole path's arclengths at its ends:
    the lengths `cusp_vertices` compared with `min_section_m` are the sections' lengths.
    """
    cusps = cusp_vertices(path, min_turn_rad, min_section_m)
    if not cusps:
        return [PathSection(path, 0.0, False)]
    bounds = [0, *cusps, len(path) - 1]
    return [
        PathSection(path.sub_path(a, b), float(path.s_m[a]), k % 2 == 1)
        for k, (a, b) in enumerate(itertools.pairwise(bounds))
    ]


class SectionTracker:
    """Follows a vehicle's progress along a path with cusps, one section at a time.

    Within a section it is a `ProgressTracker`. It moves on to the next section when told to
    (`advance`), or, given the vehicle's speed, once the vehicle is within `switch_m` of the
    section's end and moving in the next section's direction. `update` returns the projection
    on the whole path; `local` holds the one on the current section.
    """

    def __init__(
        self,
        path: Path,
        min_turn_rad: float | None = CUSP_TURN_RAD,
        window_m: float = 10.0,
        switch_m: float = 1.0,
    ) -> None:
        self.path = path
        self.sections = (
            [PathSection(path, 0.0, False)]
            if min_turn_rad is None
            else split_at_cusps(path, min_turn_rad)
        )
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

    def update(self, x_m: float, y_m: float, speed_mps: float | None = None) -> Projection:
        """Projection of (x, y) on the whole path, continuing from the previous one.

        With `speed_mps` (signed, negative reversing), switches sections on its own.
        `lateral_m` and `beyond_m` are measured on the current section: past a cusp, against
        the line of the section's end segment.
        """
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

    def travel_heading(self) -> float:
        """Direction the vehicle should face at the last update [rad]: that of the segment
        holding the closest point, flipped by π on a section driven in reverse."""
        if self.local is None:
            raise RuntimeError("SectionTracker.travel_heading() before update()")
        heading = self.section.path.segment_heading_rad[self.local.segment]
        return heading + math.pi if self.section.reverse else heading
