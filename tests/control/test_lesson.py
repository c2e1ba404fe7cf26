"""The lesson's set-ups reproduce the lesson's numbers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from localmotion.backends.kinematic import KinematicBackend, KinematicScenario
from localmotion.backends.kinematic.backend import OffsetConfig
from localmotion.backends.kinematic.builtin import LESSON_SCENARIO
from localmotion.backends.kinematic.shapes import StraightPath
from localmotion.control import UnicycleConfig
from localmotion.plugins import controllers
from localmotion.run import run_episode


def _controller(name: str, **fields):
    entry = controllers().get(name)
    return entry.cls(entry.config(**fields))


# The lesson's demo: the sinusoid y = 1.8·sin(0.22x), 500 points over x in [0, 25], from
# (-2, -2, 0.2) at 1.5 m/s; wheelbase 0.33 m, κmax 1.6 1/m, δmax 32°, dt 0.02 s,
# L_d = clip(0.8 + 0.8·|v|, 0.8, 3.5).
DT_S, WHEELBASE_M, SPEED_MPS = 0.02, 0.33, 1.5
KAPPA_MAX_1PM, DELTA_MAX_RAD = 1.6, math.radians(32.0)
LOOKAHEAD_M = min(3.5, max(0.8, 0.8 + 0.8 * SPEED_MPS))


def _closest_arclength(points: np.ndarray, x: float, y: float) -> float:
    """s_c: the arclength of the point of the polyline closest to (x, y), every segment
    searched in turn (the first of equally close ones) [m]."""
    a, b = points[:-1], points[1:]
    ab = b - a
    t = np.clip(((x - a[:, 0]) * ab[:, 0] + (y - a[:, 1]) * ab[:, 1]) / (ab**2).sum(1), 0, 1)
    distance = np.hypot(a[:, 0] + t * ab[:, 0] - x, a[:, 1] + t * ab[:, 1] - y)
    i = int(np.argmin(distance))
    seg = np.hypot(ab[:, 0], ab[:, 1])
    return float(seg[:i].sum() + t[i] * seg[i])


def _point_at_arclength(points: np.ndarray, s_m: float) -> tuple[float, float]:
    """The polyline's point at arclength `s_m`, clamped to its end points [m]."""
    seg = np.hypot(*np.diff(points, axis=0).T)
    s_vertex = np.concatenate([[0.0], np.cumsum(seg)])
    if s_m <= 0.0:
        return float(points[0, 0]), float(points[0, 1])
    if s_m >= s_vertex[-1]:
        return float(points[-1, 0]), float(points[-1, 1])
    j = int(np.searchsorted(s_vertex, s_m, side="right") - 1)
    t = (s_m - s_vertex[j]) / seg[j]
    return tuple((1.0 - t) * points[j] + t * points[j + 1])


def _lesson_reference(ticks: int) -> tuple[np.ndarray, np.ndarray]:
    """The lesson's loop from its equations: (x, y, yaw) at ticks 0..ticks-1, and s_c at each.

    Each tick: s_c by the full search, the aim at s_c + L_d (clamped to the final waypoint),
    κ = 2·y_r/(x_r² + y_r²) clipped to κmax, δ = atan(L·κ) clipped to δmax, then forward
    Euler on the kinematic bicycle, the yaw wrapped to [-π, π).
    """
    points = np.column_stack(
        [np.linspace(0.0, 25.0, 500), 1.8 * np.sin(0.22 * np.linspace(0.0, 25.0, 500))]
    )
    x, y, yaw = -2.0, -2.0, 0.2
    poses, progress = [], []
    for _ in range(ticks):
        poses.append((x, y, yaw))
        s_c = _closest_arclength(points, x, y)
        progress.append(s_c)
        aim_x, aim_y = _point_at_arclength(points, s_c + LOOKAHEAD_M)
        dx, dy = aim_x - x, aim_y - y
        x_r = math.cos(yaw) * dx + math.sin(yaw) * dy
        y_r = -math.sin(yaw) * dx + math.cos(yaw) * dy
        ell = math.hypot(x_r, y_r)
        kappa = 0.0 if ell <= 1e-9 else 2.0 * y_r / (ell * ell)
        kappa = max(-KAPPA_MAX_1PM, min(KAPPA_MAX_1PM, kappa))
        delta = max(-DELTA_MAX_RAD, min(DELTA_MAX_RAD, math.atan(WHEELBASE_M * kappa)))
        x, y, yaw = (
            x + SPEED_MPS * math.cos(yaw) * DT_S,
            y + SPEED_MPS * math.sin(yaw) * DT_S,
            (yaw + SPEED_MPS / WHEELBASE_M * math.tan(delta) * DT_S + math.pi) % (2 * math.pi)
            - math.pi,
        )
    return np.array(poses), np.array(progress)


def test_the_lesson_demo_tick_by_tick_until_the_goal_logic_can_act() -> None:
    scenario = KinematicScenario.model_validate(LESSON_SCENARIO)
    controller = _controller("pure_pursuit")
    result = run_episode(KinematicBackend(), scenario, controller)
    cols = result.log.columns()
    ours = np.column_stack([cols["x_m"], cols["y_m"], cols["yaw_rad"]])
    reference, progress = _lesson_reference(len(ours))
    # The goal logic can act once the path left is within the stopping distance from cruise,
    # v²/(2·a): the follower then slows below the lesson's constant speed.
    length_m = result.path.length_m
    braking_m = SPEED_MPS**2 / (2.0 * controller.config.goal_decel_mps2)
    first = int(np.argmax(length_m - progress < braking_m))
    assert first > 900  # past tick 887, where s_c + L_d first passes the path's end
    assert np.any(progress[:first] + LOOKAHEAD_M > length_m)
    assert np.max(np.abs(ours[: first + 1] - reference[: first + 1])) <= 1e-12
    assert np.all(cols["lookahead_m"][:first] == pytest.approx(LOOKAHEAD_M))
    assert result.status.value == "goal"


def test_straight_line_error_follows_the_linearised_dynamics() -> None:
    speed, lookahead, e0, dt = 1.0, 2.0, 0.05, 0.005
    scenario = KinematicScenario(
        path=StraightPath(length_m=60.0),
        vehicle=UnicycleConfig(max_speed_mps=2.0),
        initial_offset=OffsetConfig(lateral_m=e0),
        initial_speed_mps=speed,
        dt_s=dt,
        time_limit_s=10.0,
    )
    controller = _controller(
        "pure_pursuit",
        target_speed_mps=speed,
        lookahead_m=lookahead,
        lookahead_gain_s=0.0,
        max_lookahead_m=lookahead,
    )
    cols = run_episode(KinematicBackend(), scenario, controller).log.columns()
    t, e = cols["time_s"], cols["cross_track_m"]
    assert t[-1] == pytest.approx(10.0)
    # ë + (2v/L)ė + (2v²/L²)e = 0 with e(0) = e0, ė(0) = 0: roots -a ± i·b, a = b = v/L.
    a = b = speed / lookahead
    linear = e0 * np.exp(-a * t) * (np.cos(b * t) + (a / b) * np.sin(b * t))
    assert np.max(np.abs(e - linear)) < 0.03 * e0
    # ω_n = √2·v/L_d, ζ = 1/√2: the error overshoots zero once, by e^(-π) of e0 at most.
    assert e.min() < 0 and abs(e.min()) < 0.05 * e0
    assert math.isclose(a**2 + b**2, 2 * speed**2 / lookahead**2)
