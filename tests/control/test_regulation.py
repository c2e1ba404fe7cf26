"""The speed heuristics of `localmotion.control.regulation`."""

from __future__ import annotations

from localmotion.control.regulation import approach_constraint


def test_an_approach_distance_of_zero_disables_the_approach_constraint() -> None:
    # Found by fuzzing: a progress a rounding unit past the end (path left -1e-16 m) with
    # d_a = 0 divided by zero.
    assert approach_constraint(2.0, 0.3, -1e-16, 0.0, 0.1) == 2.0
    assert approach_constraint(2.0, 0.3, 0.5, 1.0, 0.1) == 2.0 * 0.3
