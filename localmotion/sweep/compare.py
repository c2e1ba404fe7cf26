"""Compare two benchmark result folders with statistics.

Episodes are paired by (scenario, controller, seed). For each controller x scenario and
metric the change is B − A: the mean of the paired differences (or, in a cell whose episodes
share no seed, the difference of the means). One method gives both the interval and the
test: Student's t on the paired differences (Welch's t for two independent samples). The
intervals are simultaneous at CONFIDENCE over every test made (Bonferroni), and a change is
significant exactly when its interval excludes 0 (Bonferroni-adjusted p < ALPHA).

A cell is not tested when a side has one episode ("1 seed") or when its values have no spread
(the same difference in every pair, or two constant samples: a t-test cannot tell such a
change from noise); its change is still shown, and a regression threshold still applies.

Both folders are read one record at a time: A's values are kept per episode, B's fold into
running means and variances per cell, so memory is linear in episodes and the statistics are
a handful of floats per cell. A folder written by a benchmark run that lists its planned
episodes (`benchmark.keys`) contributes only those, with their planned labels; records of an
earlier version of the benchmark file are left out (the report's rule).
"""

from __future__ import annotations

import hashlib
import json
import math
from array import array
from collections import defaultdict
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path as FilePath
from typing import Any, NamedTuple

import numpy as np

from localmotion.errors import InputFileError
from localmotion.sweep.episodes import Record
from localmotion.sweep.runner import KEYS_FILE, PLAN_FILE
from localmotion.sweep.store import RESULTS_FILE, iter_records
from localmotion.sweep.summary import COLUMNS, GOAL, MAIN_METRICS, Running, episode_value
from localmotion.sweep.tables import csv_text

# Per episode counts of what goes wrong in traffic (where the backend has traffic; hard brakes
# everywhere): a planner's change that brakes harder or runs a red shows here too.
TRAFFIC_EVENTS = ("collisions", "hard_brakes", "red_passes")
COMPARED: tuple[str, ...] = (
    "goal",
    *MAIN_METRICS,
    "rms_lateral_accel_mps2",
    "rms_lateral_jerk_mps3",
    "completion",
    *TRAFFIC_EVENTS,
)
ALPHA = 0.05  # family-wise error rate of the whole comparison (Bonferroni)
CONFIDENCE = 1 - ALPHA  # simultaneous coverage of all the intervals
OUTCOME_FIELDS = ("status", "error", "metrics", "events", "profile")  # what "changed" compares
# Which way is better per compared metric: True lower, False higher, None neither.
LOWER_IS_BETTER: dict[str, bool | None] = {
    "goal": False,
    **{c.name: c.lower_is_better for c in COLUMNS},
}
ONE_SEED = "1 seed: no test"
NO_SPREAD = "no spread: no test"
NO_CHANGE = "no change"
MISSING_FIELD = "(none)"  # how a setup difference shows a field one side lacks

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
    low: float  # simultaneous interval of `change` (NaN: not tested)
    high: float
    p_value: float  # two-sided t-test (NaN: not tested)
    p_adjusted: float  # Bonferroni over every test of the comparison
    pairs: int  # paired episodes used; 0: compared as independent samples
    untested: str = ""  # why there is no test (ONE_SEED, NO_SPREAD, NO_CHANGE), or ""

    @property
    def tested(self) -> bool:
        """Whether a test was run."""
        return math.isfinite(self.p_value)

    @property
    def significant(self) -> bool:
        """The interval excludes 0 (adjusted p < ALPHA)."""
        return self.tested and self.p_adjusted < ALPHA

    @property
    def percent(self) -> float:
        """The change in % of A's mean (±inf from a mean of 0, NaN for no change from 0)."""
        if self.mean_a != 0:
            return 100 * self.change / abs(self.mean_a)
        return math.copysign(math.inf, self.change) if self.change else math.nan

    @property
    def worse(self) -> bool:
        """Whether B is worse than A on this metric (a metric with no better side never is)."""
        lower = LOWER_IS_BETTER.get(self.metric)
        if lower is None or not self.change:
            return False
        return (self.change > 0) == lower

    @property
    def verdict(self) -> str:
        """What the change amounts to, in a few words."""
        if self.untested:
            return self.untested
        if not self.significant:
            return "not significant"
        if LOWER_IS_BETTER.get(self.metric) is None:
            return "changed"
        return "worse" if self.worse else "better"

    def regresses(self, threshold_pct: float) -> bool:
        """Worse by more than `threshold_pct` %, and either significantly so or untestable
        (one seed, or no spread) — a noisy change that is not significant is not one."""
        beyond = not abs(self.percent) <= threshold_pct  # NaN percent only for no change
        untestable = self.untested in (ONE_SEED, NO_SPREAD)
        return self.worse and beyond and (self.significant or untestable)

    def to_json(self) -> dict[str, Any]:
        """The change as a JSON object (None for NaN)."""
        values = {
            "scenario": self.scenario,
            "controller": self.controller,
            "metric": self.metric,
            "mean_a": self.mean_a,
            "mean_b": self.mean_b,
            "change": self.change,
            "percent": self.percent,
            "low": self.low,
            "high": self.high,
            "p_value": self.p_value,
            "p_adjusted": self.p_adjusted,
            "pairs": self.pairs,
            "verdict": self.verdict,
        }
        return {
            k: None if isinstance(v, float) and not math.isfinite(v) else v
            for k, v in values.items()
        }


