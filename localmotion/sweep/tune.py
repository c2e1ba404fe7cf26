"""Tune a controller: an Optuna study (ask and tell) whose trials run on the benchmark executors.

Each batch of trials is asked from the study at once and all their episodes (trials x scenarios
x seeds) go to one executor run, so a process pool or a Dask cluster works on several trials
together. The study lives in `study.db` (Optuna's SQLite storage) in the output folder: every
told trial is committed, so a run that is killed loses at most the trials it had asked for, and
those are asked again, with the same parameters, when the same command runs again.
"""

from __future__ import annotations

import dataclasses
import json
import math
import warnings
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path as FilePath
from typing import TYPE_CHECKING, Any

from pydantic import BaseModel

from localmotion.config.loading import ConfigError as InvalidConfig
from localmotion.config.loading import validate_plugin_config
from localmotion.config.speeds import unset_speed_field
from localmotion.errors import ConfigError, UsageError, import_extra
from localmotion.hints import did_you_mean
from localmotion.plugins import controllers
from localmotion.run.output import make_folder
from localmotion.sweep.episodes import EpisodeSpec, Record
from localmotion.sweep.executors import Executor
from localmotion.sweep.matrix import EpisodeMatrix, PlannedController
from localmotion.sweep.store import lock_folder
from localmotion.sweep.tunespec import Dimension, TunePlan

if TYPE_CHECKING:
    import optuna

STUDY_FILE = "study.db"
PLAN_FILE = "tune.json"
LOCK_FILE = ".tune.lock"  # held while a run works on the folder, so two runs never share it
FINGERPRINT_ATTR = "localmotion_fingerprint"
BASELINE_ATTR = "localmotion_baseline"


def import_optuna() -> Any:
    """The optuna module, or a `MissingExtraError` naming the `tune` extra."""
    return import_extra("optuna", "localmotion tune", "tune")


@dataclass(frozen=True)
class TrialScore:
    """How one parameter set did over every episode of the plan."""

    value: float  # the objective's aggregate; the worst value when invalid or failed
    constraints: tuple[float, ...]  # one per constraint, Optuna's sense: <= 0 holds
    aggregates: dict[str, float] = field(default_factory=dict)  # by metric label
    failed_episodes: int = 0
    error: str | None = None  # why the parameter set was not run (an invalid config)

    @property
    def feasible(self) -> bool:
        """Whether the objective is finite and every constraint holds."""
        return math.isfinite(self.value) and all(c <= 0.0 for c in self.constraints)


def worst(plan: TunePlan) -> float:
    """The objective value of a trial that could not be scored."""
    return math.inf if plan.objective.direction == "minimize" else -math.inf


def _aggregate(values: Sequence[float], how: str) -> float:
    if how == "mean":
        return math.fsum(values) / len(values)
    return min(values) if how == "min" else max(values)


def _metric_values(records: Sequence[Record], metric: str) -> list[float] | None:
    """The metric of every record as floats (booleans as 0/1), or None if one lacks it."""
    values = []
    for record in records:
        value = (record.get("metrics") or {}).get(metric)
        if value is None:
            return None
        values.append(float(value))
    return values


def score(plan: TunePlan, records: Sequence[Record]) -> TrialScore:
    """The objective and constraint values of one trial's episode records."""
    objective = plan.objective
    aggregates: dict[str, float] = {}
    values = _metric_values(records, objective.metric)
    value = worst(plan) if values is None else _aggregate(values, objective.aggregate)
    aggregates[f"{objective.aggregate}({objective.metric})"] = value
    for scenario in dict.fromkeys(r["scenario_label"] for r in records):
        mine = [r for r in records if r["scenario_label"] == scenario]
        per = _metric_values(mine, objective.metric)
        aggregates[f"{objective.metric}[{scenario}]"] = (
            math.nan if per is None else _aggregate(per, objective.aggregate)
        )
    constraints = []
    for constraint in plan.constraints:
        values = _metric_values(records, constraint.metric)
        if values is None:
            aggregates[constraint.describe()] = math.nan
            constraints.append(math.inf)
            continue
        total = _aggregate(values, constraint.aggregate)
        aggregates[constraint.describe()] = total
        constraints.append(constraint.violation(total))
    failed = sum(1 for r in records if r["status"] == "error")
    return TrialScore(value, tuple(constraints), aggregates, failed)


def trial_specs(plan: TunePlan, config: BaseModel, label: str) -> list[EpisodeSpec]:
    """The plan's episodes with `config` in place of the defaults (at each scenario's cruise
    speed where neither the fixed values nor the trial set its speed)."""
    trial = PlannedController(label, config, unset_speed_field(config))
    return list(EpisodeMatrix((trial,), plan.episodes.scenarios))


