"""The traffic law (IDM+) and how surroundings become a speed bound."""

from __future__ import annotations

import math

import pytest

from localmotion.control import BicycleConfig, Command, VehicleState
from localmotion.control.traffic import DriverConfig, allowed_speed, idm_accel, line_gap
from localmotion.geometry import Pose2D
from localmotion.interfaces import (
    Follower,
    Leader,
    SpeedLimit,
    StopPoint,
    StopReason,
    Surroundings,
)
from localmotion.interfaces.traffic import (
    NO_SURROUNDINGS,
    handles_traffic,
    must_stop,
    reads_surroundings,
    speed_bound,
)

DRIVER = DriverConfig()
VEHICLE = BicycleConfig(max_speed_mps=20.0, max_accel_mps2=2.6, max_decel_mps2=7.5).spec()


def state(speed_mps: float) -> VehicleState:
    return VehicleState(Pose2D(0.0, 0.0, 0.0), speed_mps, 0.0)


def test_idm_plus_reaches_v0_follows_and_stops() -> None:
    assert idm_accel(DRIVER, 2.6, 0.0, 14.0) == pytest.approx(2.6)
    assert idm_accel(DRIVER, 2.6, 14.0, 14.0) == pytest.approx(0.0)
    assert idm_accel(DRIVER, 2.6, 13.0, math.inf) == pytest.approx(2.6)  # no limit: a_max
    assert idm_accel(DRIVER, 2.6, 10.0, 14.0, [(10.0, 0.0)]) < -2.6  # must brake hard
    at_s0 = idm_accel(DRIVER, 2.6, 0.0, 14.0, [(DRIVER.min_gap_m, 0.0)])
    assert at_s0 == pytest.approx(0.0)
    # Steady following at s* = s0 + v·T: neither closing nor falling back.
    assert idm_accel(DRIVER, 2.6, 10.0, 30.0, [(2.5 + 15.0, 10.0)]) == pytest.approx(0.0, abs=0.1)


def test_allowed_speed_brakes_for_lower_limits_ahead() -> None:
    assert allowed_speed([], 2.5) == math.inf
    assert allowed_speed([(0.0, 16.67)], 2.5) == pytest.approx(16.67)
    ahead = allowed_speed([(0.0, 16.67), (40.0, 6.94)], 2.5)
    assert ahead == pytest.approx(math.sqrt(6.94**2 + 2 * 2.5 * 40.0))
    assert allowed_speed([(0.0, 16.67), (400.0, 6.94)], 2.5) == pytest.approx(16.67)


def test_lights_and_yield_lines_are_passed_only_when_too_late() -> None:
    red_far, red_near = StopPoint(50.0, StopReason.RED_LIGHT), StopPoint(2.0, StopReason.RED_LIGHT)
    assert must_stop(red_far, 13.0, DRIVER, VEHICLE)
    assert not must_stop(red_near, 13.0, DRIVER, VEHICLE)  # clear the junction instead
    assert not must_stop(StopPoint(2.0, StopReason.YIELD), 13.0, DRIVER, VEHICLE)
    assert must_stop(StopPoint(60.0, StopReason.AMBER_LIGHT), 13.0, DRIVER, VEHICLE)
    assert not must_stop(StopPoint(20.0, StopReason.AMBER_LIGHT), 13.0, DRIVER, VEHICLE)
    assert must_stop(StopPoint(2.0, StopReason.OBSTACLE), 13.0, DRIVER, VEHICLE)  # always


def test_speed_bound() -> None:
    assert speed_bound(NO_SURROUNDINGS, state(5.0), DRIVER, VEHICLE, 0.1) == math.inf
    free = Surroundings(speed_limits=(SpeedLimit(0.0, 14.0),))
    assert speed_bound(free, state(0.0), DRIVER, VEHICLE, 0.1) == pytest.approx(0.26)
    # The bound holds the ego at the standstill gap behind a stopped car and at the line.
    queued = Surroundings(leader=Leader(DRIVER.min_gap_m, 0.0))
    assert speed_bound(queued, state(0.0), DRIVER, VEHICLE, 0.1) == pytest.approx(0.0)
    line = Surroundings(stops=(StopPoint(DRIVER.stop_line_margin_m, StopReason.RED_LIGHT),))
    assert line_gap(DRIVER, DRIVER.stop_line_margin_m) == DRIVER.min_gap_m
    assert speed_bound(line, state(0.0), DRIVER, VEHICLE, 0.1) == pytest.approx(0.0)
    # Far from anything, the bound does not hold a cruising car back.
    far = Surroundings(leader=Leader(500.0, 14.0), speed_limits=(SpeedLimit(0.0, 14.0),))
    assert speed_bound(far, state(13.0), DRIVER, VEHICLE, 0.1) > 13.0


