"""`--record` on every backend: GIF and MP4 at the speed of simulated time.

The kinematic and SUMO backends are drawn with matplotlib by localmotion; highway-env renders
itself. GIF delays are whole centiseconds, so the test checks that the running sum of the
delays never strays more than 5 ms from simulated time (and is exact where it can be)."""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from localmotion.backends.recording import frame_stride, gif_delays_ms
from localmotion.run import prepare_run

ROOT = Path(__file__).resolve().parents[2]


def gif_frames(file: Path) -> tuple[list[int], list[np.ndarray], tuple[int, int]]:
    """Per-frame delays [ms], the frames (RGB) and the size of a GIF."""
    delays, frames = [], []
    with Image.open(file) as gif:
        for k in range(gif.n_frames):
            gif.seek(k)
            delays.append(gif.info["duration"])
            frames.append(np.asarray(gif.convert("RGB")))
        return delays, frames, gif.size


def assert_plays_at_simulated_time(delays_ms: list[int], interval_s: float) -> None:
    played_ms = np.cumsum(delays_ms)
    simulated_ms = 1000.0 * interval_s * np.arange(1, len(delays_ms) + 1)
    assert np.max(np.abs(played_ms - simulated_ms)) <= 5.0 + 1e-9


def test_frame_timing_rules() -> None:
    assert frame_stride(0.02, 10.0) == 5 and frame_stride(0.1, 10.0) == 1
    assert frame_stride(1 / 15, 15.0) == 1 and frame_stride(1 / 15, 5.0) == 3
    assert gif_delays_ms(6, 1 / 15) == [70, 60, 70, 70, 60, 70]  # 3 frames = 0.2 s exactly
    assert gif_delays_ms(4, 0.1) == [100] * 4
    assert_plays_at_simulated_time(gif_delays_ms(1000, 1 / 15), 1 / 15)
    assert_plays_at_simulated_time(gif_delays_ms(1000, 0.0375), 0.0375)


def test_kinematic_gif_is_drawn_at_simulated_time(tmp_path: Path) -> None:
    file = tmp_path / "turn.gif"
    run = prepare_run("three_point_turn", controller="stanley", record=file)
    result = run.execute()
    ticks = result.metrics["ticks"]
    delays, frames, size = gif_frames(file)
    stride = frame_stride(run.config.scenario.control_period_s, 10.0)
    assert size == (800, 600)
    assert len(frames) == (ticks - 1) // stride + 1  # the first frame, then every 5th tick
    assert set(delays) == {100}  # 5 x 20 ms: exact
    assert_plays_at_simulated_time(delays, stride * 0.02)
    assert np.abs(frames[0].astype(int) - frames[-1]).mean() > 0.5  # the vehicle moved
    assert frames[len(frames) // 2].std() > 10  # a drawing, not a blank frame


def test_kinematic_mp4_runs_at_the_frame_rate_of_simulated_time(tmp_path: Path) -> None:
    if importlib.util.find_spec("imageio_ffmpeg") is None:
        pytest.skip("MP4 needs the video extra")
    import imageio.v2 as imageio
    import imageio_ffmpeg

    file = tmp_path / "lesson.mp4"
    result = prepare_run("lesson", record=file).execute()
    frames, seconds = imageio_ffmpeg.count_frames_and_secs(str(file))
    assert frames == (result.metrics["ticks"] - 1) // 5 + 1
    with imageio.get_reader(file) as video:
        assert video.get_meta_data()["fps"] == pytest.approx(10.0)
        assert video.get_data(0).shape == (600, 800, 3)
    assert seconds == pytest.approx(frames / 10.0, abs=0.11)


SUMO_SCRIPT = """
    import json, sys
    from pathlib import Path
    from localmotion.plugins import make_backend
    from localmotion.run import prepare_run

    run = prepare_run(sys.argv[1], overrides=["scenario.time_limit_s=15"], record=Path("grid.gif"))
    backend = make_backend("sumo")
    seen = []
    vehicles = backend.vehicles
    def counting():
        boxes = vehicles()
        seen.append((sum(b.ego for b in boxes), len(boxes)))
        return boxes
    backend.vehicles = counting
    result = run.execute(backend)
    print(json.dumps({"ticks": result.metrics["ticks"], "seen": seen}))
"""


def test_sumo_gif_draws_the_traffic_at_simulated_time(tmp_path: Path) -> None:
    if importlib.util.find_spec("libsumo") is None:
        pytest.skip("the sumo extra is not installed")
    grid = str(ROOT / "sumo_scenarios" / "grid" / "grid.yaml")
    done = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(SUMO_SCRIPT), grid],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    report = json.loads(done.stdout.strip().splitlines()[-1])
    delays, frames, size = gif_frames(tmp_path / "grid.gif")
    assert size == (800, 600)
    assert len(frames) == report["ticks"] == len(report["seen"])  # 0.1 s steps: every tick
    assert set(delays) == {100}
    assert all(ego == 1 for ego, _ in report["seen"])  # the ego in every frame
    assert max(count for _, count in report["seen"]) > 3  # and the traffic around it


def test_highway_gif_plays_at_simulated_time(tmp_path: Path) -> None:
    if importlib.util.find_spec("highway_env") is None:
        pytest.skip("the highway extra is not installed")
    file = tmp_path / "lap.gif"
    track = str(ROOT / "examples" / "racetrack.yaml")
    result = prepare_run(track, overrides=["scenario.time_limit_s=4"], record=file).execute()
    delays, frames, _ = gif_frames(file)
    assert len(frames) == result.metrics["ticks"]  # highway-env renders every 15 Hz tick
    assert set(delays) == {60, 70}  # 66.7 ms steps as 70, 60, 70 ms
    assert_plays_at_simulated_time(delays, 1 / 15)
