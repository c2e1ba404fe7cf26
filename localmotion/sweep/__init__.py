"""Benchmarks: controllers x scenarios x seeds -> records, summary tables, plots and a report.

Names are imported on first use, so a worker process that only runs episodes does not pay
for the report and plotting modules.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from localmotion.sweep.compare import Change, Comparison, compare_folders
    from localmotion.sweep.episodes import EpisodeSpec, Record, compared_part, run_spec
    from localmotion.sweep.executors import (
        DaskExecutor,
        Executor,
        ExecutorError,
        InlineExecutor,
        ProcessExecutor,
        make_executor,
    )
    from localmotion.sweep.report import Report, write_report
    from localmotion.sweep.runner import BenchmarkRun, run_benchmark
    from localmotion.sweep.spec import (
        BenchmarkPlan,
        default_plan,
        load_benchmark,
        resolve_benchmark,
    )
    from localmotion.sweep.store import RESULTS_FILE, ResultStore, iter_records, read_records
    from localmotion.sweep.traces import TraceStore, read_traces

_MODULES = {
    "compare": ("Change", "Comparison", "compare_folders"),
    "episodes": ("EpisodeSpec", "Record", "compared_part", "run_spec"),
    "executors": (
        "DaskExecutor",
        "Executor",
        "ExecutorError",
        "InlineExecutor",
        "ProcessExecutor",
        "make_executor",
    ),
    "report": ("Report", "write_report"),
    "runner": ("BenchmarkRun", "run_benchmark"),
    "spec": ("BenchmarkPlan", "default_plan", "load_benchmark", "resolve_benchmark"),
    "store": ("RESULTS_FILE", "ResultStore", "iter_records", "read_records"),
    "traces": ("TraceStore", "read_traces"),
}
_WHERE = {name: module for module, names in _MODULES.items() for name in names}

__all__ = [
    "RESULTS_FILE",
    "BenchmarkPlan",
    "BenchmarkRun",
    "Change",
    "Comparison",
    "DaskExecutor",
    "EpisodeSpec",
    "Executor",
    "ExecutorError",
    "InlineExecutor",
    "ProcessExecutor",
    "Record",
    "Report",
    "ResultStore",
    "TraceStore",
    "compare_folders",
    "compared_part",
    "default_plan",
    "iter_records",
    "load_benchmark",
    "make_executor",
    "read_records",
    "read_traces",
    "resolve_benchmark",
    "run_benchmark",
    "run_spec",
    "write_report",
]


def __getattr__(name: str) -> Any:
    """Import the submodule that defines `name` on first access."""
    module = _WHERE.get(name)
    if module is None:
        raise AttributeError(f"module 'localmotion.sweep' has no attribute '{name}'")
    return getattr(importlib.import_module(f"localmotion.sweep.{module}"), name)
