"""Path construction, arclength queries, projections and circle intersections."""

from __future__ import annotations

import gc
import math
import weakref

import numpy as np
import pytest
from conftest import recorded_track

from localmotion.backends.kinematic.shapes import CirclePath, FigureEightPath, HairpinPath
from localmotion.errors import ConfigError
from localmotion.geometry import (
    Path,
    PathError,
    Pose2D,
    PoseError,
    ProgressTracker,
    SectionTracker,
    split_at_cusps,
)

LESSON_EXERCISE = [(0.0, 0.0), (5.0, 0.0), (8.0, 2.0), (10.0, 5.0)]


@pytest.mark.parametrize(
    ("waypoints", "message"),
    [
        ([(0.0, 0.0), (math.nan, 1.0), (2.0, 2.0)], r"waypoints\[1\].*not finite"),
        ([(0.0, math.inf), (1.0, 1.0)], r"waypoints\[0\].*not finite"),
        ([(1.0, 2.0)], "1 distinct point"),
        ([(1.0, 2.0)] * 5, "1 distinct point"),
        ([], "shape"),
        ([1.0, 2.0, 3.0], "shape"),
        ([("a", "b"), (1, 2)], "not a list of"),
    ],
)
def test_bad_waypoints_are_rejected_with_the_reason(waypoints, message) -> None:
    with pytest.raises(PathError, match=message):
        Path(waypoints)


def test_repeated_consecutive_points_are_dropped() -> None:
    path = Path([(0, 0), (0, 0), (1, 0), (1, 0), (1, 0), (1, 1)])
    assert len(path) == 3
    assert path.length_m == pytest.approx(2.0)


def test_arclength_point_heading_and_curvature() -> None:
    path = Path(LESSON_EXERCISE)
    assert path.s_m.tolist() == pytest.approx(
        [0.0, 5.0, 5.0 + math.hypot(3, 2), 5.0 + math.hypot(3, 2) + math.hypot(2, 3)]
    )
    assert path.point_at(2.5) == pytest.approx((2.5, 0.0))
    assert path.point_at(-1.0) == pytest.approx((0.0, 0.0))
    assert path.point_at(1e9) == pytest.approx((10.0, 5.0))
    assert path.heading_at(6.0) == pytest.approx(math.atan2(2, 3))
    circle = CirclePath(radius_m=4.0).build()
    for s in np.linspace(1.0, circle.length_m - 1.0, 7):
        assert circle.curvature_at(float(s)) == pytest.approx(0.25, rel=1e-3)


def test_blended_heading_turns_only_within_a_window_around_each_vertex() -> None:
    # A 100 m straight, then 2 m segments turning 0.2 rad each: the heading stays exact on the
    # straight up to half the short segment (1 m) before the vertex, is halfway at the vertex
    # and on evenly spaced points runs linearly between segment midpoints.
    turn = 0.2
    points = [(0.0, 0.0), (100.0, 0.0)]
    for k in range(1, 4):
        x, y = points[-1]
        points.append((x + 2.0 * math.cos(k * turn), y + 2.0 * math.sin(k * turn)))
    path = Path(points)
    for s in (0.0, 50.0, 98.99):
        assert path.blended_heading_at(s) == pytest.approx(0.0, abs=1e-12)
    assert path.blended_heading_at(100.0) == pytest.approx(0.5 * turn)
    assert path.blended_heading_at(99.5) == pytest.approx(0.25 * turn)
    assert path.blended_heading_at(101.0) == pytest.approx(turn)  # the short segment's middle
    assert path.blended_heading_at(102.5) == pytest.approx(1.75 * turn)
    # Clamped to the end segments' own headings.
    assert path.blended_heading_at(-1.0) == 0.0
    assert path.blended_heading_at(1e9) == pytest.approx(path.heading_at(1e9))
    assert path.blended_heading_at(path.length_m - 0.5) == pytest.approx(3.0 * turn)


