"""Tracking on the built-in shapes is no worse than before issue 11, for every controller."""

from __future__ import annotations

import pytest

from localmotion.backends.kinematic import KinematicBackend
from localmotion.backends.kinematic.builtin import builtin_scenario
from localmotion.config import load_run
from localmotion.plugins import controllers
from localmotion.run import run_episode

# RMS cross-track error [m] of `localmotion run SHAPE -c NAME` (defaults: bicycle, 1.5 m/s) on
# main at 355213e, before issue 11.
RMS_CROSS_TRACK_BEFORE_M = {
    "adaptive_pure_pursuit": {
        "sinusoid": 0.01004,
        "straight": 0.00000,
        "circle": 0.00402,
        "figure_eight": 0.02651,
        "lane_change": 0.00969,
        "s_curve": 0.02738,
        "hairpin": 0.02148,
        "three_point_turn": 0.04225,
        "random": 0.01998,
    },
    "pure_pursuit": {
        "sinusoid": 0.01369,
        "straight": 0.00000,
        "circle": 0.00547,
        "figure_eight": 0.09198,
        "lane_change": 0.01226,
        "s_curve": 0.06057,
        "hairpin": 0.06311,
        "three_point_turn": 0.16841,
        "random": 0.03909,
    },
    "pure_pursuit_circle": {
        "sinusoid": 0.01371,
        "straight": 0.00000,
        "circle": 0.00551,
        "figure_eight": 0.09512,
        "lane_change": 0.01227,
        "s_curve": 0.06145,
        "hairpin": 0.06576,
        "three_point_turn": 0.17536,
        "random": 0.03939,
    },
    "regulated_pure_pursuit": {
        "sinusoid": 0.01338,
        "straight": 0.00000,
        "circle": 0.00539,
        "figure_eight": 0.09072,
        "lane_change": 0.01205,
        "s_curve": 0.05912,
        "hairpin": 0.06173,
        "three_point_turn": 0.21941,
        "random": 0.03875,
    },
    "stanley": {
        "sinusoid": 0.00224,
        "straight": 0.00000,
        "circle": 0.00733,
        "figure_eight": 0.00981,
        "lane_change": 0.00119,
        "s_curve": 0.00623,
        "hairpin": 0.00735,
        "three_point_turn": 0.03709,
        "random": 0.00427,
    },
}
# Now the vehicle stops on the path's end instead of 0.2 m short: on `straight` the
# sub-millimetre overshoot past the end counts as distance from the path (measured 1e-5 m RMS).
OVERSHOOT_FLOOR_M = 1e-4

CASES = [(name, shape) for name, shapes in RMS_CROSS_TRACK_BEFORE_M.items() for shape in shapes]


@pytest.mark.parametrize(("name", "shape"), CASES, ids=[f"{n}-{s}" for n, s in CASES])
def test_rms_cross_track_within_five_percent_of_before(name: str, shape: str) -> None:
    run = load_run({"scenario": builtin_scenario(shape), "controller": {"type": name}})
    result = run_episode(
        KinematicBackend(), run.scenario, controllers().get(name).cls(run.controller)
    )
    assert result.status.value == "goal", result.error
    before = RMS_CROSS_TRACK_BEFORE_M[name][shape]
    assert result.metrics["rms_cross_track_m"] <= max(1.05 * before, OVERSHOOT_FLOOR_M)
