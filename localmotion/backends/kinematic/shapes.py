"""Built-in reference path shapes and waypoint files, each a pydantic model with `type`."""

from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path as FilePath
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationInfo, field_validator, model_validator

from localmotion.config.files import read_text
from localmotion.control.unions import tagged_union
from localmotion.errors import ConfigError, InputFileError
from localmotion.geometry import Path, PathError, near_reversals
from localmotion.geometry.cusps import MIN_REVERSAL_RAD
from localmotion.geometry.polyline import arclengths

SAMPLE_SPACING_M = 0.05  # spacing of generated arc/straight shapes [m]
MAX_PATH_POINTS = 1_000_000  # points a generated or read path may have
MAX_WAYPOINT_FILE_BYTES = 64 << 20  # largest waypoint file read [bytes] (64 MiB)


class _Shape(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    def build(self) -> Path:
        """The shape as a `Path`; a `ConfigError` (field `path`) if it makes no valid path."""
        try:
            points = self.waypoints()
            return Path(points, self.cusps_m(points))
        except PathError as exc:
            files = self.input_files()
            if files:
                raise InputFileError(files[0], str(exc)) from None
            raise ConfigError(f"path: {exc}") from None

    def for_episode(self, seed: int) -> _Shape:
        """The shape an episode with `seed` drives (only seeded shapes differ)."""
        return self

    def waypoints(self) -> np.ndarray:
        """The shape's waypoints (N x 2) [m]."""
        raise NotImplementedError

    def cusps_m(self, waypoints_m: np.ndarray) -> list[float]:
        """Arclengths [m] where the shape declares that travel reverses: none, unless it says."""
        return []

    def input_files(self) -> tuple[FilePath, ...]:
        """The files the shape is read from."""
        return ()


def _sample_count(length_m: float, spacing_m: float = SAMPLE_SPACING_M) -> int:
    """Samples of a piece of `length_m` at `spacing_m`, refused beyond MAX_PATH_POINTS."""
    count = max(1, math.ceil(length_m / spacing_m))
    if count > MAX_PATH_POINTS:
        raise ConfigError(
            f"path: {length_m:g} m sampled every {spacing_m:g} m is {count:,} points; at most "
            f"{MAX_PATH_POINTS:,} are allowed"
        )
    return count


class SinusoidPath(_Shape):
    """y = A·sin(k·x) sampled at evenly spaced x (the lesson's demo path)."""

    type: Literal["sinusoid"] = "sinusoid"
    amplitude_m: float = Field(1.8, description="A [m].")
    wavenumber_radpm: float = Field(0.22, description="k [rad/m].")
    length_x_m: float = Field(25.0, gt=0, description="x runs over [0, length_x_m] [m].")
    num_points: int = Field(500, ge=2, le=MAX_PATH_POINTS, description="Number of samples.")

    def waypoints(self) -> np.ndarray:
        xs = np.linspace(0.0, self.length_x_m, self.num_points)
        return np.column_stack([xs, self.amplitude_m * np.sin(self.wavenumber_radpm * xs)])


def arcs(pieces: list[tuple[float, float]], spacing_m: float = SAMPLE_SPACING_M) -> np.ndarray:
    """Waypoints of a chain of (length [m], curvature [1/m]) pieces from the origin along +x."""
    _sample_count(sum(length_m for length_m, _ in pieces), spacing_m)
    points = [(0.0, 0.0)]
    x, y, heading = 0.0, 0.0, 0.0
    for length_m, kappa in pieces:
        count = _sample_count(length_m, spacing_m)
        s = np.linspace(0.0, length_m, count + 1)[1:]
        if abs(kappa) < 1e-12:
            xs = x + s * math.cos(heading)
            ys = y + s * math.sin(heading)
        else:
            xs = x + (np.sin(heading + kappa * s) - math.sin(heading)) / kappa
            ys = y - (np.cos(heading + kappa * s) - math.cos(heading)) / kappa
        points.extend(zip(xs.tolist(), ys.tolist(), strict=True))
        x, y, heading = float(xs[-1]), float(ys[-1]), heading + kappa * length_m
    return np.asarray(points)


class StraightPath(_Shape):
    """A straight line along +x from the origin."""

    type: Literal["straight"] = "straight"
    length_m: float = Field(20.0, gt=0, description="Length [m].")

    def waypoints(self) -> np.ndarray:
        return arcs([(self.length_m, 0.0)])


class CirclePath(_Shape):
    """A full counter-clockwise circle starting at the origin heading +x."""

    type: Literal["circle"] = "circle"
    radius_m: float = Field(5.0, gt=0, description="Radius [m].")

    def waypoints(self) -> np.ndarray:
        return arcs([(2.0 * math.pi * self.radius_m, 1.0 / self.radius_m)])


class FigureEightPath(_Shape):
    """A lemniscate of Gerono: x = a·sin φ, y = (a/2)·sin 2φ; it crosses itself at the origin."""

    type: Literal["figure_eight"] = "figure_eight"
    half_width_m: float = Field(8.0, gt=0, description="a: half of the figure's width [m].")
    num_points: int = Field(800, ge=16, le=MAX_PATH_POINTS, description="Number of samples.")

    def waypoints(self) -> np.ndarray:
        phi = np.linspace(0.0, 2.0 * math.pi, self.num_points)
        a = self.half_width_m
        return np.column_stack([a * np.sin(phi), 0.5 * a * np.sin(2.0 * phi)])


class LaneChangePath(_Shape):
    """Straight, a smooth (cosine) lateral shift, straight again."""

    type: Literal["lane_change"] = "lane_change"
    offset_m: float = Field(3.5, description="Lateral shift, + to the left [m].")
    lead_m: float = Field(10.0, gt=0, description="Straight before the change [m].")
    change_m: float = Field(15.0, gt=0, description="Longitudinal length of the change [m].")
    tail_m: float = Field(15.0, gt=0, description="Straight after the change [m].")

    def waypoints(self) -> np.ndarray:
        total = self.lead_m + self.change_m + self.tail_m
        xs = np.linspace(0.0, total, _sample_count(total) + 1)
        phase = np.clip((xs - self.lead_m) / self.change_m, 0.0, 1.0)
        return np.column_stack([xs, 0.5 * self.offset_m * (1.0 - np.cos(math.pi * phase))])


class SCurvePath(_Shape):
    """Two opposite arcs: left then right, joined by short straights."""

    type: Literal["s_curve"] = "s_curve"
    radius_m: float = Field(4.0, gt=0, description="Arc radius [m].")
    angle_rad: float = Field(math.pi / 2, gt=0, le=math.pi, description="Angle of each arc [rad].")
    straight_m: float = Field(5.0, ge=0, description="Straights before, between, after [m].")

    def waypoints(self) -> np.ndarray:
        arc = self.radius_m * self.angle_rad
        k = 1.0 / self.radius_m
        return arcs(
            [
                (self.straight_m, 0.0),
                (arc, k),
                (self.straight_m, 0.0),
                (arc, -k),
                (self.straight_m, 0.0),
            ]
        )


class HairpinPath(_Shape):
    """Straight, a 180° left turn, straight back: two branches 2·radius apart."""

    type: Literal["hairpin"] = "hairpin"
    radius_m: float = Field(2.5, gt=0, description="Turn radius [m].")
    straight_m: float = Field(12.0, gt=0, description="Length of each straight [m].")

    def waypoints(self) -> np.ndarray:
        return arcs(
            [
                (self.straight_m, 0.0),
                (math.pi * self.radius_m, 1.0 / self.radius_m),
                (self.straight_m, 0.0),
            ]
        )


class ThreePointTurnPath(_Shape):
    """A three-point turn: forwards turning left, reverse turning right, forwards turning left.

    The vehicle ends facing back the way it came. The waypoints run in the direction of travel,
    so the path turns back on itself at two cusps (where the vehicle stops and changes gear).
    """

    type: Literal["three_point_turn"] = "three_point_turn"
    radius_m: float = Field(
        1.0,
        gt=0,
        description="Radius of the three turns [m]; the default bicycle (L = 0.33 m, δmax = 32°) "
        "turns down to 0.53 m.",
    )
    straight_m: float = Field(
        5.0, ge=0, description="Straight before the first and after the last turn [m]."
    )
    forward_turn_rad: float = Field(
        math.pi / 2,
        gt=0,
        lt=math.pi,
        description="Heading change of the first, forward turn [rad].",
    )
    reverse_turn_rad: float = Field(
        math.pi / 3, gt=0, lt=math.pi, description="Heading change while reversing [rad]."
    )

    @model_validator(mode="after")
    def _turns_leave_a_last_turn(self) -> ThreePointTurnPath:
        if self.forward_turn_rad + self.reverse_turn_rad >= math.pi:
            raise ValueError(
                f"forward_turn_rad + reverse_turn_rad ({self.forward_turn_rad} + "
                f"{self.reverse_turn_rad}) must be < pi to leave a last forward turn"
            )
        return self

    def waypoints(self) -> np.ndarray:
        return np.vstack([np.zeros((1, 2)), *self._legs()])

    def cusps_m(self, waypoints_m: np.ndarray) -> list[float]:
        """The two gear changes: where the first and the second leg end."""
        ends = np.cumsum([len(leg) for leg in self._legs()[:-1]])  # the start is point 0
        return arclengths(waypoints_m)[ends].tolist()

    def _legs(self) -> list[np.ndarray]:
        """The waypoints of the three legs (forwards, reverse, forwards), the start left out."""
        r, k = self.radius_m, 1.0 / self.radius_m
        last_turn = math.pi - self.forward_turn_rad - self.reverse_turn_rad
        # (direction, pieces of (length [m], vehicle curvature [1/m])) for each leg.
        legs = [
            (1.0, [(self.straight_m, 0.0), (r * self.forward_turn_rad, k)]),
            (-1.0, [(r * self.reverse_turn_rad, -k)]),
            (1.0, [(r * last_turn, k), (self.straight_m, 0.0)]),
        ]
        points: list[np.ndarray] = []
        start, yaw = np.zeros(2), 0.0  # where the leg starts [m], the vehicle's heading [rad]
        for direction, pieces in legs:
            # Reversing, the path's tangent is the heading flipped and its curvature negated.
            heading = yaw if direction > 0 else yaw + math.pi
            turned = [(length, direction * kappa) for length, kappa in pieces if length > 0]
            local = arcs(turned)[1:]
            c, s = math.cos(heading), math.sin(heading)
            points.append(start + local @ np.array([[c, s], [-s, c]]))
            start = points[-1][-1]
            yaw += sum(length * kappa for length, kappa in turned)  # tangent turns as yaw
        return points


class RandomPath(_Shape):
    """A random smooth path drawn from the episode's seed: its curvature is a smoothed random
    signal within ±max (`seed` fixes one path for every episode)."""

    type: Literal["random"] = "random"
    seed: int | None = Field(
        None,
        description="Random seed of the shape; null (the default): the episode's seed, so "
        "`--seed N` and a benchmark's seeds each draw another path.",
    )
    length_m: float = Field(60.0, gt=0, description="Length [m].")
    max_curvature_1pm: float = Field(0.3, gt=0, description="Largest |curvature| [1/m].")
    correlation_m: float = Field(6.0, gt=0, description="Length over which curvature varies [m].")

    def for_episode(self, seed: int) -> RandomPath:
        """This shape with the episode's seed, unless it fixes its own."""
        return self if self.seed is not None else self.model_copy(update={"seed": seed})

    def waypoints(self) -> np.ndarray:
        rng = np.random.default_rng(0 if self.seed is None else self.seed)
        count = _sample_count(self.length_m)
        noise = rng.standard_normal(count + 1)
        width = max(1, round(self.correlation_m / SAMPLE_SPACING_M))
        kernel = np.hanning(2 * width + 1)
        smooth = np.convolve(noise, kernel / kernel.sum(), mode="same")
        kappa = self.max_curvature_1pm * smooth / max(np.abs(smooth).max(), 1e-12)
        return arcs([(SAMPLE_SPACING_M, float(k)) for k in kappa[:count]])


class WaypointsPath(_Shape):
    """Waypoints given inline or read from a CSV (x,y columns) or JSON (list of [x, y]) file."""

    type: Literal["waypoints"] = "waypoints"
    points: list[tuple[float, float]] | None = Field(None, description="Inline waypoints [m].")
    file: FilePath | None = Field(
        None, description="CSV or JSON waypoint file; relative to the scenario file's folder."
    )

    @field_validator("file")
    @classmethod
    def _resolve(cls, value: FilePath | None, info: ValidationInfo) -> FilePath | None:
        if value is None:
            return None
        base = (info.context or {}).get("base_dir")
        path = value if value.is_absolute() or base is None else FilePath(base) / value
        if not path.is_file():
            raise ValueError(f"waypoint file '{value}' does not exist")
        if path.suffix.lower() not in {".csv", ".json"}:
            raise ValueError(f"waypoint file '{value}': expected a .csv or .json file")
        return path

    reverse: list[bool] | None = Field(
        None,
        description="Per waypoint, whether the vehicle reverses from it to the next (the last "
        "one's value is unused); travel changes gear where the value changes. Null: forwards "
        "all the way, however sharp a corner.",
    )
    detect_reversals_rad: float | None = Field(
        None,
        ge=MIN_REVERSAL_RAD,
        le=math.pi,
        description="Instead of `reverse`: reverse at every waypoint where the path turns back "
        f"by more than this, at least {MIN_REVERSAL_RAD:.4f} (135°) [rad]. Null: no detection.",
    )

    @model_validator(mode="after")
    def _one_source(self) -> WaypointsPath:
        if (self.points is None) == (self.file is None):
            raise ValueError("give exactly one of 'points' or 'file'")
        if self.reverse is not None and self.detect_reversals_rad is not None:
            raise ValueError("give at most one of 'reverse' or 'detect_reversals_rad'")
        if self.reverse is not None and self.points is not None:
            if len(self.reverse) != len(self.points):
                raise ValueError(
                    f"reverse: {len(self.reverse)} values for {len(self.points)} points; give "
                    "one per point"
                )
            if self.reverse[0]:
                raise ValueError("reverse: the path starts forwards; reverse[0] must be false")
        return self

    def waypoints(self) -> np.ndarray:
        if self.file is not None:
            return load_waypoints(self.file)
        return np.asarray(self.points, dtype=float)

    def cusps_m(self, waypoints_m: np.ndarray) -> list[float]:
        """Where the declared gear changes, or the near-reversals when detection is asked for."""
        if self.detect_reversals_rad is not None:
            return near_reversals(waypoints_m, self.detect_reversals_rad)
        if self.reverse is None:
            return []
        if len(self.reverse) != len(waypoints_m):
            raise ConfigError(
                f"path.reverse: {len(self.reverse)} values for {len(waypoints_m)} waypoints; "
                "give one per waypoint"
            )
        gear = np.asarray(self.reverse[:-1], dtype=bool)
        changes = np.flatnonzero(gear[1:] != gear[:-1]) + 1
        return arclengths(waypoints_m)[changes].tolist()

    def input_files(self) -> tuple[FilePath, ...]:
        """The waypoint file, if the points are read from one."""
        return () if self.file is None else (self.file,)


def load_waypoints(file: FilePath) -> np.ndarray:
    """(x, y) rows from a CSV (header optional; columns x,y or the first two) or a JSON file
    (a list of [x, y] pairs, or an object whose `waypoints` is one); errors name the file."""
    text = read_text(file, MAX_WAYPOINT_FILE_BYTES)
    rows = _json_rows(file, text) if file.suffix.lower() == ".json" else _csv_rows(file, text)
    if len(rows) > MAX_PATH_POINTS:
        raise InputFileError(file, f"{len(rows):,} waypoints; at most {MAX_PATH_POINTS:,}")
    return np.asarray(rows, dtype=float).reshape(-1, 2)


def _json_rows(file: FilePath, text: str) -> list[tuple[float, float]]:
    try:
        data: Any = json.loads(text)
    except json.JSONDecodeError as exc:
        raise InputFileError(file, f"not valid JSON: {exc}") from None
    except ValueError as exc:  # an integer of more digits than Python converts
        raise InputFileError(file, f"not usable JSON: {str(exc).split(';')[0]}") from None
    except RecursionError:
        raise InputFileError(file, "not usable JSON: nested too deeply") from None
    if isinstance(data, dict):
        if "waypoints" not in data:
            keys = ", ".join(map(str, data)) or "none"
            raise InputFileError(file, f"no 'waypoints' key (keys: {keys}); expected {_JSON_FORM}")
        data = data["waypoints"]
    if not isinstance(data, list) or not data:
        raise InputFileError(file, f"no waypoints; expected {_JSON_FORM}")
    rows = []
    for k, row in enumerate(data):
        if not (isinstance(row, list) and len(row) == 2 and all(map(_is_real, row))):
            raise InputFileError(file, f"waypoints[{k}]: {row!r} is not an [x, y] pair of numbers")
        rows.append((float(row[0]), float(row[1])))
    return rows


_JSON_FORM = 'a list of [x, y] pairs or {"waypoints": [[x, y], ...]}'


def _is_real(value: object) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def _csv_rows(file: FilePath, text: str) -> list[tuple[float, float]]:
    reader = csv.reader(io.StringIO(text, newline=""))
    try:
        lines = [
            (number, row)
            for number, row in enumerate(reader, start=1)
            if row and not row[0].lstrip().startswith("#")
        ]
    except csv.Error as exc:
        raise InputFileError(file, f"line {reader.line_num}: not CSV ({exc})") from None
    cols = (0, 1)
    if lines and not _is_number(lines[0][1][0]):
        cols = _header_columns(file, *lines[0])
        lines = lines[1:]
    if not lines:
        raise InputFileError(file, "no waypoints; expected rows of x,y numbers (header optional)")
    rows = []
    for number, row in lines:
        try:
            x, y = float(row[cols[0]]), float(row[cols[1]])
        except (IndexError, ValueError):
            raise InputFileError(
                file, f"line {number}: expected numeric x and y (got {','.join(row)!r})"
            ) from None
        if not (math.isfinite(x) and math.isfinite(y)):
            raise InputFileError(file, f"line {number}: x and y must be finite (got {x}, {y})")
        rows.append((x, y))
    return rows


def _header_columns(file: FilePath, number: int, header: list[str]) -> tuple[int, int]:
    """The x and y columns a header names: `x` and `y`, alone or with a unit (`x_m`,
    `x [m]`); an error for a header that names no such pair (its columns are not guessed)."""
    names = [name.strip().lower() for name in header]
    found = [
        next((k for k, n in enumerate(names) if n[:1] == axis and not n[1:2].isalnum()), -1)
        for axis in ("x", "y")
    ]
    if min(found) < 0:
        shown = ", ".join(name.strip() for name in header)
        raise InputFileError(
            file,
            f"line {number}: the header names no x and y columns (got {shown!r}); name them "
            "x and y, in metres, or leave the header out to use the first two columns",
        )
    return found[0], found[1]


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


GENERATED_SHAPES = (
    SinusoidPath,
    StraightPath,
    CirclePath,
    FigureEightPath,
    LaneChangePath,
    SCurvePath,
    HairpinPath,
    ThreePointTurnPath,
    RandomPath,
)
PathShape = tagged_union(*GENERATED_SHAPES, WaypointsPath, default="sinusoid")
SHAPE_NAMES: tuple[str, ...] = tuple(s.model_fields["type"].default for s in GENERATED_SHAPES)
