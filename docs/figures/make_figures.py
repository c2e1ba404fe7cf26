"""Regenerate the documentation's figures by running the real controllers.

    python docs/figures/make_figures.py               # writes docs/img/*.png
    python docs/figures/make_figures.py --out DIR     # writes them into DIR instead

Every curve comes from localmotion itself: the registered controller plugins on the kinematic
backend, through the same `run_episode` the CLI uses. The only thing computed here by hand is the
linearised solution the simulation is compared with.
"""

from __future__ import annotations

import argparse
import importlib.metadata
import json
import math
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path as FilePath

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from localmotion.backends.kinematic import KinematicBackend, KinematicScenario
from localmotion.backends.kinematic.backend import OffsetConfig
from localmotion.backends.kinematic.builtin import LESSON_SCENARIO
from localmotion.backends.kinematic.shapes import StraightPath
from localmotion.control import ControllerConfig, UnicycleConfig, VehicleState
from localmotion.geometry import Path, Pose2D
from localmotion.plugins import controllers, make_controller
from localmotion.run import run_episode

IMG_DIR = FilePath(__file__).resolve().parents[1] / "img"
DPI = 110

SPEED_MPS = 1.5  # the lesson's cruise speed [m/s]
LOOKAHEADS_M = (0.8, 1.5, 2.5, 3.5)  # from the lesson's L_min to its L_max [m]
INITIAL_OFFSET_M = 0.2  # starting cross-track error e_y(0), heading error 0 [m]


def fixed_lookahead(name: str, lookahead_m: float, speed_mps: float) -> ControllerConfig:
    """A pure-pursuit-family config with L_d held at `lookahead_m` (no speed schedule)."""
    config_cls = controllers().get(name).config
    return config_cls.model_validate(
        {
            "type": name,
            "target_speed_mps": speed_mps,
            "lookahead_m": lookahead_m,
            "max_lookahead_m": lookahead_m,
            "lookahead_gain_s": 0.0,
        }
    )


def linearised_cross_track(time_s: np.ndarray, speed_mps: float, lookahead_m: float) -> np.ndarray:
    """e_y(t)/e_y(0) solving ë + (2v/L)ė + (2v²/L²)e = 0 from rest (ė(0) = 0).

    The roots are (v/L)(-1 ± i), so with τ = v·t/L the solution is e^(-τ)(cos τ + sin τ).
    """
    tau = speed_mps * time_s / lookahead_m
    return np.exp(-tau) * (np.cos(tau) + np.sin(tau))