def evaluate(
    plan: TunePlan, param_sets: Sequence[dict[str, Any]], executor: Executor
) -> list[TrialScore]:
    """Score each parameter set; all their episodes go to the executor in one run."""
    specs: list[list[EpisodeSpec]] = []
    errors: list[str | None] = []
    for index, params in enumerate(param_sets):
        try:
            config = validate_plugin_config(
                {**plan.controller, **params}, controllers(), "controller"
            )
            specs.append(trial_specs(plan, config, f"trial-{index}"))
            errors.append(None)
        except InvalidConfig as exc:
            specs.append([])
            errors.append(str(exc))
    episodes = [s for group in specs for s in group]
    records = {str(r["key"]): r for r in executor.run(episodes, 0)}  # no traces
    scores = []
    for group, error in zip(specs, errors, strict=True):
        if error is not None:
            violated = tuple(math.inf for _ in plan.constraints)
            scores.append(TrialScore(worst(plan), violated, error=error))
        else:
            scores.append(score(plan, [records[s.key] for s in group]))
    return scores


def check_metrics(plan: TunePlan, baseline: Sequence[Record]) -> None:
    """A `ConfigError` if the objective or a constraint names a metric the episodes lack."""
    known = sorted({name for r in baseline for name in (r.get("metrics") or {})})
    if not known:
        errors = "; ".join(sorted({str(r.get("error")) for r in baseline}))
        raise ConfigError(f"controller: the defaults' episodes all failed ({errors})")
    wanted = [("objective.metric", plan.objective.metric)] + [
        (f"constraints[{k}].metric", c.metric) for k, c in enumerate(plan.constraints)
    ]
    for loc, metric in wanted:
        if metric not in known:
            raise ConfigError(
                f"{loc}: '{metric}' is not an episode metric.{did_you_mean(metric, known)} "
                f"Metrics: {', '.join(known)}"
            )


def distributions(space: Sequence[Dimension]) -> dict[str, Any]:
    """Optuna distributions of the search space."""
    optuna = import_optuna()
    dists: dict[str, Any] = {}
    for dim in space:
        if dim.choices is not None:
            dists[dim.name] = optuna.distributions.CategoricalDistribution(dim.choices)
        elif dim.integer:
            dists[dim.name] = optuna.distributions.IntDistribution(
                int(dim.low), int(dim.high), log=dim.log
            )
        else:
            dists[dim.name] = optuna.distributions.FloatDistribution(dim.low, dim.high, log=dim.log)
    return dists


def _constraints_of(trial: optuna.trial.FrozenTrial) -> Sequence[float]:
    return trial.user_attrs["constraints"]


def _trial_constraints(optuna: Any) -> bool:
    """Whether trials carry their own constraints (Optuna >= 5); older samplers read them
    through a `constraints_func`."""
    return hasattr(optuna.trial.Trial, "set_constraint")


def _sampler(plan: TunePlan) -> Any:
    optuna = import_optuna()
    if plan.sampler == "random":
        return optuna.samplers.RandomSampler(seed=plan.sampler_seed)
    own = {} if _trial_constraints(optuna) else {"constraints_func": _constraints_of}
    with warnings.catch_warnings():  # these options are marked experimental in some versions
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        # The constant liar keeps the trials of one batch apart while none has been told.
        return optuna.samplers.TPESampler(seed=plan.sampler_seed, constant_liar=True, **own)


@contextmanager
def _locked(out_dir: FilePath) -> Iterator[None]:
    busy = UsageError(f"--out {out_dir}: another `localmotion tune` is working on this folder")
    lock = lock_folder(out_dir / LOCK_FILE, busy)
    try:
        yield
    finally:
        lock.release()


def open_study(plan: TunePlan, out_dir: FilePath) -> tuple[Any, bool]:
    """The plan's study in `out_dir/study.db` and whether it is new; a `UsageError` if the
    folder holds a study of another setup."""
    optuna = import_optuna()
    storage = f"sqlite:///{(out_dir / STUDY_FILE).resolve()}"
    study = optuna.create_study(
        storage=storage,
        study_name=plan.name,
        direction=plan.objective.direction,
        sampler=_sampler(plan),
        load_if_exists=True,
    )
    stored = study.user_attrs.get(FINGERPRINT_ATTR)
    if stored is None:
        study.set_user_attr(FINGERPRINT_ATTR, plan.fingerprint())
        return study, True
    if stored != plan.fingerprint():
        raise UsageError(
            f"--out {out_dir}: it holds a study of another setup (controller, space, objective, "
            "constraints, scenarios or seeds differ); choose another folder or delete "
            f"{out_dir / STUDY_FILE}"
        )
    return study, False


def requeue_interrupted(study: Any) -> int:
    """Ask again, with the same parameters, for the trials a killed run left running; returns
    how many. (Only one run works on a folder, so every running trial is left over.)"""
    optuna = import_optuna()
    running = study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.RUNNING,))
    for trial in running:
        study.enqueue_trial(trial.params, user_attrs={"rerun_of": trial.number})
        study.tell(trial.number, state=optuna.trial.TrialState.FAIL)
    return len(running)


def completed(study: Any) -> list[Any]:
    """The study's completed trials."""
    optuna = import_optuna()
    return study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.COMPLETE,))


