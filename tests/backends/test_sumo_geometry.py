"""The SUMO reference path's geometry: corners rounded into arcs the ego can drive, within its
lanes, and no steering chatter from a lane polyline's kinks."""

from __future__ import annotations

import dataclasses
import importlib.util
import math

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from localmotion.backends.sumo.network import (
    STEERING_RATE_SHARE,
    TURN_LATERAL_ACCEL_MPS2,
    curve_limits,
)
from localmotion.backends.sumo.smoothing import (
    FREE_SHIFT_M,
    RADIUS_MARGIN,
    Turning,
    smooth_corners,
)
from localmotion.cli.main import core_commands
from localmotion.geometry import Path
from localmotion.geometry.polyline import arclengths, points_at
from localmotion.plugins import backends
from localmotion.sweep import read_records, spec
from localmotion.testing import MAX_REVERSALS_PER_S

HAS_SUMO = "sumo" in backends() and all(importlib.util.find_spec(m) for m in ("libsumo", "sumolib"))
EGO_RADIUS_M = 3.95  # the default ego's: 2.7 m / tan(0.6) [m]


def _turns(points: np.ndarray) -> np.ndarray:
    heading = np.arctan2(*np.diff(points, axis=0).T[::-1])
    return (np.diff(heading) + math.pi) % (2 * math.pi) - math.pi


def _radii(points: np.ndarray) -> np.ndarray:
    """Radius at each inner vertex: its turn over the mean of its two chords [m]."""
    seg = np.hypot(*np.diff(points, axis=0).T)
    return 0.5 * (seg[:-1] + seg[1:]) / np.maximum(np.abs(_turns(points)), 1e-12)


def _off(points: np.ndarray, chain: np.ndarray) -> float:
    """Farthest of `points` from the polyline `chain` [m]."""
    a, d = chain[:-1], np.diff(chain, axis=0)
    rel = points[:, None, :] - a
    t = np.clip((rel * d).sum(-1) / (d * d).sum(-1), 0.0, 1.0)
    return float(np.hypot(*(rel - t[..., None] * d).transpose(2, 0, 1)).min(axis=1).max())


def test_a_polygon_drawn_along_a_circle_becomes_that_circle() -> None:
    # The bundled ring's lanes: a vertex every 3° on a 100 m circle.
    angles = np.radians(np.arange(0.0, 181.0, 3.0))
    polygon = 100.0 * np.column_stack([np.cos(angles), np.sin(angles)])
    done = smooth_corners(polygon, np.full(len(polygon), 0.7), EGO_RADIUS_M)
    radius = np.hypot(*done.points[1:-1].T)
    # The arcs touch the polygon's sides halfway: radius 100 cos(1.5°), 3.4 cm inside.
    assert np.ptp(radius) < 1e-3 and abs(radius.mean() - 100.0 * math.cos(math.radians(1.5))) < 1e-3
    assert np.abs(_turns(done.points)).max() < math.radians(0.6)  # was 3° at every vertex
    assert not done.tight
    assert _off(done.points, polygon) <= FREE_SHIFT_M


def test_a_tight_junction_turn_is_widened_within_the_lane_and_mapped() -> None:
    # A 90° right turn drawn with five chords on a 3 m radius, between two 30 m straights.
    phase = np.linspace(math.pi, math.pi / 2, 6)
    turn = np.column_stack([3.0 + 3.0 * np.cos(phase), -3.0 + 3.0 * np.sin(phase)])
    points = np.vstack([[[0.0, -33.0]], turn, [[33.0, 0.0]]])
    room_m = 0.7  # (3.2 m lane - 1.8 m car) / 2
    done = smooth_corners(points, np.full(len(points), room_m), EGO_RADIUS_M)
    assert np.min(_radii(done.points)) >= 0.99 * RADIUS_MARGIN * EGO_RADIUS_M
    assert _off(done.points, points) <= room_m + 1e-6
    assert not done.tight
    s = arclengths(points)
    mapped = [done.s_on_smoothed(v) for v in done.old_s_m]
    new = points_at(done.points, arclengths(done.points), mapped)
    old = points_at(points, s, done.old_s_m)
    assert np.hypot(*(new - old).T).max() < 1e-6  # an arc's ends lie on the original
    assert arclengths(done.points)[-1] < s[-1]


