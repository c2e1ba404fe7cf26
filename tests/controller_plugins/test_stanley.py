"""stanley: converges from a lateral offset and holds a circle at steady state."""

from __future__ import annotations

import math

import numpy as np
import pytest

from localmotion.backends.kinematic import KinematicBackend, KinematicScenario
from localmotion.backends.kinematic.backend import OffsetConfig
from localmotion.backends.kinematic.shapes import CirclePath, StraightPath
from localmotion.control import BicycleConfig, UnicycleConfig, VehicleState
from localmotion.geometry import Path, Pose2D
from localmotion.plugins import controllers
from localmotion.run import run_episode

VEHICLES = [BicycleConfig(), UnicycleConfig()]
# Measured: from 1 m off, |e| < 5e-5 m once 10 m along (both vehicles); on the 5 m circle the
# steady cross-track error is 0.006 m (bicycle: the rear axle runs inside the front axle's
# circle, by about L²/(2R) = 0.011 m) and 0.005 m (unicycle, polyline chords).
CONVERGED_BOUND_M = 1e-3
CIRCLE_BOUND_M = 0.02


def _stanley(**fields: object):
    entry = controllers().get("stanley")
    return entry.cls(entry.config(target_speed_mps=2.0, **fields))


@pytest.mark.parametrize("yaw_rate_gain_s", [0.0, 0.1])
@pytest.mark.parametrize("vehicle", VEHICLES, ids=lambda v: v.type)
def test_converges_from_a_lateral_offset_on_a_straight_line(vehicle, yaw_rate_gain_s) -> None:
    scenario = KinematicScenario(
        path=StraightPath(length_m=30.0),
        vehicle=vehicle,
        initial_offset=OffsetConfig(lateral_m=1.0),
        time_limit_s=40.0,
    )
    result = run_episode(KinematicBackend(), scenario, _stanley(yaw_rate_gain_s=yaw_rate_gain_s))
    assert result.status.value == "goal", result.error
    cols = result.log.columns()
    s, e = cols["progress_m"], cols["cross_track_m"]
    assert e[0] == pytest.approx(1.0)
    assert np.max(np.abs(e[s > 10.0])) < CONVERGED_BOUND_M
    assert e.min() > -0.15  # overshoot below 15 % of the initial offset


@pytest.mark.parametrize("vehicle", VEHICLES, ids=lambda v: v.type)
def test_tracks_the_circle_at_steady_state(vehicle) -> None:
    shape = CirclePath()
    scenario = KinematicScenario(path=shape, vehicle=vehicle, time_limit_s=40.0)
    result = run_episode(KinematicBackend(), scenario, _stanley())
    assert result.status.value == "goal", result.error
    cols = result.log.columns()
    s = cols["progress_m"]
    steady = (s > 0.25 * result.path.length_m) & (s < 0.9 * result.path.length_m)
    assert steady.sum() > 300
    assert np.max(np.abs(cols["cross_track_m"][steady])) < CIRCLE_BOUND_M
    assert np.max(np.abs(cols["heading_error_rad"][steady])) < 0.02
    assert np.max(np.abs(cols["speed_mps"][steady])) == pytest.approx(2.0)


def test_steers_towards_the_path_through_the_front_axle() -> None:
    # Parallel to the path but 0.5 m to its right, heading along it: a positive curvature
    # (left) with δ = atan(k·e/(k_soft + v)) exactly, since ψ = 0 on a straight.
    vehicle = BicycleConfig()
    controller = _stanley(gain=2.0, softening_mps=1.0)
    controller.reset(Path([(-5.0, 0.0), (20.0, 0.0)]), vehicle.spec())
    command = controller.compute(VehicleState(Pose2D(0.0, -0.5, 0.0), 1.0, 0.0))
    steer = math.atan(2.0 * 0.5 / (1.0 + 1.0))
    assert command.curvature_1pm == pytest.approx(math.tan(steer) / vehicle.wheelbase_m)
    # The reference point is the front axle, a wheelbase ahead of the rear axle.
    assert command.diagnostics.lookahead_x_m == pytest.approx(vehicle.wheelbase_m)