@dataclass(frozen=True)
class Unmatched:
    """The episodes of one folder that the other lacks."""

    count: int
    seeds: frozenset[int]


class StatusChange(NamedTuple):
    """A paired episode whose status differs: in A it ended `a`, in B `b`."""

    scenario: str
    controller: str
    seed: int
    a: str
    b: str


@dataclass(frozen=True)
class Comparison:
    """What changed from folder A to folder B."""

    changes: list[Change]  # every cell x metric with a value on both sides
    pairs: int  # episodes in both folders
    changed_episodes: int  # of those, the ones whose outcome differs
    status_changes: list[StatusChange]  # of those, the ones whose status differs, in B's order
    only_a: Unmatched
    only_b: Unmatched
    setup_differences: list[str] = field(default_factory=list)  # "where: field A → B"
    stale: tuple[int, int] = (0, 0)  # records left out of A and B (not of their benchmark)

    @property
    def significant(self) -> list[Change]:
        """The significant changes."""
        return [c for c in self.changes if c.significant]

    @property
    def tests(self) -> int:
        """How many changes were tested."""
        return sum(c.tested for c in self.changes)

    @property
    def identical(self) -> bool:
        """Every episode of A is in B with the same outcome, and B has no other."""
        return bool(self.pairs) and not (
            self.changed_episodes or self.only_a.count or self.only_b.count
        )


def _digest(record: Record) -> bytes:
    outcome = {k: record.get(k) for k in OUTCOME_FIELDS}
    return hashlib.sha1(json.dumps(outcome, sort_keys=True).encode()).digest()


def _values(record: Record) -> list[float]:
    """The episode's value of each COMPARED metric (NaN where it has none)."""
    return [
        float(record["status"] == GOAL) if m == "goal" else episode_value(record, m)
        for m in COMPARED
    ]


def _plan(folder: FilePath) -> dict[str, Any]:
    """The folder's `benchmark.json` ({} where there is none or it cannot be read)."""
    try:
        plan = json.loads((folder / PLAN_FILE).read_text())
    except (OSError, ValueError):
        return {}
    return plan if isinstance(plan, dict) else {}


def _planned(folder: FilePath, plan: dict[str, Any]) -> dict[str, Triple] | None:
    """Planned key -> the planned labels and seed, from `benchmark.keys` (plan order:
    scenario, controller, seed), or None if the folder does not list its episodes."""
    try:
        keys = (folder / (KEYS_FILE)).read_text().split()
        order = [
            (str(s["label"]), str(c["label"]), int(seed))
            for s in plan["scenarios"]
            for c in plan["controllers"]
            for seed in s["seeds"]
        ]
    except (OSError, ValueError, KeyError, TypeError):
        return None
    return dict(zip(keys, order, strict=False)) if len(keys) == len(order) else None