def baseline_score(study: Any, plan: TunePlan, executor: Executor) -> TrialScore:
    """The defaults' score: stored in the study, or run (and checked) and stored."""
    stored = study.user_attrs.get(BASELINE_ATTR)
    if stored is not None:
        return TrialScore(
            stored["value"],
            tuple(stored["constraints"]),
            stored["aggregates"],
            stored["failed_episodes"],
        )
    records = list(executor.run(plan.episodes, 0))  # no traces
    by_key = {str(r["key"]): r for r in records}
    ordered = [by_key[spec.key] for spec in plan.episodes]
    check_metrics(plan, ordered)
    result = score(plan, ordered)
    study.set_user_attr(BASELINE_ATTR, json.loads(json.dumps(dataclasses.asdict(result))))
    return result


def default_values(plan: TunePlan) -> dict[str, Any]:
    """The defaults' values of the searched fields."""
    config = validate_plugin_config(plan.controller, controllers(), "controller")
    return {dim.name: getattr(config, dim.name) for dim in plan.space}


def default_params(plan: TunePlan) -> dict[str, Any] | None:
    """The defaults' values of the searched fields, or None if one lies outside the space."""
    values = default_values(plan)
    inside = all(dim.contains(values[dim.name]) for dim in plan.space)
    return values if inside else None


@dataclass(frozen=True)
class TuneProgress:
    """What a progress display is told after each trial."""

    done: int  # completed trials
    total: int  # the budget
    best: float | None  # best feasible objective so far


def feasible(trial: Any) -> bool:
    """Whether a trial's objective is finite and every constraint it recorded holds."""
    constraints = trial.user_attrs.get("constraints", (math.inf,))
    value = trial.value
    return value is not None and math.isfinite(value) and all(c <= 0.0 for c in constraints)


def best_trial(plan: TunePlan, trials: Sequence[Any]) -> Any | None:
    """The feasible completed trial with the best objective (the earliest among equals)."""
    sign = 1.0 if plan.objective.direction == "minimize" else -1.0
    return min(filter(feasible, trials), key=lambda t: (sign * t.value, t.number), default=None)


def _tell(study: Any, trial: Any, result: TrialScore) -> None:
    trial.set_user_attr("constraints", list(result.constraints))
    if _trial_constraints(import_optuna()):
        for index, value in enumerate(result.constraints):
            trial.set_constraint(str(index), value)
    trial.set_user_attr("aggregates", result.aggregates)
    trial.set_user_attr("failed_episodes", result.failed_episodes)
    if result.error is not None:
        trial.set_user_attr("error", result.error)
    study.tell(trial, result.value)


def optimise(
    study: Any,
    plan: TunePlan,
    executor: Executor,
    batch_size: int,
    on_trial: Callable[[TuneProgress], None] | None = None,
) -> None:
    """Ask, run and tell batches of trials until the plan's budget of completed trials."""
    space = distributions(plan.space)
    while (done := len(completed(study))) < plan.trials:
        asked = [study.ask(space) for _ in range(min(batch_size, plan.trials - done))]
        scores = evaluate(plan, [t.params for t in asked], executor)
        for trial, result in zip(asked, scores, strict=True):
            _tell(study, trial, result)
            if on_trial is not None:
                best = best_trial(plan, completed(study))
                on_trial(TuneProgress(len(completed(study)), plan.trials, best and best.value))


@dataclass(frozen=True)
class TuneRun:
    """A finished study: its trials, the defaults' score and the best feasible trial."""

    plan: TunePlan
    trials: tuple[Any, ...]  # completed Optuna trials (FrozenTrial), in order
    baseline: TrialScore
    best: Any | None  # the best feasible FrozenTrial
    rerun: int  # interrupted trials asked again


def run_tune(
    plan: TunePlan,
    out_dir: FilePath,
    executor: Executor,
    batch_size: int,
    on_start: Callable[[TuneProgress], None] | None = None,
    on_trial: Callable[[TuneProgress], None] | None = None,
) -> TuneRun:
    """Run (or resume) the plan's study in `out_dir` until `plan.trials` trials completed."""
    if batch_size < 1:
        raise UsageError(f"--batch must be at least 1 (got {batch_size})")
    make_folder(out_dir)
    with _locked(out_dir):
        study, new = open_study(plan, out_dir)
        (out_dir / PLAN_FILE).write_text(json.dumps(plan.to_json(), indent=2) + "\n")
        baseline = baseline_score(study, plan, executor)
        rerun = requeue_interrupted(study)
        if new and (defaults := default_params(plan)) is not None:
            study.enqueue_trial(defaults, user_attrs={"defaults": True})
        if on_start is not None:
            best = best_trial(plan, completed(study))
            on_start(TuneProgress(len(completed(study)), plan.trials, best and best.value))
        optimise(study, plan, executor, batch_size, on_trial)
        trials = tuple(sorted(completed(study), key=lambda t: t.number))
    return TuneRun(plan, trials, baseline, best_trial(plan, trials), rerun)
