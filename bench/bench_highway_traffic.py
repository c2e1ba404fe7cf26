"""What reading the road's vehicles adds to a highway-env step, measured in the same process.

    python bench/bench_highway_traffic.py [--repeats 3] [--seed 0]

Each case is one episode of a scenario of examples/highway-traffic.yaml (pure_pursuit with
only its speed set: the scenario's `road_speed_mps`) with the traffic layer on. The time
inside `RoadPerception.read` (leader, crossing traffic, limits) is added up apart from the
rest of the backend's `step` (highway-env's simulation and the ego's actuation) over the very
same steps, so *added* = read / (step − read) compares like with like; the whole tick
(controller, law, log) is shown too. A second run of the same case with the layer off
(`driver.report_surroundings: false`) gives the plain step of that run (its own trajectory:
the blind ego collides sooner). CPU time of this process, best of `repeats`.
"""

from __future__ import annotations

import argparse
from typing import Any

from bench_highway import CLOCK
from highway_traffic import traffic_scenarios
from timing import TimedBackend

from localmotion.backends.highway import HighwayBackend, HighwayScenario
from localmotion.backends.highway import traffic as highway_traffic
from localmotion.plugins import controllers
from localmotion.run import run_episode


class ReadTimer:
    """Wraps `RoadPerception.read` in this process and keeps the CPU time of each call [s]."""

    def __init__(self) -> None:
        self.calls_s: list[float] = []
        read = highway_traffic.RoadPerception.read

        def timed(perception: Any, *args: Any) -> Any:
            start = CLOCK()
            try:
                return read(perception, *args)
            finally:
                self.calls_s.append(CLOCK() - start)

        highway_traffic.RoadPerception.read = timed  # type: ignore[method-assign]


def run(
    scenario: HighwayScenario, seed: int, see: bool, timer: ReadTimer
) -> dict[str, float | str]:
    """One episode: ticks, status and per-tick CPU times [µs]."""
    entry = controllers().get("pure_pursuit")
    config = entry.config.model_validate({"target_speed_mps": scenario.cruise_speed_mps()})
    driver = scenario.driver.model_copy(update={"report_surroundings": see})
    backend = TimedBackend(HighwayBackend(), CLOCK)
    timer.calls_s.clear()
    start = CLOCK()
    result = run_episode(
        backend, scenario.model_copy(update={"driver": driver}), entry.cls(config), seed
    )
    loop_s = CLOCK() - start - backend.reset_s - backend.close_s
    ticks = int(result.metrics["ticks"])
    steps = max(ticks - 1, 1)
    read_s = sum(timer.calls_s[1:])  # the first read is the reset's
    return {
        "ticks": ticks,
        "status": result.status.value,
        "tick_us": loop_s / ticks * 1e6,
        "step_us": (backend.step_s - read_s) / steps * 1e6,
        "read_us": read_s / steps * 1e6,
    }


def main(argv: list[str] | None = None) -> int:
    """Print one Markdown table row per environment."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3, help="runs per case (best is kept)")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    timer = ReadTimer()
    print(
        "| env | ticks | status | µs per step (simulation) | µs per read | added | "
        "µs per tick | layer off: ticks | status | µs per step |\n"
        "|---|---:|---|---:|---:|---:|---:|---:|---|---:|"
    )
    for label, scenario in traffic_scenarios().items():
        on = min(
            (run(scenario, args.seed, True, timer) for _ in range(args.repeats)),
            key=lambda r: r["tick_us"],
        )
        off = min(
            (run(scenario, args.seed, False, timer) for _ in range(args.repeats)),
            key=lambda r: r["tick_us"],
        )
        print(
            f"| {label} | {on['ticks']} | {on['status']} | {on['step_us']:,.0f} | "
            f"{on['read_us']:,.0f} | {on['read_us'] / on['step_us']:.0%} | "
            f"{on['tick_us']:,.0f} | {off['ticks']} | {off['status']} | {off['step_us']:,.0f} |",
            flush=True,
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