def test_blended_heading_is_continuous_across_vertices_and_wraps() -> None:
    # Headings either side of ±π: the blend takes the short way across the wrap.
    path = Path([(0.0, 0.0), (-1.0, 0.1), (-2.0, 0.0), (-3.0, -0.5), (-3.5, -2.0)])
    for s_vertex in path.s_m[1:-1].tolist():
        before = path.blended_heading_at(s_vertex - 1e-9)
        after = path.blended_heading_at(s_vertex + 1e-9)
        assert abs(math.remainder(after - before, 2.0 * math.pi)) < 1e-6
    samples = [path.blended_heading_at(s) for s in np.linspace(0.0, path.length_m, 400)]
    steps = np.abs(np.remainder(np.diff(samples) + math.pi, 2.0 * math.pi) - math.pi)
    assert steps.max() < 0.05  # no step anywhere (the vertices turn by up to 0.8 rad)


def test_projection_is_signed_left_positive() -> None:
    path = Path([(0, 0), (10, 0)])
    left, right = path.project(3.0, 2.0), path.project(4.0, -1.5)
    assert (left.s_m, left.lateral_m, left.segment) == pytest.approx((3.0, 2.0, 0))
    assert (right.s_m, right.lateral_m) == pytest.approx((4.0, -1.5))


def test_circle_lookahead_matches_the_lesson_exercise() -> None:
    path = Path(LESSON_EXERCISE)
    hit = path.circle_exit(1.0, -1.0, 2.5, path.project(1.0, -1.0))
    assert hit is not None
    assert hit.segment == 0
    assert (hit.x_m, hit.y_m) == pytest.approx((3.29128785, 0.0), abs=1e-8)


def test_circle_lookahead_finds_later_segments_and_reports_none_past_the_end() -> None:
    path = Path(LESSON_EXERCISE)
    hit = path.circle_exit(4.0, 0.5, 2.0, path.project(4.0, 0.5))
    assert hit is not None and hit.segment == 1
    assert math.hypot(hit.x_m - 4.0, hit.y_m - 0.5) == pytest.approx(2.0)
    assert path.circle_exit(9.5, 4.5, 3.0, path.project(9.5, 4.5)) is None
    far = path.circle_exit(2.0, -10.0, 1.0, path.project(2.0, -10.0))
    assert far is None


def test_world_body_round_trip() -> None:
    pose = Pose2D(1.0, 2.0, 0.7)
    bx, by = pose.to_body(4.0, -3.0)
    assert pose.to_world(bx, by) == pytest.approx((4.0, -3.0))
    assert Pose2D(0.0, 0.0, math.pi / 2).to_body(0.0, 1.0) == pytest.approx((1.0, 0.0))


def _drive_along(path: Path, lateral_m: float, step_m: float) -> list[float]:
    """Progress reported by a tracker for points offset from the path, stepping along it."""
    tracker = ProgressTracker(path)
    progress = []
    for s in np.arange(0.0, path.length_m, step_m):
        x, y = path.point_at(float(s))
        heading = path.heading_at(float(s))
        progress.append(
            tracker.update(x - lateral_m * math.sin(heading), y + lateral_m * math.cos(heading)).s_m
        )
    return progress


@pytest.mark.parametrize(
    "shape",
    [FigureEightPath(), HairpinPath(radius_m=0.6, straight_m=8.0)],
    ids=["figure_eight_crossing", "hairpin_branches_1.2m_apart"],
)
def test_progress_never_jumps_to_the_other_branch(shape) -> None:
    path = shape.build()
    progress = np.asarray(_drive_along(path, lateral_m=0.25, step_m=0.05))
    jumps = np.diff(progress)
    assert jumps.min() > -0.01  # polyline normals wobble a little near vertices
    assert jumps.max() < 0.5
    assert progress[-1] > path.length_m - 0.5


def test_global_search_would_jump_where_local_search_does_not() -> None:
    # The premise of the previous test: on the hairpin a whole-path search does pick the other
    # branch for a point offset towards it, so the local search is what keeps the progress.
    path = HairpinPath(radius_m=0.6, straight_m=8.0).build()
    x, y = 4.0, 0.7  # above the first straight, nearer the return branch at y = 1.2
    assert path.project(x, y).s_m > path.length_m / 2
    tracker = ProgressTracker(path)
    tracker.update(4.0, 0.0)
    assert tracker.update(x, y).s_m < path.length_m / 2


