"""The compiled single-track step, piece by piece: ns per call of each, compiled as the loop
compiles it (`kernel._compiled`, inlined where the loop inlines it).

    python bench/dynamics_pieces.py [--repeats 5] [--calls 2000000]

Each piece runs in a compiled loop of `calls` calls, its inputs moved a little every call
(so no call is hoisted), for the BMW 320i at 20 m/s: `steady_steer_rad` (the curvature-to-
steering map), `lateral_system`, `exponential` (with the lateral system it takes),
`_lateral_step`, and the whole period `advance`; `empty` is the loop alone and `cos+sin` the
math library's pair, for scale. CPU time, the fastest of `repeats`.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable

import harness
import numpy as np

from localmotion.control import SingleTrackConfig
from localmotion.control.dynamics import (
    SINGLE_TRACK,
    _lateral_step,
    advance,
    exponential,
    lateral_system,
    model_parameters,
    parameter_values,
    plant,
)
from localmotion.control.vehicle import steady_steer_rad
from localmotion.run import kernel
from localmotion.run.compiled_vehicle import REBOUND

SPEED_MPS = 20.0


def _nudge(k: int) -> float:
    """A small input that changes every call."""
    return 0.01 + 1e-9 * k


def empty(values, steering, calls: int) -> float:
    total = 0.0
    for k in range(calls):
        total += _nudge(k)
    return total


def library_cos_sin(values, steering, calls: int) -> float:
    total = 0.0
    for k in range(calls):
        total += math.cos(_nudge(k)) + math.sin(_nudge(k))
    return total


def steering_map(values, steering, calls: int) -> float:
    total = 0.0
    for k in range(calls):
        total += steady_steer_rad(_nudge(k), steering, SPEED_MPS)
    return total


def system(values, steering, calls: int) -> float:
    p, total = model_parameters(values), 0.0
    for k in range(calls):
        a11, _, _, a22, b1, _ = lateral_system(p, SPEED_MPS + _nudge(k), _nudge(k))
        total += a11 + a22 + b1
    return total


def system_exponential(values, steering, calls: int) -> float:
    p, total = model_parameters(values), 0.0
    for k in range(calls):
        a11, a12, a21, a22, _, _ = lateral_system(p, SPEED_MPS + _nudge(k), _nudge(k))
        e = exponential(a11, a12, a21, a22, 0.02)
        total += e[0] + e[3]
    return total


def lateral_step(values, steering, calls: int) -> float:
    p, total = model_parameters(values), 0.0
    for k in range(calls):
        x = (1.0, 2.0, 0.03 + _nudge(k), SPEED_MPS, 0.5, 0.2, 0.001, 0.0, 0.0)
        y = _lateral_step(x, (0.01, 0.1), p, 0.02, (0.5, math.cos(0.5), math.sin(0.5)))
        total += y[0] + y[1] + y[4] + y[5] + y[6]
    return total


def period(values, steering, calls: int) -> float:
    p, total = model_parameters(values), 0.0
    for k in range(calls):
        yaw = 0.5 + _nudge(k)
        state = (1.0, 2.0, yaw, SPEED_MPS, 0.03, 0.2, 0.001)
        heading = (math.cos(yaw), math.sin(yaw))
        targets = (SPEED_MPS + 0.1, 0.031)
        x, _ = advance(p, SINGLE_TRACK, (0.02, 0.0), state, (0.0, 0.0), targets, 0.02, heading)
        total += x[0] + x[1] + x[2] + x[5] + x[6]
    return total


PIECES: dict[str, Callable[..., float]] = {
    "empty": empty,
    "cos+sin": library_cos_sin,
    "steady_steer_rad": steering_map,
    "lateral_system": system,
    "lateral_system + exponential": system_exponential,
    "_lateral_step": lateral_step,
    "advance": period,
}


def measure(args: argparse.Namespace) -> harness.Figures:
    """ns per call of every piece."""
    model = plant(SingleTrackConfig())
    values = np.array(parameter_values(model.params))
    memo = kernel._compiled(list(PIECES.values()), dict(REBOUND), {})
    figures: harness.Figures = {}
    for name, piece in PIECES.items():
        compiled = memo[id(piece)]
        compiled(values, model.steering_map, 10)  # compiled first

        def run(compiled: Callable[..., float] = compiled) -> Callable[[], int]:
            def calls() -> int:
                compiled(values, model.steering_map, args.calls)
                return args.calls

            return calls

        figures[f"{name} [ns]"] = harness.best_of(run, args.repeats) * 1e3
    return figures


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--calls", type=int, default=2_000_000)
    harness.main(parser, measure)
