"""Right of way at junctions: when the SUMO ego gives way, from SUMO's own junction logic.

A moveToXY ego yields to nobody by itself, so the backend decides it for each junction of the
route. SUMO's junction logic says which incoming lanes have right of way over the ego's
connection (`lane.getFoes(from, to)`: the major road at a priority junction, the right at a
right-before-left one, oncoming traffic for a permissive-green left turn) and which internal
lanes cross it (`lane.getInternalFoes`). (`vehicle.getJunctionFoes` misses the conflict of a
left turn split at an internal junction, the case that matters most.) Then:

- the ego **yields** (`YIELD`) while its connection is a minor one now (permissive green 'g',
  minor 'm', right-before-left '=', stop signs…; `MINOR_STATES`) and a vehicle with right of
  way would reach the junction before the ego has left it, with `yield_gap_s` to spare —
  unless that vehicle is stopping for its own red light;
- it stops (`CROSSING`) while a vehicle is on an internal lane crossing its way, whatever
  the priorities, moving or standing: SUMO's drivers do not see a moveToXY ego coming until it
  is in the junction, so one standing there (a left turn waiting at its internal junction) is
  not waiting for the ego and goes when it sees a gap.

Both stop at the connection's waiting point: the stop line, or for a left turn split at an
internal junction, that internal junction (where SUMO's drivers wait too).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

from localmotion.control.traffic import braking_needed

# Link states that give way to the junction's foes: permissive green, minor, blinking off,
# right before left ('='), stop ('s'), all-way stop ('w'), zipper ('Z').
MINOR_STATES = frozenset("gmo=swZ")
RED_STATES = frozenset("ru")
MOVING_MPS = 0.5  # a vehicle slower than this is waiting, not coming [m/s]
FOE_DECEL_MPS2 = 4.5  # braking a foe can manage (SUMO's default decel) [m/s²]


@dataclass(frozen=True, slots=True)
class Approach:
    """A vehicle with right of way over the ego, coming to (or in) the junction."""

    distance_m: float  # its front to the junction, 0 once inside [m]
    speed_mps: float  # [m/s]
    light: str  # the state of its next traffic light ('' if none)

    def stops_for_red(self) -> bool:
        """Whether it stops at its own red light before the junction."""
        return (
            self.distance_m > 0.0
            and self.light in RED_STATES
            and braking_needed(self.distance_m, self.speed_mps) <= FOE_DECEL_MPS2
        )

    def arrival_s(self) -> float:
        """When it reaches the junction at its present speed [s] (inf while it waits)."""
        if self.speed_mps < MOVING_MPS:
            return math.inf
        return max(self.distance_m, 0.0) / self.speed_mps


def must_yield(foes: Iterable[Approach], ego_clears_s: float, yield_gap_s: float) -> bool:
    """Whether a vehicle with right of way arrives before the ego has cleared the junction
    (in `ego_clears_s`) with `yield_gap_s` to spare."""
    return any(
        not foe.stops_for_red() and foe.arrival_s() < ego_clears_s + yield_gap_s for foe in foes
    )


def gives_way(state: str) -> bool:
    """Whether a connection in link state `state` (SUMO's letter) gives way now."""
    return state in MINOR_STATES
