"""Per controller x scenario statistics, accumulated one record at a time, and the ranking.

Tracking metrics are averaged over the episodes that produced metrics (every status but
'error'); the goal count covers every episode. Spread is the sample standard deviation (0 for
one episode). Memory grows with the number of cells, never with the number of episodes.

Ranking rule (per scenario):

1. Goal rate first: a controller that reached the goal in a smaller share of its episodes ranks
   below every controller with a larger share, whatever its accuracy. A controller that never
   reached the goal gets no rank.
2. Among equal goal rates, the Pareto fronts of (mean RMS cross-track error, mean RMS steering
   rate), compared at 3 significant digits: rank 1 is every controller
   that no other beats on both; take them away and the next
   front is rank 2, and so on. Controllers on one front share a rank; within it they are listed
   by the product error x rate (both count equally, whatever their units). Where a scenario has
   no steering angle (unicycle models), the RMS curvature rate stands in for the steering rate.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Iterable
from dataclasses import dataclass, field

from localmotion.sweep.episodes import Record

GOAL = "goal"
ERROR = "error"
MISSING = "–"  # how every table prints a value that does not apply (as `localmotion run`)


def format_value(value: float | None, digits: int = 4) -> str:
    """`value` with `digits` significant digits, in plain notation from 0.001 to 99999 (an
    exponent outside), or MISSING for None, NaN and inf: how every table prints a number."""
    if value is None or not math.isfinite(value):
        return MISSING
    if value == 0:
        return "0"
    magnitude = math.floor(math.log10(abs(value)))
    if magnitude < -3 or magnitude > 4:
        mantissa, exponent = f"{value:.{max(0, digits - 2)}e}".split("e")
        return f"{mantissa}e{int(exponent)}"
    return f"{value:.{max(0, digits - 1 - magnitude)}f}"


@dataclass(frozen=True)
class Column:
    """A summary column: its per-episode value, its header and which way is better."""

    name: str  # metric name (as in the records), used in CSV headers and `compare`
    title: str  # header with units
    lower_is_better: bool | None  # None: neither direction is better


COLUMNS: tuple[Column, ...] = (
    Column("rms_cross_track_m", "RMS cross-track [m]", True),
    Column("rms_steer_rate_radps", "steer rate [rad/s]", True),
    Column("steer_rate_reversals_per_s", "reversals [1/s]", True),
    Column("time_to_goal_s", "time to goal [s]", True),
    Column("max_cross_track_m", "max cross-track [m]", True),
    Column("rms_heading_error_rad", "RMS heading [rad]", True),
    Column("mean_speed_mps", "mean speed [m/s]", None),
    Column("completion", "completion", False),
    Column("rms_curvature_rate_1pms", "curv. rate [1/(m·s)]", True),
    Column("collisions", "collisions", True),
    Column("compute_us_per_tick", "compute [µs/tick]", True),
)
COLUMN_NAMES = tuple(column.name for column in COLUMNS)
# The metrics every table shows first, in this order (accuracy, smoothness, chatter, time).
MAIN_METRICS: tuple[str, ...] = (
    "rms_cross_track_m",
    "rms_steer_rate_radps",
    "steer_rate_reversals_per_s",
    "time_to_goal_s",
    "max_cross_track_m",
    "rms_heading_error_rad",
)
ERROR_METRIC = "rms_cross_track_m"
SMOOTHNESS_METRICS = ("rms_steer_rate_radps", "rms_curvature_rate_1pms")  # first that applies
RANK_DIGITS = 3  # significant digits the ranking compares: finer differences are not ranks


def episode_value(record: Record, column: str) -> float:
    """One episode's value of a summary column (NaN where it does not apply)."""
    metrics = record.get("metrics")
    if record["status"] == ERROR or not metrics:
        return math.nan
    if column == "compute_us_per_tick":
        value = (record.get("timing") or {}).get("mean_compute_us")
    elif column == "mean_speed_mps":
        distance, duration = metrics.get("distance_m"), metrics.get("duration_s")
        value = distance / duration if distance is not None and duration else None
    else:
        value = metrics.get(column)
    return math.nan if value is None else float(value)


