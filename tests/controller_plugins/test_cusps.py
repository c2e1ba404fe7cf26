"""Cusps in the geometry layer: where a path reverses, its sections, and progress across them."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from localmotion.backends.kinematic.shapes import (
    CirclePath,
    FigureEightPath,
    HairpinPath,
    SinusoidPath,
    ThreePointTurnPath,
    WaypointsPath,
)
from localmotion.geometry import (
    Path,
    PathError,
    SectionTracker,
    cusp_arclengths,
    near_reversals,
    split_at_cusps,
)


def test_a_three_point_turn_has_two_cusps_and_alternating_sections() -> None:
    shape = ThreePointTurnPath()
    path = shape.build()
    r = shape.radius_m
    assert cusp_arclengths(path) == pytest.approx(
        [
            shape.straight_m + r * shape.forward_turn_rad,
            shape.straight_m + r * (shape.forward_turn_rad + shape.reverse_turn_rad),
        ],
        abs=1e-3,  # polyline chords are a little shorter than the arcs
    )
    sections = split_at_cusps(path)
    assert [s.reverse for s in sections] == [False, True, False]
    assert sum(s.path.length_m for s in sections) == pytest.approx(path.length_m)
    for before, after in itertools.pairwise(sections):
        assert np.array_equal(before.path.points[-1], after.path.points[0])  # joined at the cusp
        assert after.s_start_m == pytest.approx(before.s_start_m + before.path.length_m)
    # The vehicle ends facing back the way it came: the last tangent points along -x.
    last = sections[-1].path
    assert math.cos(last.heading_at(last.length_m)) == pytest.approx(-1.0, abs=1e-12)


@pytest.mark.parametrize(
    "shape", [SinusoidPath(), CirclePath(), HairpinPath(), FigureEightPath()], ids=lambda s: s.type
)
def test_forward_shapes_have_no_cusps_and_stay_one_section(shape) -> None:
    path = shape.build()
    assert path.cusp_vertices == ()
    (section,) = split_at_cusps(path)
    assert section.path is path and not section.reverse


def test_a_sharp_corner_is_a_corner_even_a_u_turn_unless_declared() -> None:
    # The 100° corner of the issue and a full U-turn: driven forwards all the way.
    for points in ([(0, 0), (10, 0), (8.26, 9.85)], [(0, 0), (2, 0), (1, 0.1), (0, 0.1)]):
        (section,) = split_at_cusps(Path(points))
        assert not section.reverse
    back = Path([(0, 0), (2, 0), (1, 0.1), (0, 0.1)], cusps_m=[2.0])
    assert back.cusp_vertices == (1,)
    assert [s.reverse for s in split_at_cusps(back)] == [False, True]


def test_a_declared_cusp_must_be_an_inner_waypoint_in_order() -> None:
    for cusps in ([1.0], [0.0], [4.0], [3.0, 2.0]):
        with pytest.raises(PathError, match="cusps_m"):
            Path([(0, 0), (2, 0), (2, 2)], cusps_m=cusps)


def test_only_near_reversals_are_detected_and_only_on_request() -> None:
    corner = [(0, 0), (10, 0), (8.26, 9.85)]  # turns by 100°
    assert near_reversals(corner) == []
    back = [(0, 0), (2, 0), (1, 0.1), (0, 0.1)]  # turns back by 174°
    assert near_reversals(back) == [2.0]
    assert near_reversals(back, min_turn_rad=math.radians(175.0)) == []
    with pytest.raises(ValueError, match="135"):
        near_reversals(corner, min_turn_rad=math.radians(95.0))


def test_jitter_shorter_than_min_section_is_not_a_manoeuvre() -> None:
    # 1 cm back and forth in the middle of a straight: two reversals 1 cm apart, both dropped.
    jitter = [(0, 0), (5, 0), (4.99, 0), (10, 0)]
    assert near_reversals(jitter, min_section_m=0.0) == pytest.approx([5.0, 5.01])
    assert near_reversals(jitter) == []


def test_waypoints_declare_reversing_per_waypoint_or_by_detection() -> None:
    points = [(0, 0), (5, 0), (10, 0), (5, 0.1), (0, 0.2)]
    declared = WaypointsPath(points=points, reverse=[False, False, True, True, True]).build()
    detected = WaypointsPath(points=points, detect_reversals_rad=math.radians(150)).build()
    assert declared.cusp_vertices == detected.cusp_vertices == (2,)
    assert WaypointsPath(points=points).build().cusp_vertices == ()
    with pytest.raises(ValueError, match="one per point"):
        WaypointsPath(points=points, reverse=[False, True])
    with pytest.raises(ValueError, match="detect_reversals_rad"):
        WaypointsPath(points=points, detect_reversals_rad=math.radians(100))


def test_section_tracker_reports_whole_path_progress_and_switches_on_the_speed_sign() -> None:
    path = ThreePointTurnPath().build()
    tracker = SectionTracker(path)
    first_cusp, _ = cusp_arclengths(path)
    cusp_x, cusp_y = path.point_at(first_cusp)
    near = tracker.update(cusp_x - 0.01, cusp_y - 0.1, speed_mps=0.0)
    assert tracker.index == 0 and near.s_m == pytest.approx(first_cusp - 0.1, abs=0.02)
    assert tracker.travel_heading() == pytest.approx(path.heading_at(near.s_m))
    # Still moving forwards: stays; moving backwards: takes the reversing section.
    tracker.update(cusp_x - 0.01, cusp_y - 0.1, speed_mps=0.3)
    assert tracker.index == 0
    reversing = tracker.update(cusp_x + 0.01, cusp_y - 0.1, speed_mps=-0.3)
    assert tracker.index == 1 and tracker.section.reverse
    assert reversing.s_m == pytest.approx(first_cusp + 0.1, abs=0.02)
    assert path.point_at(reversing.s_m) == pytest.approx((reversing.x_m, reversing.y_m), abs=1e-9)
    assert path.segment_at(reversing.s_m) == reversing.segment
    # Reversing, the vehicle faces against the tangent: the cusp's heading is continuous.
    assert math.cos(tracker.travel_heading() - path.heading_at(first_cusp - 0.1)) > 0.9


# Random back-and-forth polylines: each step goes on, or turns back (a candidate cusp).
zigzags = st.lists(
    st.tuples(st.floats(0.05, 3.0), st.floats(-math.pi, math.pi)), min_size=2, max_size=30
).map(
    lambda steps: np.cumsum(
        [(0.0, 0.0)]
        + [(length * math.cos(angle), length * math.sin(angle)) for length, angle in steps],
        axis=0,
    )
)


@given(points=zigzags, min_section_m=st.sampled_from([0.0, 0.1, 1.0]))
def test_sections_partition_the_path_and_alternate_direction(points, min_section_m) -> None:
    path = Path(points, cusps_m=near_reversals(points, min_section_m=min_section_m))
    sections = split_at_cusps(path)
    assert [s.reverse for s in sections] == [k % 2 == 1 for k in range(len(sections))]
    joined = np.vstack([sections[0].path.points, *(s.path.points[1:] for s in sections[1:])])
    assert np.array_equal(joined, path.points)
    starts = [s.s_start_m for s in sections]
    assert starts == pytest.approx(
        [0.0, *np.cumsum([s.path.length_m for s in sections[:-1]])], abs=1e-9
    )
    # Each section's length is the whole path's arclength between its ends, to the last ulp.
    bounds = [0, *path.cusp_vertices, len(path) - 1]
    for section, (a, b) in zip(sections, itertools.pairwise(bounds), strict=True):
        assert section.s_start_m == path.s_m[a]
        assert section.path.length_m == path.s_m[b] - path.s_m[a]
    for section in sections:
        assert section.path.cusp_vertices == ()
        if min_section_m == 0.0:  # every near-reversal splits: none is left inside a section
            assert near_reversals(section.path.points, min_section_m=0.0) == []
        else:
            assert section.path.length_m >= min_section_m or len(sections) == 1


def test_the_travel_heading_at_a_corner_is_that_of_the_closest_points_segment() -> None:
    # Outside a right-angle corner the closest point is the corner itself, where both segments
    # are equally close: the projection keeps the first, and so does the travel heading.
    path = Path([(0.0, 0.0), (1.0, 0.0), (1.0, 1.0)])
    tracker = SectionTracker(path)
    corner = tracker.update(1.5, -0.5)
    assert (corner.x_m, corner.y_m, corner.segment) == (1.0, 0.0, 0)
    assert tracker.travel_heading() == 0.0
    tracker.update(0.9, 0.5)  # inside the corner, nearer the second segment
    assert tracker.travel_heading() == pytest.approx(math.pi / 2, abs=1e-15)
