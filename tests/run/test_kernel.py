"""The compiled loop's own arithmetic against the scalar code it restates (the loop as a
whole is held to the scalar episodes in `test_batch.py`), and the search's window."""

from __future__ import annotations

import math
from bisect import bisect_left

import numpy as np
import pytest
from conftest import recorded_track
from hypothesis import assume, example, given
from hypothesis import strategies as st

from localmotion.geometry import Path, arrays, wrap_angle
from localmotion.geometry.path import SKIP_SHARE
from localmotion.run.compiled import path_arrays
from localmotion.run.kernel import compiled_query

_circle_exit = compiled_query(arrays.circle_exit)
_max_abs_curvature = compiled_query(arrays.max_abs_curvature)
_project_near = compiled_query(arrays.project_near)
_skip_from = compiled_query(arrays.skip_from)
_wrap = compiled_query(arrays.wrap)


@given(st.floats(allow_nan=False, allow_infinity=False, min_value=-1e6, max_value=1e6))
@example(0.0)
@example(-0.0)
@example(math.pi)
@example(-math.pi)
@example(3 * math.pi)
@example(-3 * math.pi)
@example(math.nextafter(-math.pi, 0.0))
@example(1e300)
def test_wrap_is_python_s_float_remainder_bit_for_bit(angle: float) -> None:
    wrapped, expected = _wrap(angle), wrap_angle(angle)
    assert wrapped == expected
    assert math.copysign(1.0, wrapped) == math.copysign(1.0, expected)


@st.composite
def _circle_queries(draw: st.DrawFn) -> tuple[Path, float, float, float]:
    """A random polyline (sparse or dense, with sharp turns), a centre near it, a radius."""
    count = draw(st.integers(2, 60))
    steps = draw(
        st.lists(
            st.tuples(st.floats(0.05, 3.0), st.floats(-2.5, 2.5)),
            min_size=count - 1,
            max_size=count - 1,
        )
    )
    points, heading = [(0.0, 0.0)], 0.0
    for length, turn in steps:
        heading += turn
        x, y = points[-1]
        points.append((x + length * math.cos(heading), y + length * math.sin(heading)))
    path = Path(points)
    s = draw(st.floats(0.0, 1.0)) * path.length_m
    x, y = path.point_at(s)
    cx = x + draw(st.floats(-3.0, 3.0))
    cy = y + draw(st.floats(-3.0, 3.0))
    hint = draw(st.integers(0, count - 2))
    return path, cx, cy, draw(st.floats(0.1, 6.0)), hint


LONG_SEGMENT = Path([(0.0, 0.0), (10.0, 0.0)])
HAIRPIN = Path([(0.0, 0.0), (4.0, 0.0), (4.0, 0.6), (0.0, 0.6)])


@given(_circle_queries())
@example((LONG_SEGMENT, 5.0, 0.5, 1.0, 0))  # the segment cut twice: the crossing further on
@example((LONG_SEGMENT, 5.0, 3.0, 1.0, 0))  # off by more than the radius: no exit
@example((HAIRPIN, 1.0, 0.1, 1.5, 0))  # the path comes back into the circle
def test_circle_exit_is_path_circle_exit(query: tuple[Path, float, float, float, int]) -> None:
    """From the local projection the follower would have (around a random segment)."""
    path, cx, cy, radius, hint = query
    seg, s_vertex, _, geo = path_arrays(path)
    start = path.project_near(cx, cy, hint)
    proj = np.array([*start[:7]], dtype=float)
    found, x, y = _circle_exit(seg, s_vertex, geo, cx, cy, radius, proj)
    hit = path.circle_exit(cx, cy, radius, start)
    assert found == (hit is not None)
    if hit is not None:
        assert (x, y) == (hit.x_m, hit.y_m)


@given(
    st.lists(st.floats(0.01, 5.0), min_size=1, max_size=40),
    st.tuples(st.integers(0, 39), st.floats(0.0, 50.0)),
)
@example([0.5] * 10, (3, 1.0))  # evenly spaced: the guess is exact
@example([0.2, 0.3, 0.2, 0.2, 0.3, 1.1], (0, 4 / 3))  # the guess one past a vertex at the target
def test_skip_from_is_bisect_left(lengths: list[float], drawn: tuple[int, float]) -> None:
    """The compiled and the scalar skip: the guess from the spacing, the bisection where the
    guess misses."""
    along = np.concatenate([[0.0], np.cumsum(lengths)])
    path = Path(np.column_stack([along, np.zeros_like(along)]))
    s_vertex = np.array(path.s_m)
    vertices = s_vertex.tolist()
    draws = [(k, gap) for k in range(len(lengths)) for gap in (0.0, 0.26, 1.0, 3.7, 1e3)]
    draws.append((drawn[0] % len(lengths), drawn[1]))
    for k, gap_m in draws:
        expected = bisect_left(vertices, vertices[k] + SKIP_SHARE * gap_m, k + 1)
        assert _skip_from(s_vertex, k, gap_m) == expected
        assert path._skip_from(k, gap_m) == expected