def _check(record: Record, file: FilePath) -> None:
    """A one-line error for a record without the fields `compare` reads."""
    for name, kind in (("scenario_label", str), ("controller_label", str), ("status", str)):
        if not isinstance(record.get(name), kind):
            raise InputFileError(file, f"record {record['key']!r} has no {name} (a string)")
    seed = record.get("seed")
    if not isinstance(seed, int) or isinstance(seed, bool):
        raise InputFileError(file, f"record {record['key']!r} has no seed (an integer)")


@dataclass
class _Side:
    """One folder's current records, one at a time: the first record of each episode."""

    folder: FilePath
    plan: dict[str, Any]
    stale: int = 0

    def records(self) -> Iterator[tuple[Triple, Record]]:
        """(planned triple, record) of each episode, first record only."""
        file = self.folder / RESULTS_FILE
        if not file.is_file():
            raise InputFileError(
                self.folder, f"no {RESULTS_FILE}; is it a benchmark output folder?"
            )
        planned = _planned(self.folder, self.plan)
        labels: dict[str, str] = {}  # one string object per label
        seen: set[Triple] = set()
        for record in iter_records(file):
            _check(record, file)
            if planned is None:
                scenario, controller = record["scenario_label"], record["controller_label"]
                triple = (str(scenario), str(controller), int(record["seed"]))
            elif (found := planned.get(str(record["key"]))) is not None:
                triple = found
            else:
                self.stale += 1
                continue
            if triple in seen:
                continue
            seen.add(triple)
            s, c = (labels.setdefault(t, t) for t in triple[:2])
            yield (s, c, triple[2]), record


@dataclass
class _Cell:
    """Running statistics of one controller x scenario: per metric over the pairs (A, B and
    their difference) and over A's and B's unpaired episodes (used where nothing pairs)."""

    paired: list[tuple[Running, Running, Running]] = field(
        default_factory=lambda: [(Running(), Running(), Running()) for _ in COMPARED]
    )
    a: list[Running] = field(default_factory=lambda: [Running() for _ in COMPARED])
    b: list[Running] = field(default_factory=lambda: [Running() for _ in COMPARED])
    pairs: int = 0

    def add_pair(self, a: Iterable[float], b: Iterable[float]) -> None:
        self.pairs += 1
        for (ra, rb, rd), x, y in zip(self.paired, a, b, strict=True):
            if math.isfinite(x) and math.isfinite(y):
                ra.add(x)
                rb.add(y)
                rd.add(y - x)


def _unmatched(triples: Iterable[Triple]) -> Unmatched:
    seeds = [seed for _, _, seed in triples]
    return Unmatched(len(seeds), frozenset(seeds))


@dataclass
class _Pass:
    """A's episodes held (values in one flat array, digests), B folded in as it is read."""

    rows: dict[Triple, int] = field(default_factory=dict)
    values: array[float] = field(default_factory=lambda: array("d"))
    digests: list[bytes] = field(default_factory=list)
    matched: bytearray = field(default_factory=bytearray)
    cells: dict[tuple[str, str], _Cell] = field(default_factory=lambda: defaultdict(_Cell))
    only_b: list[Triple] = field(default_factory=list)
    changed: int = 0
    statuses: list[str] = field(default_factory=list)
    status_changes: list[StatusChange] = field(default_factory=list)

    def hold(self, triple: Triple, record: Record) -> None:
        self.rows[triple] = len(self.digests)
        self.values.extend(_values(record))
        self.digests.append(_digest(record))
        self.statuses.append(str(record.get("status")))
        self.matched.append(0)

    def _row(self, index: int) -> array[float]:
        width = len(COMPARED)
        return self.values[index * width : (index + 1) * width]

    def fold(self, triple: Triple, record: Record) -> None:
        """Fold one of B's episodes in: into its pair's statistics, or (unpaired) into B's."""
        cell = self.cells[triple[:2]]
        b = _values(record)
        index = self.rows.get(triple)
        if index is None:
            self.only_b.append(triple)
            for running, value in zip(cell.b, b, strict=True):
                running.add(value)
            return
        self.matched[index] = 1
        self.changed += self.digests[index] != _digest(record)
        if (status := str(record.get("status"))) != self.statuses[index]:
            self.status_changes.append(StatusChange(*triple, self.statuses[index], status))
        cell.add_pair(self._row(index), b)

    def finish(self) -> Iterator[Triple]:
        """Fold A's unpaired episodes into A's statistics of cells without pairs (a cell
        with pairs is compared on them alone); yield A's episodes that B lacks."""
        for triple, index in self.rows.items():
            if self.matched[index]:
                continue
            cell = self.cells[triple[:2]]
            if not cell.pairs:
                for running, value in zip(cell.a, self._row(index), strict=True):
                    running.add(value)
            yield triple


