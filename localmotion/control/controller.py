"""The interface every controller plugin implements."""

from __future__ import annotations

import inspect
from functools import cache
from typing import ClassVar, Protocol, runtime_checkable

from pydantic import BaseModel, ConfigDict

from localmotion.control.types import Command, VehicleSpec, VehicleState
from localmotion.geometry import Path


class ControllerConfig(BaseModel):
    """Base for controller configs: subclasses set `type: Literal["their_name"]`.

    Floats must be finite; a field that takes inf (for "no limit") says so with
    `Field(allow_inf_nan=True, gt=0)` (the bound keeps NaN out).
    """

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    type: str


@runtime_checkable
class Controller(Protocol):
    """Maps the vehicle state to a `Command` each tick; never touches a simulator.

    A controller class has a nested pydantic `Config` (a `ControllerConfig` whose `type`
    literal is the controller's registered name) and is built as `cls(config)`.

    Optional class attributes, read through the registry's `ControllerEntry`:
    `speed_field: ClassVar[str | None] = None` — the `Config` field that is the controller's
    cruise speed [m/s], which a benchmark's `speeds_mps` sets; `reverses: ClassVar[bool] =
    True` — False for a controller that cannot drive the reversing sections of paths with
    cusps (the conformance check then leaves such paths out); `compiled_law:
    ClassVar[CompiledLaw | None] = None` — its law as the compiled kinematic engine runs it;
    `reads_progress: ClassVar[bool] = False` — True for a `compute(state, progress=None)`
    that takes the episode loop's progress at `state` (a `localmotion.geometry.Progress`)
    instead of searching the path again.
    """

    Config: ClassVar[type[ControllerConfig]]

    def reset(self, path: Path, vehicle: VehicleSpec) -> None:
        """Start tracking `path` with `vehicle`; forget all previous progress."""
        ...

    def compute(self, state: VehicleState) -> Command:
        """The command for this tick."""
        ...


@cache  # asked once an episode; a class's answer does not change
def reads_progress(controller_cls: type) -> bool:
    """Whether a controller class's `compute` takes the episode loop's progress
    (`compute(state, progress=...)`): it declares `reads_progress`, and its `compute` has
    that parameter (a subclass may override `compute` without it)."""
    if not getattr(controller_cls, "reads_progress", False):
        return False
    compute = getattr(controller_cls, "compute", None)
    return callable(compute) and "progress" in inspect.signature(compute).parameters