def test_progress_passes_where_a_recorder_stood_still() -> None:
    """Standing, the recorder left a tangle of jitter that doubles back on itself by
    centimetres. Its vertex nearest a passing vehicle was a local minimum of the distance that
    the local search never left: the progress stayed there while the vehicle drove on."""
    track, line = recorded_track(np.random.default_rng(3))
    tracker = ProgressTracker(track)
    progress = [tracker.update(*line.point_at(float(s))) for s in np.arange(0.0, 60.0, 0.05)]
    assert np.diff([p.s_m for p in progress]).min() > -0.2  # back and forth in a tangle only
    assert max(p.distance_m for p in progress) < 0.2
    assert progress[-1].s_m > track.length_m - 1.0


def test_a_corner_that_turns_back_for_good_is_not_looked_past() -> None:
    """Past a vertex where the path turns back by 171° and stays away, the nearest point stays
    the vertex for a vehicle that overshoots it, however finely the leg after it is drawn."""
    back = [(10.0 - 0.1 * k, 0.015 * k) for k in range(1, 101)]
    path = Path([(0.0, 0.0), (10.0, 0.0), *back])
    tracker = ProgressTracker(path)
    tracker.update(9.0, 0.0)
    for x in (10.2, 10.5, 11.0):
        assert tracker.update(x, 0.1).s_m == pytest.approx(10.0)
    assert tracker.update(9.0, 0.16).s_m == pytest.approx(11.0, abs=0.02)  # on the leg back


def test_resampled_keeps_shape_and_length() -> None:
    path = CirclePath(radius_m=3.0).build()
    dense = path.resampled(5000)
    assert len(dense) == 5000
    assert dense.length_m == pytest.approx(path.length_m, rel=1e-5)  # chords of chords
    with pytest.raises(PathError, match="num_points"):
        path.resampled(1)


def test_sub_path_measures_arclength_as_the_whole_path_does() -> None:
    path = Path([(0.0, 0.0), (0.1, 0.0), (0.1, 0.2), (0.3, 0.2), (1.0, 1.0)])
    sub = path.sub_path(1, 3)
    assert sub.points.tolist() == path.points[1:4].tolist()
    assert sub.s_m.tolist() == (path.s_m[1:4] - path.s_m[1]).tolist()
    assert sub.length_m == path.s_m[3] - path.s_m[1]
    assert sub.point_at(0.1) == pytest.approx((0.1, 0.1))
    for first, last in [(2, 2), (3, 1), (-1, 2), (0, 5)]:
        with pytest.raises(PathError, match="sub_path"):
            path.sub_path(first, last)


@pytest.mark.parametrize("tracked", [False, True], ids=["project", "tracker"])
def test_lateral_offset_past_the_ends_is_against_the_extended_end_segment(tracked) -> None:
    path = Path([(0.0, 0.0), (20.0, 0.0)])

    def project(x: float, y: float):
        if not tracked:
            return path.project(x, y)
        tracker = ProgressTracker(path)
        tracker.update(10.0, 0.5)  # then a local search from the middle
        return tracker.update(x, y)

    for x, s, beyond in [(-3.0, 0.0, -3.0), (23.0, 20.0, 3.0)]:
        lateral = [project(x, y).lateral_m for y in (0.0, 1e-12, -1e-12)]
        assert lateral == [0.0, 1e-12, -1e-12]
        far_left = project(x, 2.0)
        assert (far_left.s_m, far_left.lateral_m, far_left.beyond_m) == (s, 2.0, beyond)
        assert far_left.distance_m == pytest.approx(math.hypot(3.0, 2.0))
    inside = project(7.0, -1.5)
    assert (inside.lateral_m, inside.beyond_m) == (-1.5, 0.0)


def test_lateral_offset_past_a_bent_end_follows_that_segment() -> None:
    path = Path([(0.0, 0.0), (10.0, 0.0), (10.0, 10.0)])  # ends heading +y along x = 10
    past = path.project(10.5, 13.0)
    assert (past.segment, past.s_m) == (1, 20.0)
    assert past.lateral_m == pytest.approx(-0.5)  # right of the +y direction
    assert past.beyond_m == pytest.approx(3.0)
    before = path.project(-4.0, 0.25)
    assert (before.lateral_m, before.beyond_m) == (0.25, -4.0)


