"""Each controller against SUMO's own driver (the `sumo_driver` entry of a benchmark): time to
goal as a ratio of the driver's, stops (standstills of at least a second: the `stops` metric),
red-light stops, hard brakes and collisions, side by side.

The figures are means over the episodes that produced metrics; the ratio is the controller's
mean time to goal over the driver's on the same scenario (the same routes, departures and
traffic, seed for seed).
"""

from __future__ import annotations

from collections import defaultdict

from localmotion.sweep.episodes import Record
from localmotion.sweep.matrix import SUMO_DRIVER
from localmotion.sweep.summary import GOAL, MISSING, Running, episode_value, format_value

METRICS = ("time_to_goal_s", "stops", "red_light_stops", "hard_brakes", "collisions")
HEADER = (
    "| scenario | controller | goal | time to goal [s] | ÷ SUMO's driver | stops "
    "| red-light stops | hard brakes | collisions |"
)


class BaselineTally:
    """Per (scenario, controller): goals, episodes and the running means of `METRICS`."""

    def __init__(self) -> None:
        self._goals: dict[tuple[str, str], list[int]] = defaultdict(lambda: [0, 0])
        self._means: dict[tuple[str, str], dict[str, Running]] = defaultdict(
            lambda: {name: Running() for name in METRICS}
        )

    def add(self, record: Record) -> None:
        """Count one episode's record."""
        cell = (record["scenario_label"], record["controller_label"])
        self._goals[cell][0] += record["status"] == GOAL
        self._goals[cell][1] += 1
        for name, running in self._means[cell].items():
            running.add(episode_value(record, name))

    def lines(self, controllers: tuple[str, ...], scenarios: tuple[str, ...]) -> list[str]:
        """The report's section, or nothing when the plan has no `sumo_driver`."""
        if SUMO_DRIVER not in controllers:
            return []
        rows = [row for s in scenarios for c in controllers if (row := self._row(s, c))]
        intro = (
            "Each controller beside SUMO's own driver on the same scenario; means over seeds, "
            f"{MISSING} where no episode gives a value. The ratio divides the mean times to goal."
        )
        return [
            "## Against SUMO's driver",
            "",
            intro,
            "",
            HEADER,
            "|---|---|---:" + "|---:" * (len(METRICS) + 1) + "|",
            *rows,
            "",
        ]

    def _row(self, scenario: str, controller: str) -> str:
        cell = (scenario, controller)
        if cell not in self._goals:
            return ""
        goals, episodes = self._goals[cell]
        means = {name: running.stat().mean for name, running in self._means[cell].items()}
        driver = self._means.get((scenario, SUMO_DRIVER))
        ratio = means["time_to_goal_s"] / driver["time_to_goal_s"].stat().mean if driver else None
        figures = [format_value(means[name], 3) for name in METRICS]
        return (
            f"| {scenario} | {controller} | {goals}/{episodes} | {figures[0]} | "
            f"{format_value(ratio, 3)} | {' | '.join(figures[1:])} |"
        )
