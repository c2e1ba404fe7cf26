"""Compare two benchmark result folders: metric deltas per controller x scenario, and the
episodes only one of them holds."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path as FilePath

from localmotion.config.loading import ConfigError
from localmotion.sweep.episodes import Record, compared_part
from localmotion.sweep.store import RESULTS_FILE, read_records
from localmotion.sweep.summary import COLUMN_NAMES, Stat, summarize


@dataclass(frozen=True)
class Delta:
    """One controller x scenario in both folders: column -> (mean in A, mean in B)."""

    controller: str
    scenario: str
    means: dict[str, tuple[float, float]]
    changed_episodes: int  # episodes in both whose records differ (timing aside)

    def change(self, column: str) -> float:
        """Mean in B minus mean in A (NaN when either is missing)."""
        a, b = self.means[column]
        return b - a if math.isfinite(a) and math.isfinite(b) else math.nan


@dataclass(frozen=True)
class Comparison:
    """What changed from folder A to folder B."""

    deltas: list[Delta]
    only_a: list[Record]
    only_b: list[Record]


def load_results(folder: FilePath) -> list[Record]:
    """The records in `folder/results.jsonl` (first record per key)."""
    file = folder / RESULTS_FILE
    if not file.is_file():
        raise ConfigError(f"{folder}: no {RESULTS_FILE}; is it a benchmark output folder?")
    by_key: dict[str, Record] = {}
    for record in read_records(file):
        by_key.setdefault(str(record["key"]), record)
    return list(by_key.values())


def _labels(records: list[Record], field: str) -> list[str]:
    return list(dict.fromkeys(str(r[field]) for r in records))


def compare_folders(folder_a: FilePath, folder_b: FilePath) -> Comparison:
    """Compare the results in two folders."""
    a, b = load_results(folder_a), load_results(folder_b)
    keys_a, keys_b = {r["key"] for r in a}, {r["key"] for r in b}
    controllers = _labels(a + b, "controller_label")
    scenarios = _labels(a + b, "scenario_label")
    cells_a = {(c.controller, c.scenario): c for c in summarize(a, controllers, scenarios)}
    cells_b = {(c.controller, c.scenario): c for c in summarize(b, controllers, scenarios)}
    b_by_key = {r["key"]: r for r in b}
    missing = Stat(math.nan, math.nan, 0)
    deltas = []
    for scenario in scenarios:
        for controller in controllers:
            cell_a = cells_a.get((controller, scenario))
            cell_b = cells_b.get((controller, scenario))
            if cell_a is None or cell_b is None:
                continue
            changed = sum(
                1
                for r in a
                if r["key"] in b_by_key
                and r["controller_label"] == controller
                and r["scenario_label"] == scenario
                and compared_part(r) != compared_part(b_by_key[r["key"]])
            )
            deltas.append(
                Delta(
                    controller,
                    scenario,
                    {
                        col: (
                            cell_a.stats.get(col, missing).mean,
                            cell_b.stats.get(col, missing).mean,
                        )
                        for col in COLUMN_NAMES
                    },
                    changed,
                )
            )
    return Comparison(
        deltas=deltas,
        only_a=[r for r in a if r["key"] not in keys_b],
        only_b=[r for r in b if r["key"] not in keys_a],
    )