@dataclass
class _Estimate:
    """What a t-test needs of one cell x metric (sizes, means, standard error)."""

    scenario: str
    controller: str
    metric: str
    mean_a: float
    mean_b: float
    change: float
    se: float  # standard error of `change` (0: no spread)
    df: float  # degrees of freedom (0: fewer than 2 values on a side, or no spread)
    smallest: int  # values on the smaller side (the pairs, where paired)
    pairs: int  # 0: two independent samples

    @property
    def untested(self) -> str:
        """Why no test can be made ("" if one can)."""
        if self.change == 0 and self.se == 0:
            return NO_CHANGE
        if self.smallest < 2:
            return ONE_SEED
        return NO_SPREAD if self.se == 0 else ""


def _estimate(where: tuple[str, str], k: int, cell: _Cell) -> _Estimate | None:
    """The change of metric `k` in `cell`: paired where episodes pair, else two samples
    (Welch–Satterthwaite degrees of freedom); None where a side has no value."""
    metric = COMPARED[k]
    if cell.pairs:
        ra, rb, rd = (r.stat() for r in cell.paired[k])
        if not rd.count:
            return None
        se = rd.std / math.sqrt(rd.count)
        return _Estimate(
            *where, metric, ra.mean, rb.mean, rd.mean, se, rd.count - 1, rd.count, rd.count
        )
    a, b = cell.a[k].stat(), cell.b[k].stat()
    if not a.count or not b.count:
        return None
    va, vb = a.std**2 / a.count, b.std**2 / b.count
    smallest = min(a.count, b.count)
    df = 0.0
    if smallest >= 2 and va + vb > 0:
        df = (va + vb) ** 2 / (va**2 / (a.count - 1) + vb**2 / (b.count - 1))
    se = math.sqrt(va + vb)
    return _Estimate(*where, metric, a.mean, b.mean, b.mean - a.mean, se, df, smallest, 0)


def _changes(estimates: list[_Estimate]) -> list[Change]:
    """The t-tests and simultaneous intervals of every testable estimate, in one batch."""
    from scipy import stats  # here, not at the top: it is a third of every command's start-up

    tested = [i for i, e in enumerate(estimates) if not e.untested]
    se = np.array([estimates[i].se for i in tested])
    df = np.array([estimates[i].df for i in tested])
    change = np.array([estimates[i].change for i in tested])
    p = 2 * stats.t.sf(np.abs(change) / se, df)
    half = stats.t.ppf(1 - ALPHA / (2 * max(1, len(tested))), df) * se
    adjusted = np.minimum(1.0, p * len(tested))
    found = {
        i: (change[j] - half[j], change[j] + half[j], p[j], adjusted[j])
        for j, i in enumerate(tested)
    }
    return [
        Change(
            e.scenario,
            e.controller,
            e.metric,
            e.mean_a,
            e.mean_b,
            e.change,
            *(float(v) for v in found.get(i, (math.nan,) * 4)),
            pairs=e.pairs,
            untested=e.untested,
        )
        for i, e in enumerate(estimates)
    ]


