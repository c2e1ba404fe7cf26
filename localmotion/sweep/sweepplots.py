"""Metrics against the swept fields: one figure per field that varies in a benchmark (the
controllers' speed, or a scenario field such as `vehicle.actuators.steer_delay_s`), a line
plot per metric, controllers as series, each point the mean over seeds.

A field is read one at a time: its points are the cells whose other swept fields are at their
baseline (the first scenario's value; for a scenario field, the middle swept speed)."""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path as FilePath
from typing import Any

from localmotion.plugins import controllers
from localmotion.sweep.spec import BenchmarkPlan
from localmotion.sweep.summary import Cell

LINE_METRICS = ("rms_cross_track_m", "max_cross_track_m", "rms_steer_rate_radps")
SPEED = "speed [m/s]"


def leaves(value: Any, prefix: str = "") -> Iterator[tuple[str, Any]]:
    """(dotted path, value) of every scalar in a JSON-like mapping."""
    if isinstance(value, Mapping):
        for key, item in value.items():
            yield from leaves(item, f"{prefix}{key}.")
    else:
        yield prefix.rstrip("."), value


def swept_scenario_fields(scenarios: Mapping[str, Mapping[str, Any]]) -> dict[str, dict[str, Any]]:
    """Scenario field -> {scenario label: value} for the numeric fields that vary (a field
    a scenario leaves out counts as 0, its default for actuators and sensing); of fields that
    vary in the same scenarios, the first by name stands for them all."""
    flat = {label: dict(leaves(config)) for label, config in scenarios.items()}
    names = sorted({name for values in flat.values() for name in values})
    first = next(iter(flat))
    swept: dict[tuple[str, ...], tuple[str, dict[str, Any]]] = {}
    for name in names:
        values = {label: flat[label].get(name, 0.0) for label in flat}
        numeric = all(
            isinstance(v, int | float) and not isinstance(v, bool) for v in values.values()
        )
        if numeric and len(set(values.values())) > 1:
            off = tuple(label for label, v in values.items() if v != values[first])
            swept.setdefault(off, (name, values))
    return dict(swept.values())


def series_points(
    cells: Sequence[Cell],
    speeds: Mapping[tuple[str, str], float | None],
    series: Mapping[str, str],
    scenarios: Mapping[str, Mapping[str, Any]],
) -> dict[str, dict[str, list[tuple[float, Cell]]]]:
    """Swept field -> series -> [(x, cell)] sorted by x, one field held at a time."""
    fields = swept_scenario_fields(scenarios)
    first = next(iter(scenarios))
    baseline = {name: values[first] for name, values in fields.items()}
    swept_speeds = sorted({s for s in speeds.values() if s is not None})
    middle = swept_speeds[len(swept_speeds) // 2] if len(swept_speeds) > 1 else None
    out: dict[str, dict[str, list[tuple[float, Cell]]]] = {}
    for cell in cells:
        speed = speeds.get((cell.scenario, cell.controller))
        off = {n for n, values in fields.items() if values[cell.scenario] != baseline[n]}
        if middle is not None and not off and speed is not None:
            out.setdefault(SPEED, {}).setdefault(series[cell.controller], []).append((speed, cell))
        if len(off) == 1 and (middle is None or speed == middle):
            (name,) = off
            x = float(fields[name][cell.scenario])
            out.setdefault(name, {}).setdefault(series[cell.controller], []).append((x, cell))
        if not off and (middle is None or speed == middle):
            for name in fields:
                x = float(baseline[name])
                out.setdefault(name, {}).setdefault(series[cell.controller], []).append((x, cell))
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
    swept = sorted({s for s in speeds.values() if s is not None})
    held = f"at {swept[len(swept) // 2]:g} m/s" if len(swept) > 1 else "at the set speed"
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
