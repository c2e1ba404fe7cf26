"""The episode figure has the panels an engineer reads, marks what happened, and draws the road
of the backends that have one (SUMO and highway-env run for real)."""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
from matplotlib.collections import PolyCollection
from PIL import Image

from localmotion.run import prepare_run
from localmotion.run.plot import PANELS, episode_figure, plot_episode

ROOT = Path(__file__).resolve().parents[2]


def panels(fig) -> dict[str, object]:
    return {ax.get_label(): ax for ax in fig.axes if ax.get_label() in PANELS}


def legend_labels(ax) -> list[str]:
    return [text.get_text() for text in ax.get_legend().get_texts()]


def lines_with_data(ax) -> int:
    """Time series drawn on `ax` (not the marker lines: zero, events, direction changes)."""
    series = [np.asarray(line.get_ydata(), dtype=float) for line in ax.get_lines()]
    return sum(1 for y in series if len(y) > 2 and np.isfinite(y).any())


def test_every_panel_is_drawn_with_its_data(tmp_path: Path) -> None:
    run = prepare_run("lesson")
    result = run.execute()
    fig = episode_figure(result, run.title)
    found = panels(fig)
    assert list(found) == list(PANELS)
    assert "tracking error" in found["tracking error"].get_title()
    for name in ("tracking error", "steering", "speed", "lookahead"):
        assert lines_with_data(found[name]) >= 1, name
        assert found[name].get_xlim()[1] == pytest.approx(result.log.columns()["time_s"][-1], 0.1)
    assert "lookahead points" in legend_labels(found["map"])
    file = plot_episode(result, tmp_path / "plot.png", run.title)
    with Image.open(file) as png:
        assert png.size[0] >= 1400 and png.size[1] >= 800


def test_stanley_reference_points_cusps_and_reversing_are_named() -> None:
    run = prepare_run("three_point_turn", controller="stanley")
    result = run.execute()
    found = panels(episode_figure(result, run.title))
    labels = legend_labels(found["map"])
    assert not any(label.startswith("lookahead") for label in labels)
    assert any(label.startswith("reference points") for label in labels)
    assert "cusp (reverses)" in labels and "driven in reverse" in labels
    assert lines_with_data(found["lookahead"]) == 0  # Stanley reports no lookahead
    assert "no lookahead" in found["lookahead"].texts[0].get_text()
    speed = found["speed"]
    bands = [patch for patch in speed.patches]  # reversing shaded on the time panels
    assert bands, "the reversing stretch is not shaded"
    dotted = [line for line in speed.get_lines() if line.get_linestyle() == ":"]
    assert len(dotted) == 2  # the two direction changes at the cusps


FIGURE_SCRIPT = """
    import json, sys
    from pathlib import Path
    from matplotlib.collections import PolyCollection
    from localmotion.interfaces.scene import HasScenery
    from localmotion.plugins import make_backend
    from localmotion.run import prepare_run
    from localmotion.run.plot import PANELS, episode_figure, plot_episode

    run = prepare_run(sys.argv[1], overrides=sys.argv[2:])
    backend = make_backend(run.config.scenario.type)
    result = run.execute(backend)
    scenery = backend.scenery() if isinstance(backend, HasScenery) else None
    fig = episode_figure(result, run.title, scenery)
    ax = next(a for a in fig.axes if a.get_label() == "map")
    road = [c for c in ax.collections if isinstance(c, PolyCollection)]
    print(json.dumps({
        "panels": [a.get_label() for a in fig.axes if a.get_label() in PANELS],
        "legend": [t.get_text() for t in ax.get_legend().get_texts()],
        "road_shapes": sum(len(c.get_paths()) for c in road),
        "notes": [t.get_text() for t in ax.texts],
        "status": result.status.value,
    }))
    plot_episode(result, Path("plot.png"), run.title, scenery)
"""


def figure_manifest(tmp_path: Path, scenario: str, *overrides: str) -> dict:
    """Run `scenario` in a fresh interpreter (libsumo: one simulation per process)."""
    done = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(FIGURE_SCRIPT), scenario, *overrides],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    with Image.open(tmp_path / "plot.png") as png:
        assert png.size[0] >= 1400
    return json.loads(done.stdout.strip().splitlines()[-1])


def test_sumo_figure_draws_the_lanes_and_the_stop_at_the_red_light(tmp_path: Path) -> None:
    if importlib.util.find_spec("libsumo") is None:
        pytest.skip("the sumo extra is not installed")
    grid = str(ROOT / "sumo_scenarios" / "grid" / "grid.yaml")
    manifest = figure_manifest(tmp_path, grid, "scenario.time_limit_s=40")
    assert manifest["panels"] == list(PANELS)
    assert manifest["road_shapes"] > 20  # lanes and junctions of the 3 x 3 grid
    assert "lanes (SUMO network)" in manifest["legend"]
    assert "stop (standing ≥ 1 s)" in manifest["legend"]
    assert any(note.endswith("red light") for note in manifest["notes"]), manifest["notes"]


def test_highway_figure_draws_the_lanes(tmp_path: Path) -> None:
    if importlib.util.find_spec("highway_env") is None:
        pytest.skip("the highway extra is not installed")
    track = str(ROOT / "examples" / "racetrack.yaml")
    manifest = figure_manifest(tmp_path, track, "scenario.time_limit_s=3")
    assert manifest["panels"] == list(PANELS)
    assert manifest["road_shapes"] >= 10  # the track's lanes, two per road
    assert "lanes (highway-env road)" in manifest["legend"]


def test_kinematic_figure_draws_no_road() -> None:
    run = prepare_run("hairpin")
    ax = panels(episode_figure(run.execute(), run.title))["map"]
    assert not [c for c in ax.collections if isinstance(c, PolyCollection)]
