"""Property-based tests (hypothesis) of the geometry the controllers stand on."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from localmotion.backends.kinematic import KinematicBackend
from localmotion.backends.kinematic.shapes import RandomPath
from localmotion.control import pursuit_curvature
from localmotion.control.types import VehicleState
from localmotion.geometry import Path, Pose2D, ProgressTracker
from localmotion.plugins import controllers

# Gently curving random paths (|κ| <= 0.1 over 25 m turn at most 2.5 rad), so no part of the
# path comes near another: there the nearest point of the whole path is the local one.
smooth_paths = st.builds(
    lambda seed, n: (
        RandomPath(seed=seed, length_m=25.0, max_curvature_1pm=0.1).build().resampled(n)
    ),
    st.integers(0, 10_000),
    st.integers(10, 3000),
)
finite = st.floats(-1e6, 1e6, allow_nan=False, allow_infinity=False)


@given(
    path=smooth_paths,
    offsets=st.lists(st.floats(-1.5, 1.5), min_size=5, max_size=60),
    steps=st.lists(st.floats(0.0, 2.0), min_size=5, max_size=60),
)
def test_local_closest_point_equals_brute_force_along_a_driven_trajectory(path, offsets, steps):
    tracker = ProgressTracker(path)
    s = 0.0
    for offset, step in zip(offsets, steps, strict=False):
        s = min(s + step, path.length_m)
        x, y = path.point_at(s)
        heading = path.heading_at(s)
        px, py = x - offset * math.sin(heading), y + offset * math.cos(heading)
        local = tracker.update(px, py)
        brute = min(
            (math.dist((px, py), seg_point) for seg_point in _segment_feet(path, px, py)),
        )
        assert abs(local.distance_m - brute) < 1e-9
        assert abs(local.distance_m - path.project(px, py).distance_m) < 1e-9


def _segment_feet(path: Path, x: float, y: float) -> list[tuple[float, float]]:
    """The closest point on every segment, computed independently of `Path`."""
    pts = path.points
    a, b = pts[:-1], pts[1:]
    ab = b - a
    t = np.clip(((x - a[:, 0]) * ab[:, 0] + (y - a[:, 1]) * ab[:, 1]) / (ab**2).sum(axis=1), 0, 1)
    feet = a + t[:, None] * ab
    return [tuple(p) for p in feet]


@given(path=smooth_paths, s=st.floats(0.0, 25.0), lookahead=st.floats(0.05, 10.0))
def test_lookahead_point_is_lookahead_of_arclength_ahead(path, s, lookahead):
    s = min(s, path.length_m)
    controller = (
        controllers()
        .get("pure_pursuit")
        .cls(
            controllers()
            .get("pure_pursuit")
            .config(lookahead_m=lookahead, lookahead_gain_s=0.0, max_lookahead_m=lookahead)
        )
    )
    controller.reset(path, KinematicBackend().vehicle)
    x, y = path.point_at(s)
    command = controller.compute(VehicleState(Pose2D(x, y, path.heading_at(s)), 1.0, 0.0))
    d = command.diagnostics
    ahead = ProgressTracker(path)
    ahead.update(d.closest_x_m, d.closest_y_m)
    s_look = path.project_near(
        d.lookahead_x_m, d.lookahead_y_m, path.segment_at(d.closest_s_m + lookahead)
    ).s_m
    assert d.lookahead_m == lookahead
    assert abs(s_look - min(d.closest_s_m + lookahead, path.length_m)) < 1e-6


@given(x=finite, y=finite, yaw=st.floats(-10, 10), px=finite, py=finite)
def test_curvature_sign_follows_the_lateral_coordinate(x, y, yaw, px, py):
    pose = Pose2D(x, y, yaw)
    x_r, y_r = pose.to_body(px, py)
    distance = math.hypot(px - x, py - y)
    kappa = pursuit_curvature(pose, px, py)
    assert math.isfinite(kappa)
    if abs(y_r) > max(1e-9, 1e-9 * distance) and distance > 1e-6:
        assert math.copysign(1.0, kappa) == math.copysign(1.0, y_r)
    elif y_r == 0.0 and x_r > 0.0:
        assert kappa == 0.0  # straight ahead
    elif y_r == 0.0 and x_r < 0.0 and distance > 1e-6:
        assert kappa > 0.0  # straight behind: the tightest turn, to the left (issue 11)


@given(
    name=st.sampled_from(controllers().names()),
    waypoints=st.lists(st.tuples(finite, finite), min_size=2, max_size=30),
    x=finite,
    y=finite,
    yaw=st.floats(-100, 100),
    speed=st.floats(-50, 50),
)
def test_no_nan_for_any_finite_input(name, waypoints, x, y, yaw, speed):
    try:
        path = Path(waypoints)
    except ValueError:
        return  # all points equal: rejected, tested elsewhere
    entry = controllers().get(name)
    controller = entry.cls(entry.config())
    controller.reset(path, KinematicBackend().vehicle)
    for _ in range(3):
        command = controller.compute(VehicleState(Pose2D(x, y, yaw), speed, 0.0))
        assert math.isfinite(command.speed_mps)
        assert math.isfinite(command.curvature_1pm)


uneven_paths = st.lists(
    st.tuples(st.floats(0.001, 4.0), st.floats(-1.5, 1.5)), min_size=1, max_size=80
).map(
    lambda steps: Path(
        np.cumsum(
            [(0.0, 0.0)]
            + [
                (length * math.cos(h), length * math.sin(h))
                for length, h in zip(
                    [s[0] for s in steps], np.cumsum([s[1] for s in steps]), strict=True
                )
            ],
            axis=0,
        )
    )
)


@given(
    path=st.one_of(smooth_paths, uneven_paths),
    start=st.floats(-0.2, 1.2),
    span=st.floats(0.0, 1.4),
    hint=st.floats(0.0, 1.0),
)
def test_max_abs_curvature_is_the_largest_on_the_interval(path, start, span, hint):
    """Against every vertex inside the interval and its two ends, bit for bit: intervals
    before the start and past the end, of one segment or the whole path, any hint."""
    s_from = start * path.length_m
    s_to = s_from + span * path.length_m
    segment = min(int(hint * path.num_segments), path.num_segments - 1)
    candidates = [abs(path.curvature_at(s_from)), abs(path.curvature_at(s_to))]
    vertices = zip(path._s, path._vertex_curvature, strict=True)
    candidates += [abs(k) for s, k in vertices if s_from < s < s_to]
    assert path.max_abs_curvature(s_from, s_to, hint=segment) == max(candidates)


def test_max_abs_curvature_sees_a_corner_between_any_stations() -> None:
    """A right-angle corner on a path sampled every 0.1 m: from every point of the 3.5 m
    before it, the corner's curvature is the largest ahead."""
    east = [(0.1 * k, 0.0) for k in range(101)]
    north = [(10.0, 0.1 * k) for k in range(1, 101)]
    path = Path(east + north)
    corner = max(abs(k) for k in path._vertex_curvature)
    for k in range(350):
        s_c = 6.5 + 0.01 * k
        assert path.max_abs_curvature(s_c, s_c + 3.5) == corner
