"""Compare two benchmark result folders with statistics.

Episodes are paired by (scenario, controller, seed). For each controller x scenario and
metric the change is B − A: the mean of the paired differences, with a 95 % percentile
bootstrap confidence interval of that mean and a paired t-test. A cell whose episodes share
no seed is compared as two independent samples (difference of the means, two-sample
bootstrap, Welch's t-test). The p-values of all the cells and metrics are corrected together
(Holm), so "significant" means: unlikely under no change anywhere, at level ALPHA. Each
folder is read once, one record at a time; the cost is linear in the number of records.
"""

from __future__ import annotations

import hashlib
import json
import math
from collections import defaultdict
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path as FilePath

import numpy as np

from localmotion.errors import InputFileError
from localmotion.sweep.episodes import Record
from localmotion.sweep.store import RESULTS_FILE, iter_records
from localmotion.sweep.summary import GOAL, MAIN_METRICS, episode_value

COMPARED: tuple[str, ...] = ("goal", *MAIN_METRICS, "completion")
ALPHA = 0.05  # family-wise significance level (Holm)
CONFIDENCE = 0.95
RESAMPLES = 2000  # bootstrap resamples
BOOTSTRAP_SEED = 0  # the bootstrap is seeded: the same folders give the same intervals
OUTCOME_FIELDS = ("status", "error", "metrics", "events", "profile")  # what "changed" compares

Triple = tuple[str, str, int]  # (scenario, controller, seed)


@dataclass(frozen=True)
class Change:
    """One metric of one controller x scenario, from A to B."""

    scenario: str
    controller: str
    metric: str
    mean_a: float
    mean_b: float
    change: float  # B − A: mean paired difference (or difference of the means)
    low: float  # confidence interval of `change`
    high: float
    p_value: float  # NaN when not tested (fewer than 2 values on a side)
    p_holm: float  # Holm-corrected over every tested change
    pairs: int  # paired episodes used; 0: compared as independent samples

    @property
    def tested(self) -> bool:
        """Whether a test was run."""
        return math.isfinite(self.p_value)

    @property
    def significant(self) -> bool:
        """A change unlikely under no change at all (Holm-corrected p < ALPHA)."""
        return self.tested and self.p_holm < ALPHA


@dataclass(frozen=True)
class Unmatched:
    """The episodes of one folder that the other lacks."""

    count: int
    scenarios: frozenset[str]
    controllers: frozenset[str]
    seeds: frozenset[int]


@dataclass(frozen=True)
class Comparison:
    """What changed from folder A to folder B."""

    changes: list[Change]  # every cell x metric with a value on both sides
    pairs: int  # episodes in both folders
    changed_episodes: int  # of those, the ones whose outcome differs
    only_a: Unmatched
    only_b: Unmatched

    @property
    def significant(self) -> list[Change]:
        """The significant changes."""
        return [c for c in self.changes if c.significant]

    @property
    def tests(self) -> int:
        """How many changes were tested."""
        return sum(c.tested for c in self.changes)


@dataclass
class _Folder:
    values: dict[Triple, np.ndarray]  # per episode, one value per COMPARED metric
    digests: dict[Triple, str]  # per episode, a hash of its outcome


def _digest(record: Record) -> str:
    outcome = {k: record.get(k) for k in OUTCOME_FIELDS}
    return hashlib.sha1(json.dumps(outcome, sort_keys=True).encode()).hexdigest()


def _load(folder: FilePath) -> _Folder:
    """The episodes of `folder/results.jsonl` (the last record per triple: the newest run)."""
    file = folder / RESULTS_FILE
    if not file.is_file():
        raise InputFileError(folder, f"no {RESULTS_FILE}; is it a benchmark output folder?")
    loaded = _Folder({}, {})
    for record in iter_records(file):
        triple = (
            str(record["scenario_label"]),
            str(record["controller_label"]),
            int(record["seed"]),
        )
        loaded.values[triple] = np.array(
            [
                float(record["status"] == GOAL) if m == "goal" else episode_value(record, m)
                for m in COMPARED
            ]
        )
        loaded.digests[triple] = _digest(record)
    return loaded


def _unmatched(triples: Iterable[Triple]) -> Unmatched:
    found = list(triples)
    return Unmatched(
        len(found),
        frozenset(t[0] for t in found),
        frozenset(t[1] for t in found),
        frozenset(t[2] for t in found),
    )


@dataclass
class _Test:
    """One cell x metric waiting for its statistics."""

    scenario: str
    controller: str
    metric: str
    a: np.ndarray  # values in A (paired: aligned with b)
    b: np.ndarray
    paired: bool