@dataclass(frozen=True)
class Stat:
    """Mean and spread of a column over the seeds of one controller x scenario."""

    mean: float  # NaN when no episode has a value
    std: float
    count: int  # episodes with a value


@dataclass
class Running:
    """Welford's running mean and variance of the finite values added."""

    count: int = 0
    mean: float = 0.0
    m2: float = 0.0

    def add(self, value: float) -> None:
        """Add one value (NaN and inf are skipped)."""
        if not math.isfinite(value):
            return
        self.count += 1
        delta = value - self.mean
        self.mean += delta / self.count
        self.m2 += delta * (value - self.mean)

    def stat(self) -> Stat:
        """The mean and sample standard deviation so far."""
        if not self.count:
            return Stat(math.nan, math.nan, 0)
        std = math.sqrt(self.m2 / (self.count - 1)) if self.count > 1 else 0.0
        return Stat(self.mean, std, self.count)


@dataclass
class _Tally:
    """What a cell accumulates."""

    statuses: Counter[str] = field(default_factory=Counter)
    columns: dict[str, Running] = field(
        default_factory=lambda: {name: Running() for name in COLUMN_NAMES}
    )


@dataclass(frozen=True)
class Cell:
    """One controller on one scenario: statistics per column, outcomes, rank and best marks."""

    controller: str
    scenario: str
    statuses: dict[str, int]  # episodes per status
    stats: dict[str, Stat]
    best: frozenset[str]  # columns in which this controller is the best on this scenario
    rank: int | None  # 1 = best on this scenario; None: never reached the goal

    @property
    def episodes(self) -> int:
        """Episodes recorded."""
        return sum(self.statuses.values())

    @property
    def goals(self) -> int:
        """Episodes that reached the goal."""
        return self.statuses.get(GOAL, 0)

    @property
    def failed(self) -> int:
        """Episodes that did not reach the goal (time limit, collision, error, …)."""
        return self.episodes - self.goals

    @property
    def errors(self) -> int:
        """Episodes that raised (status 'error')."""
        return self.statuses.get(ERROR, 0)


class Summary:
    """Accumulates records into cells, one record at a time."""

    def __init__(self) -> None:
        self._tallies: dict[tuple[str, str], _Tally] = {}

    def add(self, record: Record) -> None:
        """Count one episode's record."""
        key = (str(record["scenario_label"]), str(record["controller_label"]))
        tally = self._tallies.get(key)
        if tally is None:
            tally = self._tallies[key] = _Tally()
        tally.statuses[str(record["status"])] += 1
        for name, running in tally.columns.items():
            running.add(episode_value(record, name))

    def cells(self, controllers: Iterable[str], scenarios: Iterable[str]) -> list[Cell]:
        """Ranked cells for every controller x scenario with records, grouped by scenario in
        `scenarios` order and listed best first."""
        order = list(controllers)
        cells: list[Cell] = []
        for scenario in scenarios:
            present = [c for c in order if (scenario, c) in self._tallies]
            stats = {
                c: {n: r.stat() for n, r in self._tallies[scenario, c].columns.items()}
                for c in present
            }
            statuses = {c: dict(self._tallies[scenario, c].statuses) for c in present}
            cells += _ranked(scenario, present, stats, statuses)
        return cells


def summarize(
    records: Iterable[Record], controllers: list[str], scenarios: list[str]
) -> list[Cell]:
    """Ranked cells of `records` (see `Summary.cells`)."""
    summary = Summary()
    for record in records:
        summary.add(record)
    return summary.cells(controllers, scenarios)


