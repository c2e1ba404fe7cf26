"""Per-step cost of the ego in SUMO: the controller driving it against SUMO's own driver.

    python bench/bench_sumo_step.py [--rounds 3] [--json FILE] [--against REV]

Four roads, each with the same route, departure and traffic for both drivers: the bundled ring
and grid (`sumo_scenarios/`), a 4×4 grid with a light at every junction (`netgenerate`, built
here in a temporary folder, `randomTrips.py` traffic), and Luxembourg City (the bundled
network, seed 0's route, its first 90 s). In one process, one episode after the other: the
controller driving the ego (`pure_pursuit` with the road settings; a step is the controller's
`compute` and the backend's `step`) and SUMO's own driver (`ego_driver: sumo`; a step is the
backend's `step`), SUMO's start and the ego's insertion excluded. Printed per road: µs per
step of each (wall clock, `time.perf_counter`: on this VM a CPU-time clock read is a 3 µs system
call, too dear per part and step), their ratio, the ratio to SUMO's `simulationStep` alone, each
part's share of the controller's step: the controller, `moveToXY` and `setPreviousSpeed`
(placing the ego and reporting its speed), the perception queries (leader, lights, right of
way, limits), `simulationStep`, and the rest (reading the ego back, its progress, lane offset
and events); and the CPU time (`time.process_time`) of the whole episode loop per step, the
runner's own work included, and its ratio. Timing the parts costs about 0.2 µs per part and
step.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import harness
from timing import TimedController

from localmotion.backends.sumo import SumoBackend, SumoScenario
from localmotion.config import load_run
from localmotion.config.loading import read_config_file
from localmotion.plugins import controllers
from localmotion.run import run_episode

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "sumo_scenarios"
ROAD_SETTINGS = {"lookahead_m": 2.5, "lookahead_gain_s": 0.35, "max_lookahead_m": 12.0}
PARTS = ("controller", "moveToXY", "perception", "simulationStep", "rest")
GRID = ["--grid", "--grid.number", "4", "--grid.length", "120", "--tls.guess", "true",
        "--tls.guess.threshold", "40", "--default.speed", "13.89", "--no-turnarounds", "true",
        "--default.junctions.radius", "6"]  # fmt: skip


class Clocked:
    """Adds up the wall time of calls to `call` [s]."""

    def __init__(self, call: Callable[..., Any]) -> None:
        self.call = call
        self.total_s = 0.0

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        start = time.perf_counter()
        try:
            return self.call(*args, **kwargs)
        finally:
            self.total_s += time.perf_counter() - start


class PartTimedBackend(SumoBackend):
    """The SUMO backend with its step and the step's parts clocked (after the reset)."""

    def reset(self, scenario: Any, seed: int) -> Any:
        start = time.process_time()
        obs = super().reset(scenario, seed)
        self.reset_cpu_s = time.process_time() - start
        ego, sim = self._ego, self.simulation
        assert ego is not None and self._perception is not None
        self.place = ego.place = Clocked(ego.place)
        self.report = ego.report_speed = Clocked(ego.report_speed)
        self.perceive = self._perception.read = Clocked(self._perception.read)  # type: ignore[method-assign]
        self.sumo_step = sim.simulationStep = Clocked(sim.simulationStep)
        self.step_s, self.steps = 0.0, 0
        return obs

    def step(self, command: Any) -> Any:
        start = time.perf_counter()
        try:
            return super().step(command)
        finally:
            self.step_s += time.perf_counter() - start
            self.steps += 1

    def close(self) -> None:
        if self._sim is not None and isinstance(self._sim.simulationStep, Clocked):
            self._sim.simulationStep = self._sim.simulationStep.call  # libsumo's own again
        super().close()


def _grid_files(folder: Path) -> tuple[Path, Path]:
    """The 4×4 signalised grid and its traffic, built in `folder`."""
    bin_dir, tools = _sumo_home() / "bin", _sumo_home() / "tools"
    net, trips, routes = folder / "grid.net.xml", folder / "grid.trips.xml", folder / "grid.rou.xml"
    subprocess.run([str(bin_dir / "netgenerate"), *GRID, "-o", str(net)], check=True,
                   capture_output=True)  # fmt: skip
    subprocess.run([sys.executable, str(tools / "randomTrips.py"), "-n", str(net), "-o",
                    str(trips), "-r", str(routes), "--seed", "5", "--period", "1.0", "--end",
                    "400"], check=True, capture_output=True)  # fmt: skip
    return net, routes


