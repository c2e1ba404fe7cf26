"""One benchmark episode: its fully-resolved spec, its stable key, and the record it produces.

A record is a plain JSON object. Everything in it except `timing` (compute and wall times, the
worker's pid) depends only on the spec, so two runs of the same spec (on any executor) give
equal records once `timing` is dropped.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import subprocess
import sys
import time
from dataclasses import asdict, dataclass, field
from pathlib import PurePath
from typing import Any

import numpy as np
from pydantic import BaseModel

from localmotion.config.loading import load_run
from localmotion.interfaces import ScenarioConfig
from localmotion.plugins import backends, make_backend, make_controller
from localmotion.run.episode import EpisodeResult, run_episode
from localmotion.run.log import json_safe

Record = dict[str, Any]

TIMING_FIELDS = ("mean_compute_us", "p95_compute_us")  # metrics that depend on the machine
TRAJECTORY_POINTS = 300  # samples of the trajectory kept per record
PATH_POINTS = 400  # samples of the reference path kept per record


def config_json(value: Any) -> Any:
    """A config dump as JSON that validates back: ±inf/nan as strings, paths as strings."""
    if isinstance(value, BaseModel):
        value = value.model_dump(mode="python")
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    if isinstance(value, dict):
        return {str(k): config_json(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [config_json(v) for v in value]
    if isinstance(value, PurePath):
        return str(value)
    return value


def file_digests(scenario: ScenarioConfig) -> dict[str, str]:
    """SHA-256 of the contents of every file the scenario reads, by path."""
    digests = {}
    for file in scenario.input_files():
        digest = hashlib.sha256()
        with open(file, "rb") as handle:
            for block in iter(lambda: handle.read(1 << 20), b""):
                digest.update(block)
        digests[str(file)] = digest.hexdigest()
    return digests


def episode_key(
    controller: dict[str, Any],
    scenario: dict[str, Any],
    seed: int,
    files: dict[str, str] | None = None,
) -> str:
    """Stable id of an episode: a hash of the resolved controller, scenario and seed, and of
    the contents of the files the scenario reads (`files`: digest by path), so that an edited
    waypoint file or network gives new episodes."""
    content: dict[str, Any] = {"controller": controller, "scenario": scenario, "seed": seed}
    if files:
        content["files"] = files
    text = json.dumps(content, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:20]


@dataclass(frozen=True)
class EpisodeSpec:
    """Everything a worker needs to run one episode (picklable, JSON-able)."""

    key: str
    controller_label: str
    scenario_label: str
    seed: int
    backend: str
    controller: dict[str, Any]  # resolved controller config, `config_json` form
    scenario: dict[str, Any]  # resolved scenario config, `config_json` form
    files: dict[str, str] = field(default_factory=dict)  # SHA-256 of each input file, by path

    def to_json(self) -> dict[str, Any]:
        """The spec as a JSON object."""
        return asdict(self)


def compared_part(record: Record) -> Record:
    """The record without its machine-dependent `timing` field."""
    return {k: v for k, v in record.items() if k != "timing"}


def _floats(values: np.ndarray) -> list[float | None]:
    return [float(v) if math.isfinite(v) else None for v in values.tolist()]


def _decimate(count: int, keep: int) -> np.ndarray:
    """Indices of at most `keep` evenly spaced samples of `count`, first and last included."""
    if count <= keep:
        return np.arange(count)
    return np.unique(np.linspace(0, count - 1, keep).round().astype(int))


def outcome(result: EpisodeResult) -> Record:
    """A finished episode's part of its record (the spec's fields go beside it)."""
    cols = result.log.columns()
    ticks = _decimate(len(cols["time_s"]), TRAJECTORY_POINTS)
    points = result.path.points
    samples = _decimate(len(points), PATH_POINTS)
    metrics = {k: v for k, v in result.metrics.items() if k not in TIMING_FIELDS}
    return {
        "status": result.status.value,
        "error": result.error,
        "metrics": json_safe(metrics),
        "events": [[t, name] for t, name in result.log.events],
        "trajectory": {
            "x_m": _floats(cols["x_m"][ticks]),
            "y_m": _floats(cols["y_m"][ticks]),
            "s_m": _floats(cols["progress_m"][ticks]),
            "cross_track_m": _floats(cols["cross_track_m"][ticks]),
        },
        "path": {"x_m": _floats(points[samples, 0]), "y_m": _floats(points[samples, 1])},
        "timing": json_safe({k: result.metrics.get(k) for k in TIMING_FIELDS}),
    }


def _failed(message: str) -> Record:
    return {
        "status": "error",
        "error": message,
        "metrics": None,
        "events": [],
        "trajectory": None,
        "path": None,
        "timing": {},
    }


def run_here(spec: EpisodeSpec) -> Record:
    """Run the episode in this process; any failure becomes a record with status 'error'."""
    start_s = time.perf_counter()
    try:
        config = load_run(
            {"scenario": spec.scenario, "controller": spec.controller, "seed": spec.seed}
        )
        result = run_episode(
            make_backend(config.scenario.type),
            config.scenario,
            make_controller(config.controller),
            config.seed,
        )
        fields = outcome(result)
    except Exception as exc:  # setup failures are recorded like failures during the episode
        fields = _failed(f"{type(exc).__name__}: {exc}")
    fields["timing"]["wall_s"] = time.perf_counter() - start_s
    fields["timing"]["pid"] = os.getpid()
    return {**spec.to_json(), **fields}


def run_in_fresh_process(spec: EpisodeSpec) -> Record:
    """Run the episode in a new Python interpreter (`python -m localmotion.sweep.isolated`)."""
    start_s = time.perf_counter()
    done = subprocess.run(
        [sys.executable, "-m", "localmotion.sweep.isolated"],
        input=json.dumps(spec.to_json()),
        capture_output=True,
        text=True,
        check=False,
    )
    lines = done.stdout.strip().splitlines()
    if done.returncode == 0 and lines:
        try:
            return json.loads(lines[-1])
        except json.JSONDecodeError:
            pass
    stderr = done.stderr.strip().splitlines()
    detail = stderr[-1] if stderr else "no record on stdout"
    record = {**spec.to_json(), **_failed(f"worker process exited {done.returncode}: {detail}")}
    record["timing"]["wall_s"] = time.perf_counter() - start_s
    return record


def run_spec(spec: EpisodeSpec) -> Record:
    """Run one episode and return its record; the function every executor calls.

    The episodes of a backend that declares `runs_in_own_process` (libsumo keeps one
    simulation per process) each run in a fresh interpreter, whichever executor runs them.
    """
    registered = backends()
    if spec.backend in registered and registered.get(spec.backend).runs_in_own_process:
        return run_in_fresh_process(spec)
    return run_here(spec)
