"""Episode keys hash the contents of every input file: an edited file re-runs exactly the
episodes that read it, and only those."""

from __future__ import annotations

import hashlib
import json
import shutil
from pathlib import Path

from hypothesis import given
from hypothesis import strategies as st

from localmotion.sweep import InlineExecutor, load_benchmark, read_traces, run_benchmark
from localmotion.sweep.episodes import episode_key

from .conftest import write_benchmark

RING = Path(__file__).resolve().parents[2] / "sumo_scenarios" / "ring"


def _waypoints(file: Path, end_x_m: float) -> None:
    file.write_text(f"x,y\n0,0\n2,0.5\n{end_x_m},1\n")


def test_a_changed_waypoint_file_reruns_exactly_its_episodes(tmp_path: Path) -> None:
    _waypoints(tmp_path / "a.csv", 4.0)
    _waypoints(tmp_path / "b.csv", 5.0)
    bench = write_benchmark(
        tmp_path,
        {
            "controllers": ["pure_pursuit", "stanley"],
            "scenarios": [
                {"type": "kinematic", "name": "a", "path": {"type": "waypoints", "file": "a.csv"}},
                {"type": "kinematic", "name": "b", "path": {"type": "waypoints", "file": "b.csv"}},
                {"type": "kinematic", "name": "line", "path": {"type": "straight", "length_m": 4}},
            ],
            "seeds": [0, 1],
        },
    )
    out = tmp_path / "out"
    first = run_benchmark(load_benchmark(bench), out, InlineExecutor())
    assert first.ran == 12 and first.failed == 0

    _waypoints(tmp_path / "b.csv", 7.0)  # same name, new contents
    plan = load_benchmark(bench)
    second = run_benchmark(plan, out, InlineExecutor())
    assert (second.ran, second.reused, second.stale) == (4, 8, 4)
    rerun = {r["key"] for r in second.records} - {r["key"] for r in first.records}
    assert rerun == {e.key for e in plan.episodes if e.scenario_label == "b"}
    b_records = [r for r in second.records if r["scenario_label"] == "b"]
    traces = read_traces(out, [r["key"] for r in b_records])  # the reference paths they drove
    assert len(traces) == len(b_records) == 4
    assert all(trace["path_x_m"][-1] == 7.0 for trace in traces.values())  # the new file was used

    _waypoints(tmp_path / "b.csv", 5.0)  # the original contents: the first records again
    assert {e.key for e in load_benchmark(bench).episodes} == {r["key"] for r in first.records}


def test_sumo_keys_follow_the_network_and_routes_contents(tmp_path: Path) -> None:
    for name in ("ring.yaml", "ring.net.xml", "ring.rou.xml"):
        shutil.copy(RING / name, tmp_path / name)
    bench = write_benchmark(tmp_path, {"controllers": ["pure_pursuit"], "scenarios": ["ring.yaml"]})
    keys = [e.key for e in load_benchmark(bench).episodes]
    routes = tmp_path / "ring.rou.xml"
    routes.write_text(routes.read_text().replace("</routes>", "<!-- edited -->\n</routes>"))
    assert [e.key for e in load_benchmark(bench).episodes] != keys
    shutil.copy(RING / "ring.rou.xml", routes)
    assert [e.key for e in load_benchmark(bench).episodes] == keys


_JSON = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats(allow_nan=False) | st.text(),
    lambda inner: st.lists(inner, max_size=3) | st.dictionaries(st.text(), inner, max_size=3),
    max_leaves=12,
)


@given(
    controller=st.dictionaries(st.text(), _JSON, max_size=4),
    scenario=st.dictionaries(st.text(), _JSON, max_size=4),
    seed=st.integers(0, 2**32 - 1),
    files=st.none() | st.dictionaries(st.text(), st.text(), max_size=2),
)
def test_an_episode_key_hashes_its_whole_content(
    controller: dict, scenario: dict, seed: int, files: dict | None
) -> None:
    """The key made from a cell's text and the seed is the hash of the sorted JSON of the
    whole content, as results already on disk were keyed (a run resumes them)."""
    content = {"controller": controller, "scenario": scenario, "seed": seed}
    if files:
        content["files"] = files
    text = json.dumps(content, sort_keys=True, separators=(",", ":"))
    assert episode_key(controller, scenario, seed, files) == (
        hashlib.sha256(text.encode()).hexdigest()[:20]
    )


def test_every_planned_key_is_its_episodes_key(tmp_path: Path) -> None:
    bench = write_benchmark(
        tmp_path,
        {
            "controllers": ["pure_pursuit", {"type": "stanley", "target_speed_mps": 1.5}],
            "scenarios": ["s_curve", str(RING / "ring.yaml")],
            "seeds": [0, 3],
        },
    )
    specs = list(load_benchmark(bench).episodes)
    assert len(specs) == 8
    for spec in specs:
        assert spec.key == episode_key(spec.controller, spec.scenario, spec.seed, spec.files)
