"""What a tune run leaves in its folder: the trial table, the best config as a run file, a
benchmark file comparing it with the defaults, and the history and importance figures."""

from __future__ import annotations

import csv
import math
import warnings
from collections.abc import Sequence
from pathlib import Path as FilePath
from typing import Any

import yaml

from localmotion.sweep.tune import TuneRun, feasible, import_optuna
from localmotion.sweep.tunespec import Dimension

TRIALS_FILE = "trials.csv"
BEST_FILE = "best.yaml"
CHECK_FILE = "bench.yaml"
HISTORY_FILE = "history.png"
IMPORTANCE_FILE = "importance.png"


def write_trials(run: TuneRun, file: FilePath) -> FilePath:
    """One row per completed trial: parameters, objective, constraint aggregates, feasibility."""
    names = [dim.name for dim in run.plan.space]
    labels = list(dict.fromkeys(k for t in run.trials for k in t.user_attrs.get("aggregates", {})))
    with file.open("w", newline="") as handle:
        writer = csv.writer(handle)
        fixed = ("trial", "defaults", "feasible", "objective")
        writer.writerow([*fixed, *names, *labels, "failed_episodes", "error"])
        for trial in run.trials:
            aggregates = trial.user_attrs.get("aggregates", {})
            writer.writerow(
                [
                    trial.number,
                    bool(trial.user_attrs.get("defaults", False)),
                    feasible(trial),
                    trial.value,
                    *(trial.params.get(name) for name in names),
                    *(aggregates.get(label) for label in labels),
                    trial.user_attrs.get("failed_episodes", 0),
                    trial.user_attrs.get("error", ""),
                ]
            )
    return file


def _header(run: TuneRun, trial: Any) -> str:
    objective = run.plan.objective
    return (
        f"# localmotion tune {run.plan.name}: trial {trial.number} of {len(run.trials)}, "
        f"{objective.aggregate}({objective.metric}) = {trial.value:.6g} "
        f"(defaults: {run.baseline.value:.6g})\n"
    )


def write_best(run: TuneRun, trial: Any, out_dir: FilePath) -> dict[str, FilePath]:
    """`best.yaml` (a run file on the first scenario) and `bench.yaml` (defaults vs tuned on
    every scenario and seed)."""
    plan = run.plan
    first = plan.episodes[0]
    run_file = out_dir / BEST_FILE
    controller = {**plan.controller, **trial.params}  # the fixed values and the trial's
    body = {"scenario": first.scenario, "controller": controller, "seed": first.seed}
    run_file.write_text(
        _header(run, trial)
        + f"# localmotion run {run_file}   (scenario '{first.scenario_label}')\n"
        + yaml.safe_dump(body, sort_keys=False)
    )
    scenarios = {spec.scenario_label: spec.scenario for spec in plan.episodes}
    check = {
        "name": f"{plan.name}-check",
        "controllers": [
            {**plan.controller, "name": "defaults"},
            {**controller, "name": "tuned"},
        ],
        "scenarios": [{**data, "name": label} for label, data in scenarios.items()],
        "seeds": list(dict.fromkeys(spec.seed for spec in plan.episodes)),
    }
    check_file = out_dir / CHECK_FILE
    check_file.write_text(
        _header(run, trial)
        + f"# localmotion bench {check_file}\n"
        + yaml.safe_dump(check, sort_keys=False)
    )
    return {"best": run_file, "bench": check_file}


