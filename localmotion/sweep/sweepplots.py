"""Metrics against the swept fields: one figure per field that varies in a benchmark (the
controllers' speed, or a scenario field such as `vehicle.actuators.steer_delay_s`), a line
plot per metric, controllers as series, each point the mean over seeds.

A field is read one at a time: the first scenario is the baseline, the speed is swept on it,
and each scenario field at the middle swept speed (see `swept_scenario_fields`)."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path as FilePath
from typing import Any

from localmotion.plugins import controllers
from localmotion.sweep.compare import flat_fields
from localmotion.sweep.spec import BenchmarkPlan
from localmotion.sweep.summary import Cell

LINE_METRICS = ("rms_cross_track_m", "max_cross_track_m", "rms_steer_rate_radps")
SPEED = "speed [m/s]"


def _number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def swept_scenario_fields(scenarios: Mapping[str, Mapping[str, Any]]) -> dict[str, dict[str, Any]]:
    """Scenario field -> {scenario label: value}: the first scenario is the baseline, and a
    scenario that differs from it in numbers only (a field left out counts as 0, the default
    of actuators and sensing) is a point of a sweep. Fields that differ together are one
    sweep, named by the first; scenarios that differ otherwise are no sweep."""
    flat = {
        label: {k: v for k, v in flat_fields(c).items() if k != "name"}
        for label, c in scenarios.items()
    }
    first = next(iter(flat))
    base = flat[first]
    swept: dict[tuple[str, ...], tuple[str, dict[str, Any]]] = {}
    for label, values in flat.items():
        names = sorted(set(values) | set(base))
        differ = tuple(n for n in names if values.get(n, 0.0) != base.get(n, 0.0))
        if label == first or not differ:
            continue
        if all(_number(values.get(n, 0.0)) and _number(base.get(n, 0.0)) for n in differ):
            name = differ[0]
            swept.setdefault(differ, (name, {first: base.get(name, 0.0)}))
            swept[differ][1][label] = values.get(name, 0.0)
    return dict(swept.values())


def held_speed(speeds: Mapping[tuple[str, str], float | None], first: str) -> float | None:
    """The middle speed when the controllers' speed is swept (one series at several speeds
    on the baseline scenario), else None."""
    on_first = sorted({s for (sc, _), s in speeds.items() if sc == first and s is not None})
    return on_first[len(on_first) // 2] if len(on_first) > 1 else None


def series_points(
    cells: Sequence[Cell],
    speeds: Mapping[tuple[str, str], float | None],
    series: Mapping[str, str],
    scenarios: Mapping[str, Mapping[str, Any]],
) -> dict[str, dict[str, list[tuple[float, Cell]]]]:
    """Swept field -> series -> [(x, cell)] sorted by x: the speed on the baseline scenario,
    and each scenario field at the middle swept speed (if the speed is swept)."""
    fields = swept_scenario_fields(scenarios)
    first = next(iter(scenarios))
    held = held_speed(speeds, first)
    out: dict[str, dict[str, list[tuple[float, Cell]]]] = {}

    def add(field: str, x: float, cell: Cell) -> None:
        out.setdefault(field, {}).setdefault(series[cell.controller], []).append((x, cell))

    for cell in cells:
        speed = speeds.get((cell.scenario, cell.controller))
        if held is not None and cell.scenario == first and speed is not None:
            add(SPEED, speed, cell)
        if held is None or speed == held:
            for name, values in fields.items():
                if cell.scenario in values:
                    add(name, float(values[cell.scenario]), cell)
    return {f: {s: sorted(p, key=lambda q: q[0]) for s, p in by.items()} for f, by in out.items()}


def plot_swept_fields(
    plan: BenchmarkPlan, cells: Sequence[Cell], folder: FilePath
) -> list[FilePath]:
    """The swept-field figures of a benchmark (none when nothing is swept)."""
    series = {}
    for c in plan.episodes.controllers:
        config = dict(c.json)
        config.pop(controllers().get(c.config.type).speed_field or "", None)
        series[c.label] = config.get("name") or config.get("type") or c.label
    scenarios = {s.label: s.json for s in plan.episodes.scenarios}
    speeds = plan.target_speeds()
    points = series_points(cells, speeds, series, scenarios)
    middle = held_speed(speeds, next(iter(scenarios)))
    held = "at the set speeds" if middle is None else f"at {middle:g} m/s"
    colours = {name: f"C{i % 10}" for i, name in enumerate(dict.fromkeys(series.values()))}
    return plot_swept(points, colours, held, folder)


def plot_swept(
    points: Mapping[str, Mapping[str, list[tuple[float, Cell]]]],
    colours: Mapping[str, str],
    held: str,
    folder: FilePath,
) -> list[FilePath]:
    """One PNG per swept field (`swept-<field>.png`): a panel per metric, a line per series
    (in `colours`' order and colours)."""
    from matplotlib.figure import Figure  # no pyplot: no GUI backend, no global figure state

    files = []
    for field, by_series in points.items():
        fig = Figure(figsize=(5 * len(LINE_METRICS), 4))
        axes = fig.subplots(1, len(LINE_METRICS))
        for ax, metric in zip(axes, LINE_METRICS, strict=True):
            ranges = []
            for name in [n for n in colours if n in by_series]:
                pts = by_series[name]
                ys = [c.stats[metric].mean if metric in c.stats else math.nan for _, c in pts]
                ax.plot([x for x, _ in pts], ys, "o-", color=colours[name], label=name)
                ranges += [y for y in ys if y > 0]
            if ranges and max(ranges) > 100 * min(ranges):  # a diverging series: log scale
                ax.set_yscale("log")
            ax.set_xlabel(field)
            ax.set_ylabel(metric)
            ax.grid(alpha=0.3)
        axes[0].legend(fontsize=8)
        note = "" if field == SPEED else f" ({held})"
        fig.suptitle(f"metrics against {field}{note}; mean over seeds")
        fig.tight_layout()
        file = folder / f"swept-{field.split(' ')[0].replace('.', '-')}.png"
        fig.savefig(file, dpi=90)
        files.append(file)
    return files