def flat_fields(value: Any, prefix: str = "") -> dict[str, Any]:
    """A nested mapping as {"a.b.c": leaf}."""
    if not isinstance(value, dict):
        return {prefix: value}
    flat: dict[str, Any] = {}
    for key, item in value.items():
        flat.update(flat_fields(item, f"{prefix}.{key}" if prefix else str(key)))
    return flat


def _setup(entry: dict[str, Any]) -> dict[str, Any]:
    """A plan entry's config fields and input files (by file name: the same files in
    another checkout are the same setup), flat."""
    files = entry.get("files") or {}
    named = {FilePath(str(name)).name: digest for name, digest in files.items()}
    return flat_fields({"": entry.get("config"), "files": named})


def _differences(kind: str, a: list[Any], b: list[Any]) -> Iterator[str]:
    """ "kind 'label': field A → B" for each entry of one label in both plans whose config
    (or input files) differs."""
    by_label = {str(entry.get("label")): entry for entry in b if isinstance(entry, dict)}
    for entry in a:
        other = by_label.get(str(entry.get("label"))) if isinstance(entry, dict) else None
        if other is None:
            continue
        left, right = _setup(entry), _setup(other)
        for name in sorted(set(left) | set(right)):
            if left.get(name) != right.get(name):
                shown = name.removeprefix(".")
                yield (
                    f"{kind} '{entry['label']}': {shown} "
                    f"{left.get(name, MISSING_FIELD)} → {right.get(name, MISSING_FIELD)}"
                )


def setup_differences(plan_a: dict[str, Any], plan_b: dict[str, Any]) -> list[str]:
    """The config fields (and input files) that differ between two `benchmark.json`s, for
    the scenarios and the controllers that have the same label in both."""
    return [
        *_differences("scenario", plan_a.get("scenarios", []), plan_b.get("scenarios", [])),
        *_differences("controller", plan_a.get("controllers", []), plan_b.get("controllers", [])),
    ]


def compare_folders(folder_a: FilePath, folder_b: FilePath) -> Comparison:
    """Compare the results in two folders."""
    a, b = _Side(folder_a, _plan(folder_a)), _Side(folder_b, _plan(folder_b))
    state = _Pass()
    for triple, record in a.records():
        state.hold(triple, record)
    for triple, record in b.records():
        state.fold(triple, record)
    only_a = _unmatched(state.finish())
    estimates = [
        estimate
        for where, cell in state.cells.items()
        for k in range(len(COMPARED))
        if (estimate := _estimate(where, k, cell)) is not None
    ]
    return Comparison(
        changes=_changes(estimates),
        pairs=len(state.rows) - only_a.count,
        changed_episodes=state.changed,
        status_changes=state.status_changes,
        only_a=only_a,
        only_b=_unmatched(state.only_b),
        setup_differences=setup_differences(a.plan, b.plan),
        stale=(a.stale, b.stale),
    )


def comparison_json(comparison: Comparison, regressions: list[Change]) -> str:
    """The comparison as a JSON document (the `--format json` output)."""
    document = {
        "method": f"paired (or Welch) t-tests; intervals simultaneous at {CONFIDENCE:.0%} over "
        f"the {comparison.tests} tests (Bonferroni); significant when the interval excludes 0",
        "pairs": comparison.pairs,
        "changed_episodes": comparison.changed_episodes,
        "status_changes": [c._asdict() for c in comparison.status_changes],
        "only_a": comparison.only_a.count,
        "only_b": comparison.only_b.count,
        "stale": list(comparison.stale),
        "setup_differences": comparison.setup_differences,
        "tests": comparison.tests,
        "identical": comparison.identical,
        "changes": [c.to_json() for c in comparison.changes],
        "regressions": [c.to_json() for c in regressions],
    }
    return json.dumps(document, indent=2, allow_nan=False) + "\n"


def comparison_csv(changes: list[Change]) -> str:
    """One row per change (the `--format json` fields), empty where a value does not apply;
    floats at full precision."""
    return csv_text([c.to_json() for c in changes], "\n")
