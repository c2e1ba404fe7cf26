"""The ego's body swept along its path, and its clearance to another body."""

from __future__ import annotations

import math

import numpy as np
import pytest

from localmotion.backends.sumo.footprint import clearances_m, swept_bodies
from localmotion.geometry import Path


def _box(x_m: float, y_m: float, half_length_m: float, half_width_m: float):
    return [
        (x_m + half_length_m, y_m + half_width_m),
        (x_m + half_length_m, y_m - half_width_m),
        (x_m - half_length_m, y_m - half_width_m),
        (x_m - half_length_m, y_m + half_width_m),
    ]


def test_the_gap_between_boxes_is_the_distance_between_their_sides() -> None:
    path = Path([[0.0, 0.0], [10.0, 0.0]])
    places_m, bodies = swept_bodies(path, 0.0, 0.0, 3.6, 0.9, 1.8)
    assert places_m.tolist() == [0.0, 0.0]
    beside = clearances_m(bodies, _box(1.0, 0.9 + 0.3 + 1.0, 2.0, 1.0))  # 0.3 m to its left
    assert beside == pytest.approx([0.3, 0.3])
    ahead = clearances_m(bodies, _box(3.6 + 0.7 + 2.0, 0.0, 2.0, 1.0))  # 0.7 m ahead
    assert ahead == pytest.approx([0.7, 0.7])
    assert clearances_m(bodies, _box(1.0, 0.5, 2.0, 1.0)).tolist() == [0.0, 0.0]  # overlapping


def test_in_a_turn_the_front_swings_out_over_the_path_s_side() -> None:
    """On a quarter circle of radius 6 m the body's front reaches beyond the path's side by
    far more than a band of half the body's width: a box 0.05 m outside that band is hit."""
    radius_m = 6.0
    angles = np.linspace(0.0, 0.5 * math.pi, 60)
    path = Path(np.column_stack([radius_m * np.sin(angles), radius_m - radius_m * np.cos(angles)]))
    places_m, bodies = swept_bodies(path, 0.0, path.length_m, 3.6, 0.9, 1.8)
    assert places_m[0] == 0.0 and places_m[-1] == pytest.approx(path.length_m)
    out_m = radius_m + 0.9 + 0.1  # a 0.1 m box centred 0.1 m outside the band
    box = _box(out_m * math.sin(0.8), radius_m - out_m * math.cos(0.8), 0.05, 0.05)
    gaps = clearances_m(bodies, box)
    assert gaps.min() == 0.0
    assert gaps[0] > 1.0  # not yet near it at the start