@given(_circle_queries(), st.floats(-0.2, 1.2), st.floats(0.0, 1.4))
def test_max_abs_curvature_is_path_max_abs_curvature(
    query: tuple[Path, float, float, float, int], start: float, span: float
) -> None:
    """The compiled range-maximum lookup against the scalar one, bit for bit (random paths,
    intervals before the start and past the end, any hint)."""
    path, _, _, _, hint = query
    seg, s_vertex, vertex, _ = path_arrays(path, ranges=True)
    s_from = start * path.length_m
    s_to = s_from + span * path.length_m
    expected = path.max_abs_curvature(s_from, s_to, hint=hint)
    assert _max_abs_curvature(seg, s_vertex, vertex, s_from, s_to, hint) == expected


@given(
    _circle_queries(),
    st.sampled_from([0.3, 1.0, 2.5, 10.0, math.inf]),
    st.floats(-12.0, 12.0),
)
@example((LONG_SEGMENT, 5.0, 0.5, 1.0, 0), 10.0, 0.0)
@example((HAIRPIN, 1.0, 0.1, 1.5, 0), 0.3, 0.0)  # the window ends before the minimum
def test_project_near_is_path_project_near(
    query: tuple[Path, float, float, float, int], window_m: float, shift_m: float
) -> None:
    """From a random segment, within windows short and long (the compiled search looks up the
    window's end only when it gets near it): the same segment and closest point."""
    path, x, y, _, hint = query
    x += shift_m  # sometimes far along the path from the hint
    seg, s_vertex, _, _ = path_arrays(path)
    out = np.empty(7)
    _project_near(seg, s_vertex, x, y, hint, window_m, out)
    expected = path.project_near(x, y, hint, window_m)
    assert (int(out[3]), out[0], out[1], out[2]) == (
        expected.segment,
        expected.x_m,
        expected.y_m,
        expected.s_m,
    )
    assert out[4] == pytest.approx(expected.distance_m, rel=1e-15, abs=1e-15)


def test_the_compiled_search_passes_a_recorder_s_tangle_as_path_does() -> None:
    """Tick by tick past the jitter a recorder left standing still (looked past from a vertex
    where the path turns back, `Path._past_detour`): the same segment and closest point."""
    track, line = recorded_track(np.random.default_rng(3))
    seg, s_vertex, _, _ = path_arrays(track)
    out, hint = np.empty(7), 0
    for s in np.arange(0.0, line.length_m, 0.05):
        x, y = line.point_at(float(s))
        expected = track.project_near(x, y, hint, 10.0)
        _project_near(seg, s_vertex, x, y, hint, 10.0, out)
        assert (int(out[3]), out[0], out[1], out[2]) == (
            expected.segment,
            expected.x_m,
            expected.y_m,
            expected.s_m,
        )
        hint = expected.segment
    assert expected.s_m > track.length_m - 1.0


@given(
    _circle_queries(),
    st.sampled_from([0.0, 0.3, 1.0, 2.5, 10.0]),
    st.floats(-12.0, 12.0),
)
@example((HAIRPIN, 1.0, 0.7, 1.5, 0), 0.3, 6.0)  # the window ends before the minimum
@example((HAIRPIN, 1.0, 0.7, 1.5, 2), 0.0, 4.0)  # backwards, a window of none
def test_the_search_looks_up_its_window_end_only_where_that_changes_nothing(
    query: tuple[Path, float, float, float, int], window_m: float, shift_m: float
) -> None:
    """`Path._descend` from a random segment, the window's far end looked up lazily (as
    `project_near` and the compiled search run it) and looked up first: the same segment and
    foot, within windows short and long."""
    path, x, y, _, hint = query
    x += shift_m  # sometimes far along the path from the hint
    along, length = path._along(hint, x, y)
    assume(not 0.0 <= along <= length)  # the foot off the hint segment: a descent
    forward = along > length
    s0 = path.s_m[hint]
    s_bound = s0 + length + window_m if forward else s0 - window_m
    bound = path.segment_at(s_bound, hint)
    lazy = (hint, -1) if forward else (-1, hint)
    eager = (hint, bound) if forward else (bound, hint)
    assert path._descend(hint, along, *lazy, x, y, s_bound) == path._descend(
        hint, along, *eager, x, y, s_bound
    )