def plot_history(run: TuneRun, file: FilePath) -> FilePath:
    """Objective per trial (feasible in colour, infeasible in grey), the best so far, and the
    defaults' value."""
    from matplotlib.figure import Figure  # no pyplot; matplotlib loads only to draw

    objective = run.plan.objective
    sign = 1.0 if objective.direction == "minimize" else -1.0
    fig = Figure(figsize=(8, 4.5), layout="constrained")
    ax = fig.subplots()
    shown = [t for t in run.trials if math.isfinite(t.value)]
    good = [t for t in shown if feasible(t)]
    bad = [t for t in shown if not feasible(t)]
    numbers, values = [t.number for t in bad], [t.value for t in bad]
    ax.scatter(numbers, values, color="0.7", marker="x", label="constraint broken")
    numbers, values = [t.number for t in good], [t.value for t in good]
    ax.scatter(numbers, values, color="C0", s=18, label="feasible trial")
    best, steps = math.inf, []
    for trial in run.trials:
        if feasible(trial) and sign * trial.value < best:
            best = sign * trial.value
        steps.append(sign * best if math.isfinite(best) else math.nan)
    ax.step([t.number for t in run.trials], steps, where="post", color="C1", label="best so far")
    if math.isfinite(run.baseline.value):
        ax.axhline(run.baseline.value, color="k", ls="--", lw=1, label="defaults")
    values = [t.value for t in shown]
    if values and min(values) > 0 and max(values) > 10 * min(values):
        ax.set_yscale("log")
    ax.set_xlabel("trial")
    ax.set_ylabel(f"{objective.aggregate}({objective.metric})")
    ax.set_title(f"tune {run.plan.name}: {objective.direction} over {len(run.trials)} trials")
    ax.legend(loc="best", fontsize="small")
    fig.savefig(file, dpi=110)
    return file


def importances(run: TuneRun) -> dict[str, float] | None:
    """Each parameter's share of the objective's variation over the feasible trials
    (PED-ANOVA), or None when too few trials vary."""
    optuna = import_optuna()
    good = [t for t in run.trials if feasible(t)]
    if len(good) < 2 or not run.plan.space:
        return None
    scratch = optuna.create_study(direction=run.plan.objective.direction)
    scratch.add_trials(good)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        evaluator = optuna.importance.PedAnovaImportanceEvaluator()
        try:
            return optuna.importance.get_param_importances(scratch, evaluator=evaluator)
        except (ValueError, RuntimeError):
            return None


def plot_importance(run: TuneRun, shares: dict[str, float], file: FilePath) -> FilePath:
    """Horizontal bars of the parameter importances, largest on top."""
    from matplotlib.figure import Figure  # no pyplot; matplotlib loads only to draw

    names = list(shares)[::-1]
    fig = Figure(figsize=(7, 0.5 * len(names) + 1.5), layout="constrained")
    ax = fig.subplots()
    ax.barh(names, [shares[n] for n in names], color="C0")
    ax.set_xlabel("importance (share of the objective's variation, PED-ANOVA)")
    ax.set_title(f"tune {run.plan.name}: which parameters matter")
    ax.set_xlim(0, 1)
    fig.savefig(file, dpi=110)
    return file


def write_tune_report(run: TuneRun, out_dir: FilePath, plots: bool = True) -> dict[str, FilePath]:
    """Write every output file of a tune run; returns them by kind."""
    files = {"trials": write_trials(run, out_dir / TRIALS_FILE)}
    if run.best is not None:
        files.update(write_best(run, run.best, out_dir))
    if plots:
        files["history"] = plot_history(run, out_dir / HISTORY_FILE)
        shares = importances(run)
        if shares:
            files["importance"] = plot_importance(run, shares, out_dir / IMPORTANCE_FILE)
    return files


def improvement(run: TuneRun) -> float | None:
    """Relative gain of the best trial over the defaults (0.3 = 30 % better), if both exist."""
    if run.best is None or not math.isfinite(run.baseline.value) or run.baseline.value == 0:
        return None
    gain = (run.baseline.value - run.best.value) / abs(run.baseline.value)
    return gain if run.plan.objective.direction == "minimize" else -gain


def describe_space(space: Sequence[Dimension]) -> list[str]:
    """One line per searched field."""
    lines = []
    for dim in space:
        if dim.choices is not None:
            lines.append(f"{dim.name}: one of {', '.join(map(str, dim.choices))}")
        else:
            scale = ", log" if dim.log else ""
            lines.append(f"{dim.name}: [{dim.low:g}, {dim.high:g}]{scale}")
    return lines