def straight_line_episode(lookahead_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Time [s] and cross-track error [m] of `pure_pursuit` recovering from a lateral offset."""
    scenario = KinematicScenario(
        path=StraightPath(length_m=60.0),
        vehicle=UnicycleConfig(max_speed_mps=SPEED_MPS),
        initial_offset=OffsetConfig(lateral_m=INITIAL_OFFSET_M),
        initial_speed_mps=SPEED_MPS,
        dt_s=0.005,
        time_limit_s=12.0,
    )
    controller = make_controller(fixed_lookahead("pure_pursuit", lookahead_m, SPEED_MPS))
    result = run_episode(KinematicBackend(), scenario, controller)
    cols = result.log.columns()
    return cols["time_s"], cols["cross_track_m"]


def figure_stability(file: FilePath) -> float:
    """Simulated vs linearised cross-track error for several L_d; returns the worst gap [m]."""
    fig, (ax_t, ax_tau) = plt.subplots(1, 2, figsize=(12, 4.6), layout="constrained")
    worst_gap = 0.0
    for k, lookahead_m in enumerate(LOOKAHEADS_M):
        time_s, error_m = straight_line_episode(lookahead_m)
        linear_m = INITIAL_OFFSET_M * linearised_cross_track(time_s, SPEED_MPS, lookahead_m)
        worst_gap = max(worst_gap, float(np.max(np.abs(error_m - linear_m))))
        colour = f"C{k}"
        label = f"$L_d$ = {lookahead_m} m"
        ax_t.plot(time_s, error_m, color=colour, lw=2, label=f"{label}, simulated")
        ax_t.plot(time_s, linear_m, color="k", lw=0.9, ls="--")
        tau = SPEED_MPS * time_s / lookahead_m
        ax_tau.plot(tau, error_m / INITIAL_OFFSET_M, color=colour, lw=2, label=label)
    ax_t.plot([], [], color="k", lw=0.9, ls="--", label="linearised solution")
    ax_t.set_xlabel("time t [s]")
    ax_t.set_ylabel("cross-track error $e_y$ [m]")
    ax_t.set_title(
        f"pure_pursuit, straight line, v = {SPEED_MPS} m/s, $e_y(0)$ = {INITIAL_OFFSET_M} m"
    )
    ax_t.legend(fontsize=8)
    tau = np.linspace(0.0, 8.0, 400)
    ax_tau.plot(
        tau,
        linearised_cross_track(tau, 1.0, 1.0),
        "k--",
        lw=1.2,
        label="$e^{-τ}(\\cos τ + \\sin τ)$",
    )
    ax_tau.axvline(math.pi, color="0.6", lw=0.8)
    ax_tau.annotate(
        "overshoot $e^{-π}$ ≈ 4.3 % at τ = π",
        xy=(math.pi, -math.exp(-math.pi)),
        xytext=(3.6, 0.35),
        arrowprops={"arrowstyle": "->", "color": "0.3"},
        fontsize=9,
    )
    ax_tau.set_xlim(0.0, 8.0)
    ax_tau.set_xlabel("normalised time τ = v·t / $L_d$")
    ax_tau.set_ylabel("$e_y / e_y(0)$")
    ax_tau.set_title("the same runs against τ: one curve, ζ = 1/√2 for every $L_d$")
    ax_tau.legend(fontsize=8)
    for ax in (ax_t, ax_tau):
        ax.axhline(0.0, color="0.5", lw=0.8)
        ax.grid(True, alpha=0.3)
    fig.savefig(file, dpi=DPI)
    plt.close(fig)
    return worst_gap


def arc_points(pose: Pose2D, curvature_1pm: float, length_m: float) -> np.ndarray:
    """Points of the arc of constant curvature leaving `pose` along its heading."""
    s = np.linspace(0.0, length_m, 100)
    if abs(curvature_1pm) < 1e-9:
        x_b, y_b = s, np.zeros_like(s)
    else:
        x_b = np.sin(curvature_1pm * s) / curvature_1pm
        y_b = (1.0 - np.cos(curvature_1pm * s)) / curvature_1pm
    return np.array([pose.to_world(float(a), float(b)) for a, b in zip(x_b, y_b, strict=True)])


def figure_lookahead_methods(file: FilePath) -> dict[str, float]:
    """Where `pure_pursuit` and `pure_pursuit_circle` aim from the same pose on a sparse path;
    returns each one's curvature command [1/m]."""
    path = Path([(0.0, 0.0), (4.0, 0.0), (7.0, 2.5), (8.0, 7.0)])
    pose = Pose2D(1.5, -2.6, 0.5)
    lookahead_m = 3.0
    state = VehicleState(pose, SPEED_MPS, 0.0)
    vehicle = KinematicBackend().vehicle
    curvatures: dict[str, float] = {}
    fig, ax = plt.subplots(figsize=(7, 6), layout="constrained")
    ax.plot(path.points[:, 0], path.points[:, 1], "o-", color="0.55", lw=3, label="waypoint path")
    circle = plt.Circle((pose.x_m, pose.y_m), lookahead_m, fill=False, color="0.4", ls=":")
    ax.add_patch(circle)
    for colour, name, label in (
        ("C0", "pure_pursuit", "arclength: p(s_c + L_d)"),
        ("C3", "pure_pursuit_circle", "circle intersection"),
    ):
        controller = make_controller(fixed_lookahead(name, lookahead_m, SPEED_MPS))
        controller.reset(path, vehicle)
        command = controller.compute(state)
        d = command.diagnostics
        curvatures[name] = command.curvature_1pm
        chord = math.hypot(d.lookahead_x_m - pose.x_m, d.lookahead_y_m - pose.y_m)
        arc = arc_points(pose, command.curvature_1pm, 1.15 * chord)
        ax.plot(arc[:, 0], arc[:, 1], color=colour, lw=1.5)
        ax.plot(
            d.lookahead_x_m,
            d.lookahead_y_m,
            "*",
            ms=15,
            color=colour,
            label=f"{name} ({label}), κ = {command.curvature_1pm:.3f} 1/m",
        )
        closest = (d.closest_x_m, d.closest_y_m)
    ax.plot(*closest, "s", color="k", ms=6, label="closest point (progress $s_c$)")
    ax.annotate(
        "",
        xy=pose.to_world(0.8, 0.0),
        xytext=(pose.x_m, pose.y_m),
        arrowprops={"arrowstyle": "-|>", "color": "k", "lw": 2},
    )
    ax.plot(pose.x_m, pose.y_m, "o", color="k", ms=7, label="vehicle and heading")
    ax.set_aspect("equal")
    ax.set_xlim(-2.5, 11.5)
    ax.set_ylim(-6.5, 7.5)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(f"Two lookahead points for the same pose, $L_d$ = {lookahead_m} m (dotted circle)")
    ax.legend(fontsize=8, loc="lower right")
    ax.grid(True, alpha=0.3)
    fig.savefig(file, dpi=DPI)
    plt.close(fig)
    return curvatures


STEER_RATE_LIMIT_RADPS = 0.8  # a slow steering actuator for the tuning figure [rad/s]
LOST_RMS_M = 0.5  # a settled RMS cross-track error above this has lost the path [m]


def figure_tuning(file: FilePath) -> dict[str, float]:
    """Accuracy and smoothness against a fixed L_d on the lesson scenario, with and without a
    steering-rate limit; returns settled RMS errors [m] and the longest failing L_d [m] (the
    path lost, or no goal)."""
    lookaheads = np.round(np.arange(0.3, 4.01, 0.1), 2)
    fig, (ax_err, ax_rate) = plt.subplots(1, 2, figsize=(12, 4.4), layout="constrained")
    numbers: dict[str, float] = {}
    for colour, rate_limit in (("C0", math.inf), ("C3", STEER_RATE_LIMIT_RADPS)):
        data = {**LESSON_SCENARIO, "vehicle": dict(LESSON_SCENARIO["vehicle"])}
        data["vehicle"]["max_steer_rate_radps"] = rate_limit
        scenario = KinematicScenario.model_validate(data)
        rms_error, rms_rate, failed = [], [], []
        for lookahead_m in lookaheads:
            config = fixed_lookahead("pure_pursuit", float(lookahead_m), SPEED_MPS)
            result = run_episode(KinematicBackend(), scenario, make_controller(config))
            cols = result.log.columns()
            settled = cols["progress_m"] > 5.0  # past the start-up transient from (-2, -2)
            rms_error.append(float(np.sqrt(np.mean(cols["cross_track_m"][settled] ** 2))))
            rms_rate.append(float(result.metrics["rms_curvature_rate_1pms"]))
            failed.append(result.metrics["status"] != "goal" or rms_error[-1] > LOST_RMS_M)
        label = (
            "ideal steering" if math.isinf(rate_limit) else f"steering rate ≤ {rate_limit} rad/s"
        )
        ax_err.plot(lookaheads, rms_error, "o-", ms=3, color=colour, label=label)
        ax_rate.plot(lookaheads, rms_rate, "o-", ms=3, color=colour, label=label)
        bad = np.asarray(failed)
        kind = "ideal" if math.isinf(rate_limit) else "rate_limited"
        for lookahead_m, error_m in zip(lookaheads, rms_error, strict=True):
            numbers[f"{kind}_rms_at_{lookahead_m:.1f}_m"] = error_m
        numbers[f"{kind}_longest_failing_m"] = float(lookaheads[bad].max()) if bad.any() else 0.0
        if bad.any():
            ax_err.plot(
                lookaheads[bad],
                np.asarray(rms_error)[bad],
                "x",
                ms=9,
                color="k",
                label=f"lost the path (RMS error above {LOST_RMS_M} m) or no goal",
            )
    ax_err.set_yscale("log")
    ax_err.set_ylabel("RMS cross-track error after the first 5 m [m]")
    ax_err.set_title("accuracy: a long lookahead cuts the curves")
    ax_rate.set_yscale("log")
    ax_rate.set_ylabel("RMS curvature rate, whole run [1/(m·s)]")
    ax_rate.set_title("smoothness: a short lookahead jerks the steering")
    for ax in (ax_err, ax_rate):
        ax.set_xlabel("lookahead distance $L_d$ [m] (fixed, v = 1.5 m/s)")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle("pure_pursuit on the lesson scenario (sinusoid, start at (-2, -2))")
    fig.savefig(file, dpi=DPI)
    plt.close(fig)
    return numbers


def builtin_controllers() -> list[str]:
    """Registered controllers that ship with localmotion (not third-party plugins)."""
    shipped = {
        ep.name
        for ep in importlib.metadata.entry_points(group="localmotion")
        if ep.dist is not None and ep.dist.name == "localmotion"
    }
    return [e.name for e in controllers() if e.plugin in shipped]


TURN_M = (12.0, 12.0 + math.pi * 2.5)  # arclength of the hairpin's turn [m]


def figure_controllers(file: FilePath) -> dict[str, float]:
    """Every built-in controller, with its defaults, on the same perturbed hairpin; returns each
    one's largest error to the inside (+) and outside (-) from the turn on [m]."""
    scenario = KinematicScenario.model_validate(
        {
            "path": {"type": "hairpin"},
            "initial_offset": {"lateral_m": -0.5, "yaw_rad": 0.2},
            "time_limit_s": 60.0,
        }
    )
    fig, (ax_xy, ax_err) = plt.subplots(
        1, 2, figsize=(12, 4.8), gridspec_kw={"width_ratios": [1.1, 1]}, layout="constrained"
    )
    path = None
    numbers: dict[str, float] = {}
    for k, name in enumerate(builtin_controllers()):
        config = controllers().get(name).config()
        result = run_episode(KinematicBackend(), scenario, make_controller(config))
        cols = result.log.columns()
        path = result.path
        after = cols["progress_m"] >= TURN_M[0] - 2.0
        numbers[f"{name}_inside_m"] = float(np.max(cols["cross_track_m"][after]))
        numbers[f"{name}_outside_m"] = float(np.min(cols["cross_track_m"][after]))
        numbers[f"{name}_reached_goal"] = float(result.metrics["status"] == "goal")
        rms = result.metrics["rms_cross_track_m"]
        label = f"{name} (RMS {rms:.3f} m, {result.metrics['status']})"
        style = {"color": f"C{k}", "lw": 1.6, "ls": ("-", "--", ":")[k % 3]}
        ax_xy.plot(cols["x_m"], cols["y_m"], **style)
        ax_err.plot(cols["progress_m"], cols["cross_track_m"], label=label, **style)
    assert path is not None
    ax_xy.plot(path.points[:, 0], path.points[:, 1], color="0.6", lw=5, zorder=0)
    ax_xy.set_xlim(7.0, 15.5)
    ax_xy.set_ylim(-1.0, 6.0)
    ax_xy.set_aspect("equal")
    ax_xy.set_xlabel("x [m]")
    ax_xy.set_ylabel("y [m]")
    ax_xy.set_title("the turn (grey: the path)")
    ax_xy.grid(True, alpha=0.3)
    ax_err.legend(fontsize=8, loc="lower right")
    ax_err.axhline(0.0, color="0.5", lw=0.8)
    ax_err.set_xlabel("arclength along path [m]")
    ax_err.set_ylabel("cross-track error [m] (+ left)")
    ax_err.set_title("cross-track error along the hairpin (turn from 12 m to 19.9 m)")
    fig.suptitle(
        "Built-in controllers with their defaults on the hairpin, starting 0.5 m right of the "
        "path, turned 0.2 rad"
    )
    ax_err.grid(True, alpha=0.3)
    fig.savefig(file, dpi=DPI)
    plt.close(fig)
    return numbers


def figure_first_run(file: FilePath) -> None:
    """The plot the quick start's `localmotion run` writes, produced by running that command."""
    with tempfile.TemporaryDirectory() as tmp:
        subprocess.run(
            [sys.executable, "-m", "localmotion", "run", "-o", tmp],
            check=True,
            capture_output=True,
            text=True,
        )
        shutil.copyfile(FilePath(tmp) / "plot.png", file)


BENCH_FIGURES = {"metrics.png": "bench-metrics.png", "scenario-hairpin.png": "bench-hairpin.png"}


def figure_first_benchmark(out_dir: FilePath) -> dict[str, float]:
    """Two plots of the default benchmark, produced by running the quick start's
    `localmotion bench`; returns its episode, failure and goal counts."""
    with tempfile.TemporaryDirectory() as tmp:
        subprocess.run(
            [sys.executable, "-m", "localmotion", "bench", "-o", tmp],
            check=True,
            capture_output=True,
            text=True,
        )
        for source, target in BENCH_FIGURES.items():
            shutil.copyfile(FilePath(tmp) / "plots" / source, out_dir / target)
        records = [
            json.loads(line) for line in (FilePath(tmp) / "results.jsonl").read_text().splitlines()
        ]
    failed = sum(1 for record in records if record["status"] == "error")
    goal = sum(1 for record in records if record["status"] == "goal")
    return {
        "bench_episodes": float(len(records)),
        "bench_failed": float(failed),
        "bench_goal": float(goal),
    }


def make_figures(out_dir: FilePath) -> dict[str, float]:
    """Write every figure into `out_dir`; returns the numbers the docs quote."""
    out_dir.mkdir(parents=True, exist_ok=True)
    numbers = {"stability_worst_gap_m": figure_stability(out_dir / "stability.png")}
    curvatures = figure_lookahead_methods(out_dir / "lookahead-methods.png")
    numbers.update({f"{name}_curvature_1pm": k for name, k in curvatures.items()})
    numbers.update(figure_tuning(out_dir / "tuning.png"))
    numbers.update(figure_controllers(out_dir / "controllers.png"))
    figure_first_run(out_dir / "first-run.png")
    numbers.update(figure_first_benchmark(out_dir))
    return numbers


def main() -> None:
    """Command-line entry: write the figures, print the quoted numbers."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=FilePath, default=IMG_DIR, help="output folder")
    args = parser.parse_args()
    numbers = make_figures(args.out)
    for name in sorted(args.out.glob("*.png")):
        print(name)
    for key, value in numbers.items():
        print(f"{key}: {value:.4g}")


if __name__ == "__main__":
    main()