def _cells(a: _Folder, b: _Folder) -> list[_Test]:
    """Per cell and metric, the paired values (or both samples where nothing pairs)."""
    groups: dict[tuple[str, str], tuple[list[Triple], list[Triple]]] = defaultdict(lambda: ([], []))
    for triple in a.values:
        groups[triple[:2]][0].append(triple)
    for triple in b.values:
        groups[triple[:2]][1].append(triple)
    tests: list[_Test] = []
    for (scenario, controller), (in_a, in_b) in groups.items():
        both = [t for t in in_a if t in b.values]
        va = np.array([a.values[t] for t in (both or in_a)]).reshape(-1, len(COMPARED))
        vb = np.array([b.values[t] for t in (both or in_b)]).reshape(-1, len(COMPARED))
        for k, metric in enumerate(COMPARED):
            x, y = va[:, k], vb[:, k]
            if both:
                ok = np.isfinite(x) & np.isfinite(y)
                x, y = x[ok], y[ok]
            else:
                x, y = x[np.isfinite(x)], y[np.isfinite(y)]
            if x.size and y.size:
                tests.append(_Test(scenario, controller, metric, x, y, bool(both)))
    return tests


def _statistics(tests: list[_Test]) -> list[tuple[float, float, float, float]]:
    """(change, interval low, interval high, p) per test, computed in batches of tests with
    the same sample sizes. Fewer than 2 values on a side: no interval, no test (NaN). A
    change without spread (every pair differs by the same amount, or both samples are
    constant) is exact: its interval is the change itself, p is 0 (or 1 for no change)."""
    rows = [
        [float(np.mean(t.b - t.a) if t.paired else np.mean(t.b) - np.mean(t.a))] + [math.nan] * 3
        for t in tests
    ]
    batches: dict[tuple[bool, int, int], list[int]] = defaultdict(list)
    for index, test in enumerate(tests):
        if test.a.size >= 2 and test.b.size >= 2:
            batches[test.paired, test.a.size, test.b.size].append(index)
    rng = np.random.default_rng(BOOTSTRAP_SEED)
    for (paired, _, _), members in batches.items():
        a = np.stack([tests[i].a for i in members])
        b = np.stack([tests[i].b for i in members])
        if paired:
            flat = np.all(b - a == (b - a)[:, :1], axis=1)
        else:
            flat = (np.ptp(a, axis=1) == 0) & (np.ptp(b, axis=1) == 0)
        for j in np.flatnonzero(flat):
            row = rows[members[j]]
            row[1:] = [row[0], row[0], 1.0 if row[0] == 0 else 0.0]
        spread = np.flatnonzero(~flat)
        if spread.size:
            low, high, p = _tested(a[spread], b[spread], paired, rng)
            for j, k in enumerate(spread):
                rows[members[k]][1:] = [float(low[j]), float(high[j]), float(p[j])]
    return [tuple(row) for row in rows]  # type: ignore[misc]


def _tested(
    a: np.ndarray, b: np.ndarray, paired: bool, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Bootstrap interval bounds and t-test p-values of rows of samples (one test per row)."""
    from scipy import stats  # here, not at the top: it is a third of every command's start-up

    common = {
        "axis": -1,
        "vectorized": True,
        "n_resamples": RESAMPLES,
        "confidence_level": CONFIDENCE,
        "method": "percentile",
        "random_state": rng,
    }
    if paired:
        result = stats.bootstrap((b - a,), np.mean, **common)
        p = stats.ttest_rel(b, a, axis=-1).pvalue
    else:
        result = stats.bootstrap((b, a), _difference_of_means, paired=False, **common)
        p = stats.ttest_ind(b, a, axis=-1, equal_var=False).pvalue
    interval = result.confidence_interval
    return np.atleast_1d(interval.low), np.atleast_1d(interval.high), np.atleast_1d(p)


def _difference_of_means(b: np.ndarray, a: np.ndarray, axis: int = -1) -> np.ndarray:
    return np.mean(b, axis=axis) - np.mean(a, axis=axis)


def holm(p_values: list[float]) -> list[float]:
    """Holm-corrected p-values (NaN stays NaN and does not count as a test)."""
    tested = sorted((p, i) for i, p in enumerate(p_values) if math.isfinite(p))
    adjusted = [math.nan] * len(p_values)
    running = 0.0
    for rank, (p, i) in enumerate(tested):
        running = max(running, min(1.0, (len(tested) - rank) * p))
        adjusted[i] = running
    return adjusted


def compare_folders(folder_a: FilePath, folder_b: FilePath) -> Comparison:
    """Compare the results in two folders."""
    a, b = _load(folder_a), _load(folder_b)
    tests = _cells(a, b)
    rows = _statistics(tests)
    adjusted = holm([row[3] for row in rows])
    changes = [
        Change(
            t.scenario,
            t.controller,
            t.metric,
            float(np.mean(t.a)),
            float(np.mean(t.b)),
            row[0],
            row[1],
            row[2],
            row[3],
            p,
            t.a.size if t.paired else 0,
        )
        for t, row, p in zip(tests, rows, adjusted, strict=True)
    ]
    both = [t for t in a.values if t in b.values]
    return Comparison(
        changes=changes,
        pairs=len(both),
        changed_episodes=sum(a.digests[t] != b.digests[t] for t in both),
        only_a=_unmatched(t for t in a.values if t not in b.values),
        only_b=_unmatched(t for t in b.values if t not in a.values),
    )