def test_a_corner_the_lane_leaves_no_room_to_widen_is_reported() -> None:
    # One vertex turning 110° between long straights: swung within 0.7 m on either side,
    # r = 0.7 / ((1 - cos 55°) / 2) = 3.28 m, tighter than the ego's 3.95 m.
    heading = math.radians(110.0)
    points = np.array(
        [[0.0, 0.0], [40.0, 0.0], [40.0 + 40.0 * math.cos(heading), 40.0 * math.sin(heading)]]
    )
    done = smooth_corners(points, np.full(3, 0.7), EGO_RADIUS_M)
    ((s_m, radius_m),) = done.tight
    assert radius_m == pytest.approx(0.7 / (0.5 * (1.0 - math.cos(0.5 * heading))))
    assert 39.0 < s_m < 41.0


def test_a_sharp_kink_is_swung_out_and_shares_its_offset_between_both_sides() -> None:
    # Luxembourg's `--30832#0`: a 3.2 m lane turning 69.3° at one vertex between pieces of
    # 14.34 and 11.77 m. An arc tangent to both pieces within 0.7 m of the vertex bent on
    # 3.24 m and lay all inside, 0.57 m off the lane's line (R (1 - cos(θ/2))); swung out first,
    # it bends on the widest radius half the shorter piece holds, and its farthest points on
    # either side are half that arc's: R (1 - cos(θ/2)) / 2.
    turn = math.radians(69.3)
    out = np.array([math.cos(turn), math.sin(turn)])
    points = np.array([[-40.0, 0.0], [-14.34, 0.0], [0.0, 0.0], 11.77 * out, 31.77 * out])
    front_radius_m = math.hypot(EGO_RADIUS_M, 3.6)  # the default ego's front bumper's
    done = smooth_corners(points, np.full(len(points), 0.7), front_radius_m)
    radius_m = np.min(_radii(done.points))
    assert 4.7 < radius_m < 5.0
    lane = Path(points)
    lateral_m = np.array([lane.project(x, y).lateral_m for x, y in done.points])
    half_m = 0.5 * radius_m * (1.0 - math.cos(0.5 * turn))
    assert lateral_m.max() == pytest.approx(half_m, abs=0.01)  # inside (left)
    assert -lateral_m.min() == pytest.approx(half_m, abs=0.01)  # outside
    assert np.abs(_turns(done.points)).max() < math.radians(5.0)  # no kink left
    assert [r for _, r in done.tight] == pytest.approx([radius_m], rel=0.01)


def test_a_bend_is_limited_to_its_turn_speed_and_a_straight_is_not() -> None:
    # 50 m straight, a quarter circle of 20 m drawn every degree, 50 m straight.
    phase = np.radians(np.arange(0.0, 91.0))
    arc = np.column_stack([50.0 + 20.0 * np.sin(phase), 20.0 - 20.0 * np.cos(phase)])
    points = np.vstack([[[0.0, 0.0]], arc, [[70.0, 70.0]]])
    (bend,) = curve_limits(points, 3.6, 13.89)
    # Within the bend, the average over any stretch is the arc's own radius.
    assert bend.speed_mps == pytest.approx(math.sqrt(TURN_LATERAL_ACCEL_MPS2 * 20.0), rel=0.01)
    # From where the bend's average turn first asks for less (just inside it: part of the
    # length averaged over lies on the straight) to where the rear axle leaves it, the front
    # 3.6 m on.
    s_arc = 50.0 + 20.0 * math.pi / 2  # where the arc ends [m]
    assert 50.0 < bend.start_s_m < 52.0 and s_arc + 1.6 < bend.end_s_m < s_arc + 3.6
    assert curve_limits(points, 3.6, bend.speed_mps - 0.01) == ()  # no bend tighter
    assert curve_limits(np.array([[0.0, 0.0], [40.0, 0.0], [90.0, 0.0]]), 3.6, 13.89) == ()


