"""Any size: a plan of up to MAX_EPISODES is streamed (each episode built when asked), and
the runner streams records to disk without holding them."""

from __future__ import annotations

import itertools
import json
import tracemalloc
from collections.abc import Iterable, Iterator
from pathlib import Path

import pytest

from localmotion.errors import ConfigError
from localmotion.sweep import load_benchmark, run_benchmark, run_spec
from localmotion.sweep import spec as benchmark_spec
from localmotion.sweep.episodes import EpisodeSpec, Record
from localmotion.sweep.ledger import Ledger
from localmotion.sweep.spec import MAX_CONTROLLERS
from localmotion.sweep.store import RESULTS_FILE

from .conftest import write_benchmark

LOOKAHEADS = [round(0.5 + 0.002 * k, 3) for k in range(1000)]


def _huge(folder: Path) -> Path:
    """1,000 lookaheads x 20 scenarios x 10 seeds = 200,000 episodes."""
    scenarios = [
        {
            "type": "kinematic",
            "name": f"arc_{k}",
            "time_limit_s": 3.0,
            "path": {"type": "circle", "radius_m": 4.0 + k},
        }
        for k in range(20)
    ]
    return write_benchmark(
        folder,
        {
            "name": "huge",
            "controllers": [{"type": "pure_pursuit", "lookahead_m": LOOKAHEADS}],
            "scenarios": scenarios,
            "seeds": list(range(10)),
        },
    )


@pytest.fixture(scope="module")
def huge(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return _huge(tmp_path_factory.mktemp("huge"))


def test_a_200000_episode_benchmark_is_accepted(huge: Path) -> None:
    tracemalloc.start()
    plan = load_benchmark(huge)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert len(plan.episodes) == 200_000
    assert len(plan.controllers) == 1000 and len(plan.scenarios) == 20
    assert peak < 40e6, peak  # bytes: the plan holds configs, not episodes
    last = plan.episodes[-1]
    assert (last.scenario_label, last.seed) == ("arc_19", 9)
    assert last.controller["lookahead_m"] == LOOKAHEADS[-1]
    index = plan.episodes.position("arc_7", "pure_pursuit(lookahead_m=1.2)", 4)
    assert index is not None
    spec = plan.episodes[index]
    assert (spec.scenario_label, spec.controller["lookahead_m"], spec.seed) == ("arc_7", 1.2, 4)
    assert json.loads(json.dumps(plan.to_json()))["episodes"] == 200_000


def _peak_iterating(plan_episodes: Iterable[EpisodeSpec], count: int) -> int:
    tracemalloc.start()
    keys = 0
    for spec in itertools.islice(plan_episodes, count):
        keys += len(spec.key)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert keys == 20 * count
    return peak


def test_the_plan_is_streamed(huge: Path) -> None:
    plan = load_benchmark(huge)
    small = _peak_iterating(plan.episodes, 2_000)
    large = _peak_iterating(plan.episodes, 20_000)
    assert large < small * 1.5 + 100_000, (small, large)  # flat, not 10x
    keys = [s.key for s in itertools.islice(plan.episodes, 20_000)]
    assert len(set(keys)) == len(keys)  # every episode is distinct


class _FirstOnly:
    """Runs the first `count` specs it is given with the real `run_spec`, then stops, as an
    interrupted run would (this test runs a slice of the plan)."""

    def __init__(self, count: int) -> None:
        self.count = count
        self.pulled = 0

    def connect(self) -> None:
        """Nothing to prepare."""

    def close(self) -> None:
        """Nothing to release."""

    def run(self, specs: Iterable[EpisodeSpec], trace_ticks: int | None) -> Iterator[Record]:
        for spec in itertools.islice(specs, self.count):
            self.pulled += 1
            yield run_spec(spec, trace_ticks)


def test_a_slice_of_the_200000_episode_plan_runs_and_resumes(huge: Path, tmp_path: Path) -> None:
    plan = load_benchmark(huge)
    out = tmp_path / "out"
    first = _FirstOnly(4)
    run = run_benchmark(plan, out, first, trace_ticks=0)
    assert first.pulled == 4 and run.ran == 4 and run.reused == 0
    assert len((out / RESULTS_FILE).read_bytes().splitlines()) == 4
    again = _FirstOnly(3)
    run = run_benchmark(plan, out, again, trace_ticks=0)
    assert run.reused == 4 and run.ran == 3
    ledger = Ledger(plan, out / RESULTS_FILE)
    assert ledger.recorded == 7 and bytes(ledger.done[:8]) == b"\x01" * 7 + b"\x00"
    assert [r["seed"] for r in run.iter_records()] == list(range(7))
    # the plan file describes the plan without listing its 200,000 episodes
    assert (out / "benchmark.json").stat().st_size < 1_000_000


def _grid_bomb(folder: Path) -> Path:
    """A 2 KB benchmark whose controller grid is 40^5 = 102,400,000 controllers."""
    values = [round(0.5 + 0.01 * k, 2) for k in range(40)]
    fields = ("lookahead_m", "lookahead_gain_s", "goal_decel_mps2", "max_lookahead_m")
    grid = {name: values for name in fields} | {"cusp_stop_speed_mps": values}
    return write_benchmark(
        folder, {"controllers": [{"type": "pure_pursuit", **grid}], "scenarios": ["lesson"]}
    )


def test_a_grid_is_counted_before_it_is_expanded_and_refused_above_the_limit(
    tmp_path: Path,
) -> None:
    bench = _grid_bomb(tmp_path)
    assert bench.stat().st_size < 2500
    tracemalloc.start()
    try:
        with pytest.raises(ConfigError) as error:
            load_benchmark(bench)
        _, peak_bytes = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert str(error.value) == (
        f"{bench}: controllers: 102,400,000 controllers is more than the limit of "
        f"{MAX_CONTROLLERS:,}; split the benchmark or use fewer grid values"
    )
    assert peak_bytes < 5_000_000  # nothing expanded


def test_a_plan_above_the_episode_limit_is_refused(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(benchmark_spec, "MAX_EPISODES", 199_999)
    with pytest.raises(ConfigError, match=r"controllers x scenarios x seeds: 200,000 episodes is"):
        load_benchmark(_huge(tmp_path))


def test_repeated_seeds_are_found_in_linear_time(tmp_path: Path) -> None:
    seeds = [*range(120_000), 7]
    bench = write_benchmark(tmp_path, {"controllers": ["pure_pursuit"], "scenarios": ["lesson"]})
    flow = json.dumps(seeds, separators=(",", ":"))  # a YAML flow list
    bench.write_text(bench.read_text() + f"seeds: {flow}\n")
    with pytest.raises(ConfigError, match=r"seeds: repeated value\(s\) 7$"):
        load_benchmark(bench)
