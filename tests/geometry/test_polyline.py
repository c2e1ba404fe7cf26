"""Raw polyline helpers shared by `Path` and the backends."""

from __future__ import annotations

import numpy as np
import pytest

from localmotion.geometry import Path
from localmotion.geometry.polyline import arclengths, cut_at, points_at, segment_lengths

L_SHAPE = np.array([[0.0, 0.0], [3.0, 0.0], [3.0, 4.0]])


def test_segment_lengths_and_arclengths() -> None:
    assert segment_lengths(L_SHAPE).tolist() == [3.0, 4.0]
    assert arclengths(L_SHAPE).tolist() == [0.0, 3.0, 7.0]
    assert Path(L_SHAPE).s_m.tolist() == arclengths(L_SHAPE).tolist()


def test_points_at_interpolates_and_clamps_to_the_ends() -> None:
    points = points_at(L_SHAPE, arclengths(L_SHAPE), [-1.0, 1.5, 3.0, 5.0, 9.0])
    assert points.tolist() == [[0.0, 0.0], [1.5, 0.0], [3.0, 0.0], [3.0, 2.0], [3.0, 4.0]]


@pytest.mark.parametrize(
    ("length_m", "expected"),
    [
        (5.0, [[0.0, 0.0], [3.0, 0.0], [3.0, 2.0]]),
        (3.0, [[0.0, 0.0], [3.0, 0.0]]),  # a vertex at the cut is not repeated
        (1.0, [[0.0, 0.0], [1.0, 0.0]]),
        (7.0, L_SHAPE.tolist()),
        (50.0, L_SHAPE.tolist()),
    ],
)
def test_cut_at_ends_at_the_arclength(length_m, expected) -> None:
    assert cut_at(L_SHAPE, length_m).tolist() == expected
    assert cut_at(L_SHAPE, length_m, arclengths(L_SHAPE)).tolist() == expected
