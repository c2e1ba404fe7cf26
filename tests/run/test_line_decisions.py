"""A line's stop-or-go is decided once: no flip from braking to clearing at the braking limit."""

from __future__ import annotations

import pytest

from localmotion.backends.kinematic import KinematicBackend
from localmotion.config import load_run
from localmotion.plugins import controllers
from localmotion.run import run_episode

FRONT_M = 3.5  # the ego's front ahead of its rear axle [m]
SPEED_MPS = 10.0
DECEL_MPS2 = 4.0  # the ego's braking limit [m/s²]
GREEN_S = 2.0  # the light turns red this long after the start [s]
BUILTIN = (
    "pure_pursuit",
    "pure_pursuit_circle",
    "adaptive_pure_pursuit",
    "regulated_pure_pursuit",
    "stanley",
)


def red_light_run(name: str, red_at_m: float):
    """The ego at 10 m/s; the light turns red when its front is `red_at_m` before the line."""
    line_m = FRONT_M + SPEED_MPS * GREEN_S + red_at_m
    light = {"s_m": line_m, "red_s": 20.0, "green_s": GREEN_S, "amber_s": 0.0, "offset_s": 20.0}
    data = {
        "scenario": {
            "type": "kinematic",
            "path": {"type": "straight", "length_m": 120.0},
            "vehicle": {"type": "bicycle", "max_speed_mps": 15.0, "max_decel_mps2": DECEL_MPS2},
            "initial_speed_mps": SPEED_MPS,
            "time_limit_s": 60.0,
            "dt_s": 0.05,
            "traffic": {"ego_front_m": FRONT_M, "lights": [light]},
        },
        "controller": {"type": name, "target_speed_mps": SPEED_MPS},
    }
    loaded = load_run(data)
    result = run_episode(
        KinematicBackend(), loaded.scenario, controllers().get(name).cls(loaded.controller)
    )
    return result, line_m


@pytest.mark.parametrize("name", BUILTIN)
@pytest.mark.parametrize("red_at_m", [13.5, 13.7])
def test_red_at_the_braking_limit_stops_before_the_line(name: str, red_at_m: float) -> None:
    # Stopping from 10 m/s at 4 m/s² takes 12.5 m: with the 1 m margin these reds appear
    # just within reach. Decided anew each tick, the ego braked to 0.1–0.5 m/s inside the
    # margin, found stopping there beyond its braking limit and crossed on red at ~2 m/s.
    result, line_m = red_light_run(name, red_at_m)
    events = [event for _, event in result.log.events]
    assert "red_light_violation" not in events
    cols = result.log.columns()
    stopped = cols["speed_mps"] < 0.05
    assert stopped.any()
    first_stop = int(stopped.argmax())
    assert cols["progress_m"][first_stop] + FRONT_M < line_m
    assert result.status.value == "goal", result.error  # and it went on at green