def test_a_leader_backing_towards_the_ego_is_kept_off_and_backed_away_from() -> None:
    # At standstill s0 behind a stopped car the ego waits; if the car backs towards it, the
    # ego wants s0 + |v|·T and backs off, at most as fast as the car comes.
    backing = Surroundings(leader=Leader(DRIVER.min_gap_m, -3.0))
    bound = speed_bound(backing, state(0.0), DRIVER, VEHICLE, 0.1)
    assert -3.0 <= bound < 0.0
    assert speed_bound(backing, state(-3.5), DRIVER, VEHICLE, 0.1) == pytest.approx(-3.0)
    # Far enough off (beyond s0 + |v|·T), it moves on: the bound is positive again.
    far = Surroundings(leader=Leader(DRIVER.min_gap_m + 3.0 * DRIVER.time_headway_s + 8.0, -3.0))
    assert speed_bound(far, state(0.0), DRIVER, VEHICLE, 0.1) > 0.0
    # Approaching at 3 m/s, a gap of s0 + 3·T is where a standing ego neither backs nor moves.
    held = [(DRIVER.min_gap_m + 3.0 * DRIVER.time_headway_s, -3.0)]
    assert idm_accel(DRIVER, 2.6, 0.0, 14.0, held) == pytest.approx(0.0)
    # A stop point too close, with a car backing far ahead: wait, do not back away.
    both = Surroundings(leader=Leader(90.0, -3.0), stops=(StopPoint(1.0, StopReason.CROSSING),))
    assert speed_bound(both, state(0.0), DRIVER, VEHICLE, 0.1) == 0.0
    # A car that stops backing: the ego stops backing too (the bound is 0, not negative).
    stopped = Surroundings(leader=Leader(1.0, 0.0))
    assert speed_bound(stopped, state(-2.0), DRIVER, VEHICLE, 0.1) == 0.0


def test_backing_away_minds_the_vehicle_behind() -> None:
    coming = Leader(DRIVER.min_gap_m, -3.0)  # a car backing towards the ego
    blind = speed_bound(Surroundings(leader=coming), state(-1.0), DRIVER, VEHICLE, 0.1)
    assert blind < -1.0  # it backs away, faster
    # Far behind, the vehicle behind changes nothing.
    far = Surroundings(leader=coming, follower=Follower(60.0, 0.0))
    assert speed_bound(far, state(-1.0), DRIVER, VEHICLE, 0.1) == pytest.approx(blind)
    # Standing s0 behind, it holds the ego where it is: no backing at all.
    at_s0 = Surroundings(leader=coming, follower=Follower(DRIVER.min_gap_m, 0.0))
    assert speed_bound(at_s0, state(0.0), DRIVER, VEHICLE, 0.1) == pytest.approx(0.0)
    # Closer to it while backing: the ego backs slower, at the speed IDM would follow at with
    # that gap (rearwards), s0 + u·T + u²/(2√(a·b)) = 5 m here.
    near = Surroundings(leader=coming, follower=Follower(5.0, 0.0))
    bound = speed_bound(near, state(-2.0), DRIVER, VEHICLE, 0.1)
    brake = 2.0 * math.sqrt(VEHICLE.max_accel_mps2 * DRIVER.comfort_decel_mps2)
    gap_m = DRIVER.min_gap_m - bound * DRIVER.time_headway_s + bound * bound / brake
    assert gap_m == pytest.approx(5.0) and blind < bound < 0.0
    # One closing in from behind leaves less room, and none within s0 + v·T.
    closing = Surroundings(leader=coming, follower=Follower(5.0, 0.3))
    assert bound < speed_bound(closing, state(-2.0), DRIVER, VEHICLE, 0.1) < 0.0
    close = Surroundings(leader=coming, follower=Follower(5.0, 2.0))
    assert speed_bound(close, state(0.0), DRIVER, VEHICLE, 0.1) == 0.0
    # Not backing, a vehicle behind bounds nothing (nor alone: the surroundings are empty).
    queued = Surroundings(leader=Leader(10.0, 0.0), follower=Follower(0.5, 3.0))
    assert speed_bound(queued, state(0.0), DRIVER, VEHICLE, 0.1) == pytest.approx(
        speed_bound(Surroundings(leader=Leader(10.0, 0.0)), state(0.0), DRIVER, VEHICLE, 0.1)
    )
    assert Surroundings(follower=Follower(0.5, 3.0)).empty


def test_traffic_declarations_are_read_from_the_class() -> None:
    class Plain:
        def compute(self, state: VehicleState) -> Command:
            return Command(1.0, 0.0)

    class Reader(Plain):
        reads_surroundings = True

    class Handler(Plain):
        handles_traffic = True

    assert (handles_traffic(Plain), reads_surroundings(Plain)) == (False, False)
    assert (handles_traffic(Reader), reads_surroundings(Reader)) == (False, True)
    assert (handles_traffic(Handler), reads_surroundings(Handler)) == (True, True)


def test_time_to_cover_accelerates_then_cruises() -> None:
    from localmotion.control.traffic import time_to_cover

    assert time_to_cover(0.0, 0.0, 2.0, 10.0) == 0.0
    assert time_to_cover(4.0, 0.0, 2.0, 10.0) == pytest.approx(2.0)  # d = a·t²/2
    assert time_to_cover(25.0 + 50.0, 0.0, 2.0, 10.0) == pytest.approx(5.0 + 5.0)  # ramp, cruise
    assert time_to_cover(30.0, 10.0, 2.0, 10.0) == pytest.approx(3.0)
    assert time_to_cover(5.0, 0.0, 0.0, 10.0) == math.inf