def smoothness_metric(stats: Iterable[dict[str, Stat]]) -> str:
    """The smoothness metric of a scenario: the first of SMOOTHNESS_METRICS every cell has."""
    rows = list(stats)
    for name in SMOOTHNESS_METRICS:
        if all(math.isfinite(row[name].mean) for row in rows):
            return name
    return SMOOTHNESS_METRICS[0]


def pareto_fronts(points: dict[str, tuple[float, float]]) -> dict[str, int]:
    """Front number (1 = not dominated) of each point, lower being better on both axes; a
    point with a NaN coordinate goes on a front after every finite one."""
    finite = {k: p for k, p in points.items() if all(math.isfinite(v) for v in p)}
    fronts: dict[str, int] = {}
    remaining = dict(finite)
    front = 0
    while remaining:
        front += 1
        layer = [
            k
            for k, (a, b) in remaining.items()
            if not any(
                x <= a and y <= b and (x < a or y < b) for j, (x, y) in remaining.items() if j != k
            )
        ]
        for k in layer:
            fronts[k] = front
            del remaining[k]
    for k in points:
        fronts.setdefault(k, front + 1)
    return fronts


def _shown(value: float) -> float:
    """`value` at RANK_DIGITS significant digits: differences below that are not ranks."""
    return float(f"{value:.{RANK_DIGITS}g}") if math.isfinite(value) else value


def _rank(
    present: list[str], stats: dict[str, dict[str, Stat]], statuses: dict[str, dict[str, int]]
) -> dict[str, int | None]:
    """Ranks per the module's rule."""
    smooth = smoothness_metric(stats[c] for c in present)

    def rate(c: str) -> float:
        return statuses[c].get(GOAL, 0) / sum(statuses[c].values())

    ranks: dict[str, int | None] = {c: None for c in present if rate(c) == 0}
    next_rank = 1
    for goal_rate in sorted({rate(c) for c in present if rate(c) > 0}, reverse=True):
        tier = [c for c in present if rate(c) == goal_rate]
        fronts = pareto_fronts(
            {c: (_shown(stats[c][ERROR_METRIC].mean), _shown(stats[c][smooth].mean)) for c in tier}
        )
        for c in tier:
            ranks[c] = next_rank + fronts[c] - 1
        next_rank += max(fronts.values())
    return ranks


def _best(present: list[str], stats: dict[str, dict[str, Stat]]) -> dict[str, set[str]]:
    best: dict[str, set[str]] = {c: set() for c in present}
    for column in COLUMNS:
        if column.lower_is_better is None:
            continue
        means = {c: stats[c][column.name].mean for c in present}
        finite = [m for m in means.values() if math.isfinite(m)]
        if len(finite) < 2 or min(finite) == max(finite):
            continue  # a tie across the board marks nobody
        target = min(finite) if column.lower_is_better else max(finite)
        for c, mean in means.items():
            if mean == target:
                best[c].add(column.name)
    return best


def _balance(stats: dict[str, Stat], smooth: str) -> float:
    """Error x smoothness: orders a Pareto front (scale-free: a change of units scales all)."""
    product = stats[ERROR_METRIC].mean * stats[smooth].mean
    return product if math.isfinite(product) else math.inf


def _ranked(
    scenario: str,
    present: list[str],
    stats: dict[str, dict[str, Stat]],
    statuses: dict[str, dict[str, int]],
) -> list[Cell]:
    ranks = _rank(present, stats, statuses)
    best = _best(present, stats)
    smooth = smoothness_metric(stats[c] for c in present)

    def order(c: str) -> tuple[float, float]:
        rank = ranks[c]
        if rank is None:
            completion = stats[c]["completion"].mean
            return math.inf, -completion if math.isfinite(completion) else 0.0
        return rank, _balance(stats[c], smooth)

    return [
        Cell(c, scenario, statuses[c], stats[c], frozenset(best[c]), ranks[c])
        for c in sorted(present, key=order)
    ]