def _sumo_home() -> Path:
    import sumo  # the eclipse-sumo wheel, installed with libsumo

    return Path(sumo.SUMO_HOME)


def roads(folder: Path) -> dict[str, tuple[dict[str, Any], Path, int]]:
    """Road -> (run mapping, its base folder, seed)."""
    found = {}
    for name in ("ring", "grid"):
        file = SCENARIOS / name / f"{name}.yaml"
        found[name] = (read_config_file(file), file.parent, 0)
    net, routes = _grid_files(folder)
    drawn = {"min_length_m": 300.0, "max_length_m": 900.0}
    grid4 = {"type": "sumo", "net_file": str(net), "routes_files": [str(routes)],
             "random_route": drawn, "depart_time_s": 40, "time_limit_s": 120}  # fmt: skip
    found["4x4 signalised grid"] = ({"scenario": grid4}, folder, 9)
    city = SCENARIOS / "luxembourg" / "luxembourg.yaml"
    data = read_config_file(city)
    data["scenario"]["time_limit_s"] = 90
    found["luxembourg"] = (data, city.parent, 0)
    return found


def episode(data: dict[str, Any], base: Path, seed: int, driver: str) -> PartTimedBackend:
    """One episode of pure_pursuit (road settings) on the road, the ego driven by `driver`."""
    scenario = {**data["scenario"], "ego_driver": driver}
    run = load_run({"scenario": scenario}, base)
    assert isinstance(run.scenario, SumoScenario)
    entry = controllers().get("pure_pursuit")
    speed = run.scenario.for_episode(seed).cruise_speed_mps()
    controller = TimedController(entry.cls(entry.config(target_speed_mps=speed, **ROAD_SETTINGS)))
    backend = PartTimedBackend()
    start = time.process_time()
    run_episode(backend, run.scenario, controller, seed)
    backend.loop_cpu_s = time.process_time() - start - backend.reset_cpu_s  # type: ignore[attr-defined]
    backend.compute_s = controller.compute_s  # type: ignore[attr-defined]
    return backend


def figures(args: argparse.Namespace) -> harness.Figures:
    """One round: per road, µs per step with the controller and with SUMO's driver, the
    ratio, and the shares of the controller's step."""
    found: harness.Figures = {}
    with tempfile.TemporaryDirectory(prefix="bench-sumo-step-") as folder:
        for road, (data, base, seed) in roads(Path(folder)).items():
            ego = episode(data, base, seed, "controller")
            sumo = episode(data, base, seed, "sumo")
            ego_s = (ego.step_s + ego.compute_s) / ego.steps  # type: ignore[attr-defined]
            sumo_s = sumo.step_s / sumo.steps
            found[f"{road}: steps"] = ego.steps
            found[f"{road}: controller drives [µs/step]"] = ego_s * 1e6
            found[f"{road}: SUMO drives [µs/step]"] = sumo_s * 1e6
            found[f"{road}: ratio [x]"] = ego_s / sumo_s
            found[f"{road}: ratio to SUMO's simulationStep [x]"] = (
                ego_s * sumo.steps / sumo.sumo_step.total_s
            )
            ego_cpu, sumo_cpu = ego.loop_cpu_s / ego.steps, sumo.loop_cpu_s / sumo.steps  # type: ignore[attr-defined]
            found[f"{road}: CPU per loop step, controller [µs]"] = ego_cpu * 1e6
            found[f"{road}: CPU per loop step, SUMO [µs]"] = sumo_cpu * 1e6
            found[f"{road}: CPU ratio [x]"] = ego_cpu / sumo_cpu
            parts = {
                "controller": ego.compute_s,  # type: ignore[attr-defined]
                "moveToXY": ego.place.total_s + ego.report.total_s,
                "perception": ego.perceive.total_s,
                "simulationStep": ego.sumo_step.total_s,
            }
            parts["rest"] = ego_s * ego.steps - sum(parts.values())
            for part in PARTS:
                found[f"{road}: {part} [%]"] = 100.0 * parts[part] / (ego_s * ego.steps)
            found[f"{road}: SUMO drives, simulationStep [%]"] = (
                100.0 * sumo.sumo_step.total_s / sumo.step_s
            )
    return found


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    harness.main(parser, figures)