@pytest.mark.parametrize(
    ("waypoints", "message"),
    [
        ([(0.0, 0.0), (1e308, 1e308)], r"waypoints\[1\].*out of range.*1e\+09"),
        ([(0.0, 0.0), (-2e9, 0.0)], r"waypoints\[1\].*out of range"),
        ([(-9e8, 0.0), (9e8, 0.0)], "1.8e\\+09 m long; at most 1e\\+09 m"),
    ],
)
def test_paths_too_large_to_represent_are_rejected(waypoints, message) -> None:
    with pytest.raises(PathError, match=message) as error:
        Path(waypoints)
    assert isinstance(error.value, ConfigError)


@pytest.mark.parametrize(
    "waypoints",
    [[(0, 0), (1, 0), (0, 0)], [(0, 0), (1, 0), (1, 1), (0, 1), (0, 0)]],
    ids=["there_and_back", "closed_square"],
)
def test_resampling_a_path_that_comes_back_keeps_the_vertex_farthest_away(waypoints) -> None:
    path = Path(waypoints)
    for n in (2, 4, 6):
        resampled = path.resampled(n)
        assert resampled.length_m <= path.length_m + 1e-12
        assert resampled.length_m >= 0.5 * path.length_m
    assert Path(waypoints).resampled(2).points.tolist() == [
        [0.0, 0.0],
        [1.0, 0.0] if len(waypoints) == 3 else [1.0, 1.0],
        [0.0, 0.0],
    ]
    assert Path(waypoints).resampled(5).points[2].tolist() in ([1.0, 0.0], [1.0, 1.0])


def test_queries_at_a_non_finite_point_name_the_coordinate() -> None:
    path = Path(LESSON_EXERCISE)
    with pytest.raises(PoseError, match=r"Path.project: x_m=nan is not finite"):
        path.project(math.nan, 0.0)
    with pytest.raises(PoseError, match=r"Path.project_near: y_m=inf is not finite"):
        path.project_near(1.0, math.inf, 0)
    with pytest.raises(PoseError, match=r"yaw_rad=-inf"):
        Pose2D(0.0, 0.0, -math.inf)


def test_repeats_are_measured_from_the_last_point_kept() -> None:
    # 7.9e-13 then 1.06e-12 m steps: the middle point is a repeat of the first, and the last
    # lies only 2.7e-13 m from the first, so it is one too.
    a, x, b = (
        (-25.039242470521206, -21.868732306685768),
        (-25.039242470520417, -21.868732306685832),
        (-25.03924247052146, -21.868732306685672),
    )
    with pytest.raises(PathError, match="1 distinct point"):
        Path([a, x, b])
    path = Path([a, x, b, (0.0, 0.0)])
    assert path.points.tolist() == [list(a), [0.0, 0.0]]
    assert np.diff(path.s_m).min() > 1e-12


def test_a_tracker_takes_the_progress_another_found_on_its_own_section() -> None:
    # Two trackers of one path: the second takes what the first found where it tracks the
    # same section (the same object), and searches itself elsewhere.
    path = Path([(0.0, 0.0), (4.0, 0.0), (8.0, 0.0), (4.0, 0.5), (0.0, 0.5)], cusps_m=[8.0])
    loop, follower = SectionTracker(path), SectionTracker(path)
    given = loop.progress(3.0, 0.2, 1.0)
    assert given.section is follower.section.path is split_at_cusps(path)[0].path
    assert follower.update(3.0, 0.2, None, given) is given.whole
    assert follower.local is given.local
    assert follower.update(3.1, 0.2) == loop.update(3.1, 0.2, 1.0)  # from the same place
    follower.advance()  # on the reversing section now, the loop's progress is not its own
    assert follower.update(7.5, 0.1, None, loop.progress(7.5, 0.1, 1.0)).s_m > 8.0
    whole = SectionTracker(path, reverses=False)  # one section, the whole path: another
    assert whole.update(3.0, 0.2, None, given) is not given.whole


def test_the_shared_sections_keep_no_path_alive() -> None:
    with_cusp = Path([(0.0, 0.0), (4.0, 0.0), (8.0, 0.0), (4.0, 0.5)], cusps_m=[8.0])
    straight = Path([(0.0, 0.0), (4.0, 0.0)])
    for path in (with_cusp, straight):
        assert split_at_cusps(path)[0].path is SectionTracker(path).section.path
    gone = [weakref.ref(with_cusp), weakref.ref(straight)]
    del with_cusp, straight, path
    gc.collect()
    assert [ref() for ref in gone] == [None, None]
