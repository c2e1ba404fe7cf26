"""The highway backend with the real highway-env: laps, lane keeping, events, recording, errors."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("highway_env", reason="needs the highway extra: pip install -e '.[highway]'")

from localmotion.backends.highway import HighwayBackend, HighwayScenario
from localmotion.backends.highway.actuation import (
    acceleration_for_speed,
    reference_xy,
    steering_for,
    steering_for_curvature,
)
from localmotion.backends.highway.config import ROUNDABOUT_EXIT_NODES
from localmotion.backends.highway.lanes import LAP_GAP_M
from localmotion.config import ConfigError, load_run
from localmotion.control import Command
from localmotion.errors import MissingExtraError
from localmotion.interfaces import Status
from localmotion.plugins import controllers
from localmotion.run import run_episode

BUILT_IN = sorted(
    e.name for e in controllers() if e.cls.__module__.startswith("localmotion_plugins.")
)
RACETRACK_HALF_WIDTH_M = 2.5  # the racetrack's lanes are 5 m wide
LANE_KEEPING_HALF_WIDTH_M = 5.0  # lane-keeping's lanes are 10 m wide

# Tuning shared by the tests: fixed 3 m lookahead, 10 m/s (the racetrack's speed limit).
TUNING = {
    "target_speed_mps": 10.0,
    "lookahead_m": 3.0,
    "lookahead_gain_s": 0.0,
    "max_lookahead_m": 3.0,
    "goal_decel_mps2": 3.0,
}
# Measured with seed 0 (lane 1 of racetrack-v1, 10 m/s), RMS / max cross-track [m]:
#   reference_point  pure_pursuit(_circle)  adaptive    regulated   stanley
#   centre           0.23 / 0.44            0.19 / 0.33 0.23 / 0.44 1.07 / 2.17
#   rear_axle        0.04 / 0.13            0.03 / 0.08 0.04 / 0.13 0.34 / 0.64
# Lane-keeping at 8.3 m/s, from 4 m off centre: RMS 0.34 m, within 0.12 m after 10 s.
# Bounds: every controller within half the lane half-width (RMS) and the half-width (max); the
# pure-pursuit family (controllers with a lookahead) within these RMS bounds:
RACETRACK_RMS_BOUND_M = 0.5 * RACETRACK_HALF_WIDTH_M
PURSUIT_RMS_BOUND_M = {"centre": 0.35, "rear_axle": 0.1}
LANE_KEEPING_RMS_BOUND_M = 0.45


def _controller(name: str, **overrides: float):
    entry = controllers().get(name)
    fields = entry.config.model_fields
    values = {k: v for k, v in {**TUNING, **overrides}.items() if k in fields}
    return entry.cls(entry.config.model_validate({"type": name, **values}))


def _scenario(**fields: object) -> HighwayScenario:
    return HighwayScenario.model_validate(fields)


def _event_names(result) -> set[str]:
    return {event for _, event in result.log.events}


def test_only_the_builtin_controllers_are_parametrised() -> None:
    assert {"pure_pursuit", "pure_pursuit_circle", "adaptive_pure_pursuit"} <= set(BUILT_IN)


@pytest.mark.parametrize("reference", ["centre", "rear_axle"])
@pytest.mark.parametrize("name", BUILT_IN)
def test_every_builtin_controller_laps_the_racetrack_on_the_road(name: str, reference: str) -> None:
    scenario = _scenario(env="racetrack-v1", time_limit_s=60, reference_point=reference)
    result = run_episode(HighwayBackend(), scenario, _controller(name), seed=0)
    assert result.status is Status.GOAL, result.error
    assert not _event_names(result) & {"off_road", "collision"}
    m = result.metrics
    assert m["completion"] > 0.99
    assert m["distance_m"] > 0.95 * result.path.length_m  # shorter only by cutting corners
    assert m["rms_cross_track_m"] < RACETRACK_RMS_BOUND_M
    if "lookahead_m" in controllers().get(name).config.model_fields:
        assert m["rms_cross_track_m"] < PURSUIT_RMS_BOUND_M[reference]
    assert m["max_cross_track_m"] < RACETRACK_HALF_WIDTH_M
    # highway-env's own lateral offset in its current lane tells the same story.
    assert m["max_abs_lane_lateral_m"] < RACETRACK_HALF_WIDTH_M
    speeds = result.log.columns()["speed_mps"]
    assert np.median(speeds) == pytest.approx(10.0, abs=0.01)


def test_pure_pursuit_at_the_rear_axle_tracks_the_lap_within_centimetres() -> None:
    # The rear axle moves along the heading with curvature tan(δ)/L: pure pursuit's own model.
    scenario = _scenario(env="racetrack-v1", time_limit_s=60, reference_point="rear_axle")
    result = run_episode(HighwayBackend(), scenario, _controller("pure_pursuit"), seed=0)
    assert result.status is Status.GOAL
    assert result.metrics["rms_cross_track_m"] < 0.06
    assert result.metrics["max_cross_track_m"] < 0.2
    assert result.metrics["rms_heading_error_rad"] < 0.03


def test_a_lap_path_is_the_ego_lane_loop_ending_just_before_its_start() -> None:
    backend = HighwayBackend()
    obs = backend.reset(_scenario(env="racetrack-v1"), seed=0)
    path = obs.path
    start, end = path.points[0], path.points[-1]
    assert np.hypot(*(start - [obs.state.pose.x_m, obs.state.pose.y_m])) < 1e-9
    assert np.hypot(*(end - start)) == pytest.approx(LAP_GAP_M, abs=0.05)
    headings = np.arctan2(*np.diff(path.points, axis=0).T[::-1])
    turning = np.angle(np.exp(1j * np.diff(headings)))
    assert math.isclose(abs(turning.sum()), 2 * math.pi, abs_tol=0.1)  # exactly one loop
    ego_lane = backend.env.unwrapped.vehicle.lane_index  # every point on the ego's lane id
    network = backend.env.unwrapped.road.network
    lanes = [network.get_closest_lane_index(p)[2] for p in path.points[::20]]
    assert set(lanes) == {ego_lane[2]}
    backend.close()


def test_lane_keeping_holds_the_lane() -> None:
    scenario = _scenario(env="lane-keeping-v0", time_limit_s=80)
    result = run_episode(
        HighwayBackend(), scenario, _controller("pure_pursuit", target_speed_mps=8.3), seed=0
    )
    assert result.status is Status.GOAL, result.error
    assert "off_road" not in _event_names(result)
    assert result.metrics["rms_cross_track_m"] < LANE_KEEPING_RMS_BOUND_M
    cols = result.log.columns()
    settled = cols["time_s"] > 10.0
    assert np.max(np.abs(cols["cross_track_m"][settled])) < 0.2
    assert np.max(np.abs(cols["lane_lateral_m"])) < LANE_KEEPING_HALF_WIDTH_M


@pytest.mark.parametrize("reference", ["centre", "rear_axle"])
def test_curvature_maps_to_the_steering_of_highway_envs_vehicle(reference: str) -> None:
    from highway_env.road.road import Road, RoadNetwork
    from highway_env.vehicle.kinematics import Vehicle

    for kappa in (-0.1, -0.02, 0.03, 0.15):
        vehicle = Vehicle(Road(RoadNetwork.straight_road_network()), [0.0, 0.0], 0.0, 8.0)
        steer = steering_for(kappa, 5.0, 1.0, reference)  # type: ignore[arg-type]
        vehicle.act({"steering": steer, "acceleration": 0.0})
        points = []
        for _ in range(200):
            vehicle.step(0.01)
            x, y = vehicle.position
            points.append(reference_xy(x, y, vehicle.heading, 5.0, reference))  # type: ignore[arg-type]
        # Each Euler step of highway-env is the same rigid motion, so every point of the body
        # stays on one circle: fit it (least squares) and compare its curvature. The Euler step
        # moves the turning centre by O(v·κ·dt) (up to 0.2 % of the radius here).
        pts = np.array(points)
        a = np.column_stack([2 * pts, np.ones(len(pts))])
        (cx, cy, c), *_ = np.linalg.lstsq(a, (pts**2).sum(axis=1), rcond=None)
        radius = math.sqrt(c + cx * cx + cy * cy)
        assert 1.0 / radius == pytest.approx(abs(kappa), rel=5e-3)
        assert math.copysign(1.0, cy) == math.copysign(1.0, kappa)  # centre on the turn side
    assert steering_for_curvature(10.0, 5.0, 0.5) == 0.5  # saturated to the steering range
    assert steering_for(-10.0, 5.0, 0.5, reference) == -0.5  # type: ignore[arg-type]


def _reverse_commanded(**vehicle: float) -> tuple[list[float], float]:
    """Speeds over 30 ticks of reverse commands (-5 m/s) from 2 m/s on the racetrack, and
    how far it moved along x [m]."""
    backend = HighwayBackend()
    scenario = _scenario(env="racetrack-v1", initial_speed_mps=2.0, vehicle=vehicle)
    obs = backend.reset(scenario, seed=0)
    x0 = obs.state.pose.x_m
    speeds = []
    for _ in range(30):
        obs = backend.step(Command(-5.0, 0.0))
        speeds.append(obs.state.speed_mps)
    backend.close()
    return speeds, obs.state.pose.x_m - x0


def test_speed_tracking_brakes_to_a_stop_and_never_reverses_without_a_reverse_speed() -> None:
    speeds, moved_m = _reverse_commanded(max_reverse_speed_mps=0.0)
    assert min(speeds) == 0.0 and speeds[-1] == 0.0
    assert moved_m > 0  # it rolled forwards while braking, never backwards
    assert (
        acceleration_for_speed(-3.0, 0.0, 0.1, max_speed_mps=30, max_accel_mps2=5, max_decel_mps2=5)
        == 0.0
    )


def test_speed_tracking_reverses_when_told_to_at_most_at_the_reverse_speed() -> None:
    speeds, _ = _reverse_commanded(max_reverse_speed_mps=3.0)
    assert speeds[0] < 2.0 and min(speeds) == pytest.approx(-3.0) and speeds[-1] == speeds[-2]


def test_simulated_time_is_ticks_times_the_simulation_step() -> None:
    backend = HighwayBackend()
    obs = backend.reset(_scenario(env={"id": "racetrack-v1", "frequency_hz": 20}), seed=0)
    config = backend.env.unwrapped.config
    assert config["simulation_frequency"] == config["policy_frequency"] == 20
    assert backend.dt_s == 0.05
    x0 = obs.state.pose.x_m
    for k in range(1, 21):
        obs = backend.step(Command(10.0, 0.0))
        assert obs.state.time_s == pytest.approx(k * 0.05, abs=1e-12)
    assert obs.state.pose.x_m - x0 == pytest.approx(10.0, abs=1e-9)  # 1 s at 10 m/s
    backend.close()


def test_env_and_road_stepping_are_the_same_simulation() -> None:
    logs = []
    for stepping in ("env", "road"):
        scenario = _scenario(
            env={"id": "racetrack-v1", "other_vehicles": 4}, stepping=stepping, time_limit_s=8
        )
        result = run_episode(HighwayBackend(), scenario, _controller("pure_pursuit"), seed=3)
        cols = result.log.columns()
        logs.append(np.column_stack([cols[c] for c in ("x_m", "y_m", "yaw_rad", "speed_mps")]))
    assert logs[0].shape == logs[1].shape and len(logs[0]) > 100
    np.testing.assert_allclose(logs[0], logs[1], atol=1e-9)


def test_driving_blind_into_traffic_ends_in_a_collision() -> None:
    scenario = _scenario(
        env={"id": "highway-fast-v0", "vehicles_density": 2.0, "initial_lane_id": 1},
        initial_speed_mps=30.0,
        time_limit_s=40,
        driver={"report_surroundings": False},  # the ego sees no traffic
    )
    result = run_episode(
        HighwayBackend(), scenario, _controller("pure_pursuit", target_speed_mps=30.0), seed=0
    )
    assert result.status is Status.COLLISION
    assert "collision" in _event_names(result)
    assert result.metrics["collisions"] >= 1


def test_steering_off_the_track_ends_off_road() -> None:
    backend = HighwayBackend()
    obs = backend.reset(_scenario(env="racetrack-v1"), seed=0)
    for _ in range(100):
        obs = backend.step(Command(10.0, -0.15))  # a tight right turn off the straight
        if obs.status is not None:
            break
    assert obs.status is Status.OFF_ROAD and "off_road" in obs.events
    backend.close()


@pytest.mark.parametrize(
    ("env", "exit_node"),
    [
        ({"id": "roundabout-v1", "exit": "west"}, ROUNDABOUT_EXIT_NODES["west"]),
        ({"id": "intersection-v2", "destination": "o3", "exit_distance_m": None}, "o3"),
    ],
)
def test_junction_paths_end_at_the_chosen_exit(env: dict, exit_node: str) -> None:
    backend = HighwayBackend()
    obs = backend.reset(_scenario(env=env), seed=0)
    network = backend.env.unwrapped.road.network
    end = obs.path.points[-1]
    exit_lanes = [
        lane
        for to_dict in network.graph.values()
        for to, lanes in to_dict.items()
        if to == exit_node
        for lane in lanes
    ]
    assert min(np.hypot(*(end - lane.position(lane.length, 0))) for lane in exit_lanes) < 0.5
    obs = backend.step(Command(5.0, 0.0))
    assert obs.status is None
    backend.close()


@pytest.mark.parametrize("destination", ["o1", "o2", "o3"])
def test_the_intersection_path_ends_where_highway_env_counts_a_vehicle_arrived(
    destination: str,
) -> None:
    backend = HighwayBackend()
    env = {"id": "intersection-v2", "destination": destination}
    path = backend.reset(_scenario(env=env), seed=0).path
    intersection = backend.env.unwrapped
    vehicle = intersection.vehicle

    def arrived_at(s_m: float) -> bool:
        vehicle.position = np.array(path.point_at(s_m), dtype=float)
        vehicle.heading = path.heading_at(s_m)
        vehicle.on_state_update()  # its lane, from the new position
        return bool(intersection.has_arrived(vehicle))

    assert arrived_at(path.length_m)
    assert not arrived_at(path.length_m - 1.0)
    backend.close()


@pytest.mark.parametrize("suffix", [".mp4", ".gif"])
def test_recording_is_offscreen_with_one_frame_per_tick(
    tmp_path: Path, suffix: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")  # as on a headless CI machine
    file = tmp_path / f"episode{suffix}"
    scenario = _scenario(
        env={"id": "racetrack-v1", "screen_width_px": 320, "screen_height_px": 240},
        time_limit_s=2.0,
        record_path=file,
    )
    result = run_episode(HighwayBackend(), scenario, _controller("pure_pursuit"), seed=1)
    assert result.status is Status.TIME_LIMIT
    expected_frames = result.metrics["ticks"]  # the initial frame and one per step
    assert expected_frames == 31  # 2 s at 15 Hz
    if suffix == ".mp4":
        import imageio.v2 as imageio
        import imageio_ffmpeg

        frames, _ = imageio_ffmpeg.count_frames_and_secs(str(file))
        assert frames == expected_frames
        with imageio.get_reader(file) as video:
            first, last = video.get_data(0), video.get_data(frames - 1)
        assert first.shape == (240, 320, 3)
        assert first.mean() > 20 and last.mean() > 20  # the road is drawn, not a black frame
        assert np.abs(first.astype(int) - last).mean() > 1  # and the view moved with the ego
    else:
        from PIL import Image

        with Image.open(file) as gif:
            assert gif.size == (320, 240)
            assert gif.n_frames == expected_frames  # (identical frames would be merged)
            durations_ms = []
            for k in range(gif.n_frames):
                gif.seek(k)
                durations_ms.append(gif.info["duration"])
            last = np.asarray(gif.convert("RGB"))
        assert last.mean() > 20  # the road is drawn, not a black frame
        # GIF stores centiseconds: 1/15 s becomes 60 or 70 ms.
        assert all(abs(d - 1000 / 15) <= 10 for d in durations_ms)


@pytest.mark.parametrize(
    ("scenario", "expected"),
    [
        ({"env": "racetrak-v1"}, "Did you mean 'racetrack-v1'?"),
        ({"env": {"id": "racetrack-v1", "other_vehicle": 2}}, "Did you mean 'other_vehicles'?"),
        ({"env": "racetrack-v1", "vehicle": {"max_speed_mps": 55}}, "max_speed_mps <= 40"),
        (
            {"env": "racetrack-v1", "initial_speed_mps": 35},
            "initial_speed_mps: 35.0 m/s is above the vehicle's maximum",
        ),
        (
            {"env": "racetrack-v1", "road_speed_mps": 35},
            "road_speed_mps: 35.0 m/s is above the vehicle's maximum",
        ),
        ({"env": "intersection-v0", "stepping": "env"}, "allowed: road"),
        ({"env": "racetrack-v1", "record_path": "a.avi"}, "allowed: .gif, .mp4"),
    ],
)
def test_bad_scenarios_give_one_line_errors(scenario: dict, expected: str) -> None:
    with pytest.raises(ConfigError) as err:
        load_run({"scenario": {"type": "highway", **scenario}})
    message = str(err.value)
    assert expected in message and "\n" not in message


def test_cli_reports_an_unknown_environment_without_a_traceback(tmp_path: Path) -> None:
    file = tmp_path / "bad.yaml"
    file.write_text("scenario:\n  type: highway\n  env: lane-keping-v0\n")
    exe = Path(sys.executable).with_name("localmotion")
    out = subprocess.run([str(exe), "run", str(file)], capture_output=True, text=True, timeout=60)
    assert out.returncode != 0
    assert "Did you mean 'lane-keeping-v0'?" in out.stderr
    assert "Traceback" not in out.stderr + out.stdout
    assert len(out.stderr.strip().splitlines()) == 1


def test_missing_highway_env_names_the_extra(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "highway_env", None)  # import highway_env -> ImportError
    with pytest.raises(MissingExtraError, match=r"pip install 'localmotion\[highway\]'"):
        HighwayBackend().reset(_scenario(env="racetrack-v1"), seed=0)


def test_the_ego_turns_left_through_the_intersection_to_its_exit() -> None:
    env = {"id": "intersection-v2", "destination": "o1", "spawn_probability": 0.0}
    scenario = _scenario(env={**env, "initial_vehicle_count": 1}, time_limit_s=40)
    result = run_episode(
        HighwayBackend(), scenario, _controller("pure_pursuit", target_speed_mps=8.0), seed=0
    )
    assert result.status is Status.GOAL, (result.status, result.error)
    assert result.metrics["rms_cross_track_m"] < 0.3  # measured 0.17 m
    assert abs(result.metrics["completion"] - 1.0) < 0.01


@pytest.mark.parametrize("frequency_hz", [None, 10])  # the environment's own 15 Hz, and 10 Hz
def test_the_intersection_spawns_at_its_own_policy_rate_whatever_the_control_period(
    frequency_hz: int | None,
) -> None:
    # intersection-v2 tries to spawn a vehicle once per policy step of its own (1 Hz, 0.6
    # chance); one env.step per control tick tried 15 times a second and its traffic grew
    # from 6 to 47 vehicles in 30 s.
    backend = HighwayBackend()
    env = {"id": "intersection-v2", "frequency_hz": frequency_hz}
    scenario = _scenario(env=env, driver={"report_surroundings": False})
    first = backend.reset(scenario, seed=0)
    env = backend.env.unwrapped
    assert env.config["policy_frequency"] == round(1 / backend.dt_s)  # one tick, one env step
    spawn, attempts = env._spawn_vehicle, []

    def counted(*args: object, **kwargs: object) -> None:
        attempts.append(kwargs)
        spawn(*args, **kwargs)

    env._spawn_vehicle = counted  # the real spawn, counted
    seconds = 4
    for _ in range(seconds * round(1 / backend.dt_s)):
        last = backend.step(Command(0.0, 0.0))
    backend.close()
    assert len(attempts) == seconds  # once a second
    added = last.extras["other_vehicles"] - first.extras["other_vehicles"]
    assert 0 < added <= seconds


def test_an_intersection_made_elsewhere_does_not_change_the_traffic_of_the_next_episode() -> None:
    from highway_env.vehicle.behavior import IDMVehicle

    from localmotion.backends.highway.environment import import_gymnasium, keep_traffic_class

    roundabout = _scenario(env="roundabout-v1")
    keep_traffic_class(roundabout)  # localmotion meets the traffic class: its own values
    own = IDMVehicle.DISTANCE_WANTED, IDMVehicle.COMFORT_ACC_MAX, IDMVehicle.COMFORT_ACC_MIN
    env = import_gymnasium().make("intersection-v2", disable_env_checker=True)  # resets: writes
    env.close()
    assert (IDMVehicle.DISTANCE_WANTED, IDMVehicle.COMFORT_ACC_MAX) == (7, 6)  # left written
    backend = HighwayBackend()
    backend.reset(roundabout, seed=0)
    assert own == (
        IDMVehicle.DISTANCE_WANTED,
        IDMVehicle.COMFORT_ACC_MAX,
        IDMVehicle.COMFORT_ACC_MIN,
    )
    backend.close()
