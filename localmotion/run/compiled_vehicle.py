"""The dynamic vehicle models in the compiled loop (`localmotion.run.kernel`).

`advance` is the loop's vehicle step for `kinematic_single_track` and `single_track`: it runs
`localmotion.control.dynamics.advance`, the scalar model's own code, with the project's
restatement of CommonRoad's right-hand sides (`dynamics.single_track_rates`), compiled by
numba as they are, the parameter record rebuilt from the episode's `p` (`kernel.CAR_AT` on).
`kernel_values` lays a dynamic vehicle out in `p`.
"""

from __future__ import annotations

from typing import Any

from localmotion.control.dynamics import (
    DynamicConfig,
    model_parameters,
    parameter_values,
    plant,
    single_track_rates,
)
from localmotion.control.dynamics import advance as model_advance
from localmotion.geometry.arrays import wrap
from localmotion.run.kernel import CAR_AT, PARAMS, STEERING_MAP

_DT, _MODEL, _SUBSTEP = PARAMS.index("dt_s"), PARAMS.index("model"), PARAMS.index("substep_s")


def advance(p, state, c: float, s: float, speed: float, steer: float, kappa: float) -> None:
    """The dynamic model's period, in place, towards `speed` and `steer` (`kernel._step`'s
    targets; `c`, `s`: of the yaw; the curvature `kappa` is the kinematic models', unused)."""
    dt = p[_DT]
    params = model_parameters(p, CAR_AT)  # read in place: no view of `p`
    now = (state[0], state[1], state[2], state[3], state[5], state[6], state[7])
    steps = (p[_SUBSTEP], 0.0)  # no drift model here: no wheels' rate
    targets = (speed, steer)
    x, _ = model_advance(params, int(p[_MODEL]), steps, now, (0.0, 0.0), targets, dt, (c, s))
    state[0], state[1], state[2], state[3] = x[0], x[1], wrap(x[2]), x[3]
    state[4] = state[4] + dt
    state[5], state[6], state[7] = x[4], x[5], x[6]


# Names rebound in the compiled model's code: the right-hand side of the two models the loop
# runs (numba cannot reach the drift model's, CommonRoad's own, through its module).
REBOUND = {"right_hand_side": single_track_rates}


def kernel_values(vehicle: DynamicConfig) -> tuple[dict[str, float], tuple[float, ...]]:
    """A dynamic vehicle's entries of `kernel.PARAMS` and its parameters (from `CAR_AT`)."""
    model = plant(vehicle)
    values: dict[str, Any] = {
        "wheelbase_m": model.car.wheelbase_m,
        "max_steer_rad": model.steering.max_steer_rad,
        "max_steer_rate_radps": model.steering.max_steer_rate_radps,
        "model": float(model.kind),
        **dict(zip(STEERING_MAP, model.steering_map[1:], strict=True)),
        "substep_s": vehicle.substep_s,
    }
    return values, parameter_values(model.params)
