"""The `localmotion` command as a user runs it (subprocesses of the installed entry point)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

# The console script pip installs next to this interpreter.
EXE = Path(sys.executable).with_name("localmotion")


def lm(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [str(EXE), *args], capture_output=True, text=True, cwd=cwd, timeout=120, env=_env()
    )


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env.pop("LOCALMOTION_BLOCK_PLUGINS", None)
    env["COLUMNS"] = "200"
    return env


def test_default_run_writes_log_metrics_and_plot(tmp_path: Path) -> None:
    out = lm("run", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    folder = tmp_path / "localmotion-out" / "lesson-pure_pursuit"
    metrics = json.loads((folder / "metrics.json").read_text())
    assert metrics["metrics"]["status"] == "goal"
    assert metrics["controller"]["type"] == "pure_pursuit"
    header = (folder / "log.csv").read_text().splitlines()[0].split(",")
    assert {"time_s", "x_m", "cross_track_m", "lookahead_x_m", "compute_us"} <= set(header)
    png = (folder / "plot.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 20_000
    assert "RMS cross-track [m]" in out.stdout


def test_controllers_lists_fields_and_defaults() -> None:
    out = lm("controllers")
    assert out.returncode == 0, out.stderr
    for name in ("pure_pursuit", "pure_pursuit_circle", "adaptive_pure_pursuit"):
        assert name in out.stdout
    assert "lookahead_gain_s" in out.stdout and "0.8" in out.stdout
    assert "curvature_gain_m" in out.stdout


def test_third_party_controller_is_listed_and_run(tmp_path: Path) -> None:
    listed = lm("controllers")
    assert "heading_pursuit" in listed.stdout, "pip install -e examples/localmotion-heading"
    assert "plugin heading" in listed.stdout
    out = lm(
        "run",
        "s_curve",
        "--controller",
        "heading_pursuit",
        "--set",
        "gain=2.5",
        "-o",
        str(tmp_path),
    )
    assert out.returncode == 0, out.stderr
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert metrics["controller"] == {
        "type": "heading_pursuit",
        "speed_mps": 1.0,
        "lookahead_m": 1.5,
        "lookahead_gain_s": 0.5,
        "gain": 2.5,
        "decel_mps2": 1.0,
    }
    assert metrics["metrics"]["goal_reached"] is True


def test_run_file_with_overrides(tmp_path: Path) -> None:
    (tmp_path / "run.yaml").write_text(
        "scenario:\n  type: kinematic\n  path: {type: hairpin}\ncontroller:\n  type: pure_pursuit_circle\n"
    )
    out = lm(
        "run",
        "run.yaml",
        "--set",
        "scenario.vehicle.type=unicycle",
        "--set",
        "target_speed_mps=1.0",
        "--no-plot",
        cwd=tmp_path,
    )
    assert out.returncode == 0, out.stderr
    metrics = json.loads(
        (tmp_path / "localmotion-out" / "run-pure_pursuit_circle" / "metrics.json").read_text()
    )
    assert metrics["controller"]["target_speed_mps"] == 1.0
    assert not (tmp_path / "localmotion-out" / "run-pure_pursuit_circle" / "plot.png").exists()


def test_a_vehicle_given_another_type_keeps_only_the_keys_it_has(tmp_path: Path) -> None:
    sets = ["scenario.vehicle.parameters=bmw_320i", "scenario.vehicle.type=single_track"]
    out = lm("run", "lesson", *(f"--set={s}" for s in sets), "--no-plot", "-o", str(tmp_path))
    assert out.returncode == 0, out.stderr
    assert (
        "note: scenario.vehicle is now single_track: it keeps max_curvature_1pm, max_steer_rad; "
        "single_track has no wheelbase_m, not used"
    ) in out.stderr
    assert json.loads((tmp_path / "metrics.json").read_text())["metrics"]["status"] == "goal"


@pytest.mark.parametrize(
    ("args", "files", "message"),
    [
        (["run", "-c", "stanly"], {}, "controller.type: Unknown controller 'stanly'"),
        (["run", "--set", "lookahed_m=2"], {}, "Did you mean 'lookahead_m'?"),
        (
            ["run", "--set", "lookahead_m=-1"],
            {},
            "controller.lookahead_m: Input should be greater than 0",
        ),
        (
            ["run", "nan.yaml"],
            {"nan.yaml": "type: kinematic\npath: {type: waypoints, points: [[0, 0], [.nan, 1]]}\n"},
            "scenario.path.points.1.0: Input should be a finite number (got nan)",
        ),
        (
            ["run", "one.yaml"],
            {"one.yaml": "type: kinematic\npath: {type: waypoints, points: [[1, 1]]}\n"},
            "1 distinct point(s)",
        ),
        (
            ["run", "same.yaml"],
            {
                "same.yaml": "type: kinematic\npath: {type: waypoints, points: [[1, 1], [1, 1], [1, 1]]}\n"
            },
            "1 distinct point(s)",
        ),
        (["run", "lesosn"], {}, "Did you mean 'lesson'?"),
        (["run", "missing.yaml"], {}, "missing.yaml: no such file"),
        (
            ["run", "--record", "x.avi"],
            {},
            "--record 'x.avi': unknown suffix '.avi'; allowed: .gif",
        ),
        (["run", "--gui"], {}, "--gui: backend 'kinematic' does not support it"),
    ],
)
def test_bad_input_is_one_clear_line_and_a_non_zero_exit(
    tmp_path: Path, args, files, message
) -> None:
    for name, text in files.items():
        (tmp_path / name).write_text(text)
    out = lm(*args, cwd=tmp_path)
    assert out.returncode != 0
    assert "Traceback" not in out.stderr
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1, out.stderr
    assert message in lines[0]


def test_help_reads_well() -> None:
    out = lm("--help")
    assert out.returncode == 0
    for command in ("run", "controllers", "backends", "scenarios"):
        assert command in out.stdout
    run_help = lm("run", "--help").stdout
    assert "--controller" in run_help and "--set" in run_help and "KEY=VALUE" in run_help


@pytest.mark.parametrize(
    ("modules", "scenario", "extra"),
    [
        (("sumolib", "libsumo", "traci"), "sumo_scenarios/ring/ring.yaml", "localmotion[sumo]"),
        (("highway_env", "gymnasium"), "highway.yaml", "localmotion[highway]"),
    ],
)
def test_a_missing_extra_is_named_in_one_line(tmp_path: Path, modules, scenario, extra) -> None:
    (tmp_path / "highway.yaml").write_text("scenario: {type: highway, env: racetrack-v0}\n")
    repo = Path(__file__).resolve().parents[2]
    target = repo / scenario if scenario.startswith("sumo_") else tmp_path / scenario
    hide = "; ".join(f"sys.modules[{name!r}] = None" for name in modules)
    code = (
        f"import sys; {hide}; sys.argv = ['localmotion', 'run', {str(target)!r}, '--no-plot']; "
        "from localmotion.cli.main import main; main()"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path, env=_env()
    )
    assert out.returncode == 2
    assert "Traceback" not in out.stderr
    assert len(out.stderr.strip().splitlines()) == 1, out.stderr
    assert extra in out.stderr


def test_an_internal_error_keeps_its_traceback_and_exits_1(tmp_path: Path) -> None:
    # A bug (here a ValueError while writing the episode's files) is not the user's to fix:
    # it must not be dressed up as a one-line error.
    code = (
        "import sys\n"
        "import localmotion.cli.app as app\n"
        "def broken(*args, **kwargs):\n"
        "    raise ValueError('a bug, not bad input')\n"
        "app.write_episode = broken\n"
        "sys.argv = ['localmotion', 'run', 'lesson', '--no-plot', '--out', 'out']\n"
        "from localmotion.cli.main import main\n"
        "main()\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, check=False
    )
    assert done.returncode == 1
    assert "Traceback" in done.stderr
    assert "ValueError: a bug, not bad input" in done.stderr.strip().splitlines()[-1]


def test_an_output_folder_that_cannot_be_made_is_one_line(tmp_path: Path) -> None:
    (tmp_path / "taken").write_text("a file, not a folder\n")
    done = lm("run", "lesson", "--no-plot", "--out", "taken/out", cwd=tmp_path)
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in done.stderr
    assert lines[0].startswith("error: taken/out: cannot create the output folder")
