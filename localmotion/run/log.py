"""The per-tick episode log and JSON-safe values: what the loop writes and the metrics read."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from itertools import chain
from pathlib import PurePath
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel

from localmotion.run.traffic import TRAFFIC_COLUMNS

# Per-tick log columns, in order. The row of tick k holds the state the controller saw at
# t_k and the command it returned; the runner's own progress gives cross-track and heading
# error, so every backend and controller is measured the same way.
LOG_COLUMNS: tuple[str, ...] = (
    "time_s",
    "x_m",
    "y_m",
    "yaw_rad",
    "speed_mps",
    "steer_rad",
    "yaw_rate_radps",
    "cmd_speed_mps",
    "cmd_curvature_1pm",
    "progress_m",
    "cross_track_m",
    "heading_error_rad",
    "closest_x_m",
    "closest_y_m",
    "lookahead_x_m",
    "lookahead_y_m",
    "lookahead_m",
    "compute_us",
    *TRAFFIC_COLUMNS,
)


# The columns every engine logs, those up to `compute_us`; the traffic columns after them are
# logged only for the ticks that had surroundings, and NaN for the others.
TABLE_ROWS = LOG_COLUMNS.index("compute_us") + 1


@dataclass
class EpisodeLog:
    """Per-tick log: a row of the first `TABLE_ROWS` of `LOG_COLUMNS` a tick, the
    `TRAFFIC_COLUMNS` of the ticks that had surroundings (`traffic`: tick -> values), and
    backend extras (e.g. SUMO's lane offset) in columns of their own. A row's heading error is
    not yet wrapped to [-π, π): `columns` wraps the whole column at once.

    `vehicle_kind` is the driven vehicle's `VehicleSpec.kind` ("unicycle" or "bicycle").
    """

    rows: list[tuple[float, ...]] = field(default_factory=list)
    traffic: dict[int, tuple[float, ...]] = field(default_factory=dict)
    extras: dict[str, list[float]] = field(default_factory=dict)
    events: list[tuple[float, str]] = field(default_factory=list)  # (time [s], event name)
    vehicle_kind: str = "bicycle"

    def columns(self) -> dict[str, np.ndarray]:
        """Every column as a float array (name -> values)."""
        flat = np.fromiter(chain.from_iterable(self.rows), float)  # faster than from tuples
        table = flat.reshape(-1, TABLE_ROWS)
        cols = {name: table[:, k] for k, name in enumerate(LOG_COLUMNS[:TABLE_ROWS])}
        cols["heading_error_rad"] = _wrapped(cols["heading_error_rad"])
        cols.update(_traffic_columns(self.traffic, len(table)))
        cols.update({name: np.asarray(values, dtype=float) for name, values in self.extras.items()})
        return cols


def _wrapped(angle_rad: np.ndarray) -> np.ndarray:
    """`localmotion.geometry.wrap_angle` on an array: to [-π, π)."""
    return np.mod(angle_rad + math.pi, 2.0 * math.pi) - math.pi


def _traffic_columns(traffic: dict[int, tuple[float, ...]], ticks: int) -> dict[str, np.ndarray]:
    """The `TRAFFIC_COLUMNS` over `ticks` ticks: the logged ticks' values, NaN elsewhere."""
    if not traffic:  # one read-only NaN column serves them all
        quiet = np.full(ticks, math.nan)
        quiet.setflags(write=False)
        return dict.fromkeys(TRAFFIC_COLUMNS, quiet)
    table = np.full((ticks, len(TRAFFIC_COLUMNS)), math.nan)
    table[list(traffic)] = list(traffic.values())
    return {name: table[:, k] for k, name in enumerate(TRAFFIC_COLUMNS)}


def json_safe(value: Any, non_finite: Literal["null", "text"] = "null") -> Any:
    """`value` as standard JSON values, through mappings and sequences: models dumped, keys and
    paths as strings; a NaN or infinite float becomes null (`"null"`: a metric that was not
    measured) or its text (`"text"`: "inf", which a pydantic float reads back — for configs)."""
    if isinstance(value, BaseModel):
        value = value.model_dump(mode="python")
    if isinstance(value, float) and not math.isfinite(value):
        return None if non_finite == "null" else str(value)
    if isinstance(value, dict):
        return {str(k): json_safe(v, non_finite) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [json_safe(v, non_finite) for v in value]
    if isinstance(value, PurePath):
        return str(value)
    return value


@dataclass
class TableLog(EpisodeLog):
    """An episode log the engine filled as tables: a row per column of `LOG_COLUMNS` up to
    `compute_us` (`table`), and one per `TRAFFIC_COLUMNS` (`traffic_table`, NaN at the ticks
    without surroundings; None: none at all, every traffic column NaN). `traffic_logged`:
    some tick had surroundings (as a non-empty `EpisodeLog.traffic`)."""

    table: np.ndarray = field(default_factory=lambda: np.empty((TABLE_ROWS, 0)))
    traffic_table: np.ndarray | None = None
    traffic_logged: bool = False

    def columns(self) -> dict[str, np.ndarray]:
        """Every column as a float array (name -> values)."""
        cols = dict(zip(LOG_COLUMNS, self.table, strict=False))
        if self.traffic_table is None:
            cols.update(_traffic_columns({}, self.table.shape[1]))
        else:
            cols.update(zip(TRAFFIC_COLUMNS, self.traffic_table, strict=True))
        return cols
