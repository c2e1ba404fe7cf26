"""Right of way at junctions: when the SUMO ego gives way, judged as SUMO's own drivers judge it.

A moveToXY ego yields to nobody by itself, so the backend decides it for each junction of the
route. SUMO's junction logic says which incoming lanes have right of way over the ego's
connection (`lane.getFoes(from, to)`: the major road at a priority junction, the right at a
right-before-left one, oncoming traffic for a permissive-green left turn) and which internal
lanes cross it (`lane.getInternalFoes`). (`vehicle.getJunctionFoes` misses the conflict of a
left turn split at an internal junction, the case that matters most.)

Each vehicle is judged by its time window at the junction, as SUMO's junction model
(`MSLink::opened`) judges its approaching foes: it blocks the ego only if it is there while the
ego is — it has not left the junction when the ego arrives, and it arrives before the ego has
left, with the time gap a minor road's driver keeps (SUMO's `jmTimegapMinor`) to spare. A
driver who has waited grows impatient (SUMO's `impatience`, rising with its waiting time by
`--time-to-impatience`): it then counts on a foe with right of way braking for it, so that
foe's arrival is taken that share of the way towards its arrival when braking
(`arrival_with_impatience`). Then:

- the ego **yields** (`YIELD`) while its connection is a minor one now (permissive green 'g',
  minor 'm', right-before-left '=', stop signs…; `MINOR_STATES`) and a vehicle with right of
  way blocks it — unless that vehicle is stopping for its own red light;
- it stops (`CROSSING`) while a vehicle on an internal lane crossing its way blocks it,
  whatever the priorities: a vehicle inside the junction is never counted on to brake, and one
  standing there (a left turn waiting at its internal junction) never leaves in time, as
  SUMO's drivers do not see a moveToXY ego coming until it is in the junction.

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
# When a foe could stop before the junction, SUMO takes its arrival when braking to be this
# much after its arrival at its speed (any large value; a finite one keeps impatience gradual)
# [s].
CAN_STOP_DELAY_S = 30.0


@dataclass(frozen=True, slots=True)
class Window:
    """When the ego reaches the junction and when its back has left it [s from now]."""

    arrival_s: float
    leave_s: float


@dataclass(frozen=True, slots=True)
class Approach:
    """A vehicle coming to (or in) the junction."""

    distance_m: float  # its front to the junction, 0 once inside [m]
    speed_mps: float  # [m/s]
    light: str  # the state of its next traffic light ('' if none)
    clear_m: float  # how far its front goes from the junction's entry (or from where it is,
    #   inside) until its back has left the junction: the passage and its length [m]
    decel_mps2: float  # the braking it can manage (its SUMO decel) [m/s²]

    def stops_for_red(self) -> bool:
        """Whether it stops at its own red light before the junction."""
        return (
            self.distance_m > 0.0
            and self.light in RED_STATES
            and braking_needed(self.distance_m, self.speed_mps) <= self.decel_mps2
        )

    def arrival_s(self) -> float:
        """When it reaches the junction at its present speed [s] (inf while it waits)."""
        if self.speed_mps < MOVING_MPS:
            return math.inf
        return max(self.distance_m, 0.0) / self.speed_mps

    def leave_s(self) -> float:
        """When its back has left the junction at its present speed [s] (inf while it waits)."""
        if self.speed_mps < MOVING_MPS:
            return math.inf
        return (max(self.distance_m, 0.0) + self.clear_m) / self.speed_mps

    def braking_arrival_s(self) -> float:
        """When it reaches the junction if it brakes as hard as it can from now [s]:
        `CAN_STOP_DELAY_S` after `arrival_s` when it could stop before the junction."""
        v, d, b = self.speed_mps, self.distance_m, self.decel_mps2
        if d <= 0.0 or v * v < 2.0 * b * d:
            return self.arrival_s() + (CAN_STOP_DELAY_S if d > 0.0 else 0.0)
        return (v - math.sqrt(v * v - 2.0 * b * d)) / b

    def arrival_with_impatience(self, impatience: float) -> float:
        """Its arrival as a driver with `impatience` (0–1) counts on it: that share of the
        way from its arrival at its speed to its arrival when braking [s]."""
        if impatience <= 0.0:
            return self.arrival_s()
        return (1.0 - impatience) * self.arrival_s() + impatience * self.braking_arrival_s()


def blocks(foe: Approach, ego: Window, gap_s: float, impatience: float = 0.0) -> bool:
    """Whether `foe` is in the junction while the ego is (`ego`'s window): it has not left
    when the ego arrives, and arrives (as a driver with `impatience` counts on it) before the
    ego has left with `gap_s` to spare; a foe stopping at its own red blocks nothing."""
    if foe.stops_for_red() or foe.leave_s() < ego.arrival_s:
        return False
    return foe.arrival_with_impatience(impatience) <= ego.leave_s + gap_s


def must_yield(
    foes: Iterable[Approach], ego: Window, gap_s: float, impatience: float = 0.0
) -> bool:
    """Whether any of `foes` blocks the ego (`blocks`)."""
    return any(blocks(foe, ego, gap_s, impatience) for foe in foes)


def holds_crossing(inside: Iterable[Approach], ego: Window, gap_s: float) -> bool:
    """Whether a vehicle on an internal lane crossing the ego's way holds the ego: one
    standing there (it goes when it sees a gap, blind to the ego), or one moving that is
    there while the ego would be."""
    return any(foe.speed_mps < MOVING_MPS or blocks(foe, ego, gap_s) for foe in inside)


def gives_way(state: str) -> bool:
    """Whether a connection in link state `state` (SUMO's letter) gives way now."""
    return state in MINOR_STATES