def _curvature_path(pieces: list[tuple[float, float, float]], step_m: float = 0.25) -> np.ndarray:
    """Points of a path whose curvature runs linearly from k0 to k1 over each (length, k0,
    k1) piece [m, 1/m], heading +x from the origin."""
    kappa = np.concatenate(
        [np.linspace(k0, k1, int(length / step_m), endpoint=False) for length, k0, k1 in pieces]
    )
    heading = np.concatenate([[0.0], np.cumsum(kappa * step_m)])
    steps = step_m * np.column_stack([np.cos(heading), np.sin(heading)])
    return np.vstack([[[0.0, 0.0]], np.cumsum(steps, axis=0)])


def test_a_bend_is_limited_where_its_curvature_changes_faster_than_the_steering_follows() -> None:
    # An S whose curvature swings from +0.05 to -0.05 1/m over 5 m (dκ/ds = 0.02 1/m²), eased
    # in and out over 20 m (0.0025 1/m²): v = 0.75 · 0.4 / (2.5 · 0.02) = 6 m/s at the swing
    # for a car steering at 0.4 rad/s, under the 10.5 m/s its radius allows.
    s_path = [(30, 0, 0), (20, 0, 0.05), (10, 0.05, 0.05), (5, 0.05, -0.05)]
    points = _curvature_path([*s_path, (10, -0.05, -0.05), (20, -0.05, 0), (30, 0, 0)])
    assert STEERING_RATE_SHARE == 0.75
    car = Turning(5.0, 1.8, 3.6, wheelbase_m=2.5, max_steer_rate_radps=0.4)
    slowest = min(b.speed_mps for b in curve_limits(points, 3.6, 13.89, steering=car))
    assert slowest == pytest.approx(6.0, rel=0.03)
    radius_mps = math.sqrt(TURN_LATERAL_ACCEL_MPS2 / 0.05)
    alone = min(b.speed_mps for b in curve_limits(points, 3.6, 13.89 * 2))
    assert alone == pytest.approx(radius_mps, rel=0.01)  # the radius's speed without steering
    quick = dataclasses.replace(car, max_steer_rate_radps=1.2)  # 18 m/s at the swing
    quickest = min(b.speed_mps for b in curve_limits(points, 3.6, 13.89 * 2, steering=quick))
    assert quickest == pytest.approx(radius_mps, rel=0.01)


@pytest.mark.skipif(not HAS_SUMO, reason="needs the sumo extra")
def test_the_default_suites_roads_do_not_chatter(tmp_path) -> None:
    # The default suite's ring and rural road, one traffic seed, every built-in controller.
    # Measured: 0.23-1.15 reversals/s on the ring, 0.47-1.22 on the rural road; the lanes'
    # polylines as they were gave 3.8 and 3.2 (a kink every 5.5 m at 13.89 m/s, ~2.5 Hz).
    suite = spec.default_suite()
    roads = [s for s in suite["scenarios"] if isinstance(s, dict) and "ring" in s["file"]]
    roads += [s for s in suite["scenarios"] if isinstance(s, dict) and "rural" in s["file"]]
    assert len(roads) == 2
    bench = {
        "name": "roads",
        "controllers": suite["controllers"],
        "scenarios": [str(spec.BUNDLED_ROOT / s["file"]) for s in roads],
        "seeds": [0],
    }
    file = tmp_path / "roads.yaml"
    file.write_text(yaml.safe_dump(bench))
    out = tmp_path / "out"
    args = ["bench", str(file), "--out", str(out), "--workers", "1", "--no-plots"]
    result = CliRunner().invoke(core_commands.app, args)
    assert result.exit_code == 0, result.output
    records = list(read_records(out / "results.jsonl"))
    assert len(records) == 2 * len(suite["controllers"])
    for r in records:
        assert r["status"] == "goal", (r["controller_label"], r["scenario_label"])
        assert r["metrics"]["steer_rate_reversals_per_s"] < MAX_REVERSALS_PER_S, (
            r["controller_label"],
            r["scenario_label"],
        )
