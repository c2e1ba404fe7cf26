"""The ego vehicle as highway-env's junction rules see it, without copying the whole road.

highway-env's `RegulatedRoad` (intersection) checks twice a second, for every pair of
vehicles, whether their constant-speed predictions meet. A plain kinematic `Vehicle` (the
ego the backend drives) predicts itself by `copy.deepcopy(self)`, which copies its `road` —
every vehicle and lane — each time: measured, 18 ms per copy and 60–230 ms per step once
traffic queues. The prediction only steps the copy and reads the road's lane network, so a
copy that shares the road predicts exactly the same; `share_road_in_copies` gives the ego one.
"""

from __future__ import annotations

import copy
from typing import Any


def _deepcopy_sharing_road(self: Any, memo: dict[int, Any]) -> Any:
    """Deep copy of a vehicle that refers to the same road (unless the road is copied too)."""
    memo.setdefault(id(self.road), self.road)
    twin = object.__new__(type(self))
    memo[id(self)] = twin
    for name, value in self.__dict__.items():
        setattr(twin, name, copy.deepcopy(value, memo))
    return twin


def share_road_in_copies(vehicle: Any) -> None:
    """Make `vehicle`'s deep copies share its road (its class becomes a subclass saying so)."""
    cls = type(vehicle)
    if "__deepcopy__" in vars(cls):
        return
    vehicle.__class__ = type(cls.__name__, (cls,), {"__deepcopy__": _deepcopy_sharing_road})
