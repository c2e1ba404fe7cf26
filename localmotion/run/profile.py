"""What a controller costs a tick: `localmotion profile CONTROLLER`.

The run `localmotion run` would make (a scenario, default the lesson's 500-point sinusoid) is
run `repeats` times on the scalar loop; the figures are the fastest run's: the whole episode
per tick (the loop, the controller, the backend, the log and the metrics) in CPU time of this
process, steady on a shared machine where wall time is not, and the controller's `compute`
alone per tick, as the episode's log has it (`compute_us`, wall clock; its first tick
acquires the path with a whole-path search).
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass

from localmotion.errors import UsageError
from localmotion.plugins import make_backend
from localmotion.run.runs import PreparedRun


@dataclass(frozen=True, slots=True)
class TickCost:
    """A controller's cost per tick on one scenario, from the fastest of `repeats` runs."""

    controller: str
    scenario: str
    status: str  # how the episode ended
    ticks: int
    repeats: int
    episode_us: float  # the whole episode per tick [µs], CPU time
    compute_us: float  # the controller's `compute` per tick [µs], the log's mean, wall clock

    def as_dict(self) -> dict[str, object]:
        """The figures as a JSON-ready mapping."""
        return asdict(self)


def profile_run(run: PreparedRun, repeats: int = 5) -> TickCost:
    """The cost per tick of `run`'s controller, best of `repeats` runs of the episode."""
    if repeats < 1:
        raise UsageError(f"--repeats: {repeats}; give at least 1")
    best_s, best = float("inf"), None
    for _ in range(repeats):
        backend = make_backend(run.config.scenario.type)
        start_s = time.process_time()
        result = run.execute(backend)
        elapsed_s = time.process_time() - start_s
        if elapsed_s < best_s:
            best_s, best = elapsed_s, result
    assert best is not None
    ticks = int(best.metrics["ticks"])
    return TickCost(
        controller=run.config.controller.type,
        scenario=run.name,
        status=best.status.value,
        ticks=ticks,
        repeats=repeats,
        episode_us=best_s / max(ticks, 1) * 1e6,
        compute_us=float(best.metrics["mean_compute_us"]),
    )
