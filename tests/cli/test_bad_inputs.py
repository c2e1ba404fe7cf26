"""Hostile inputs through the real command line: one line naming the input, exit code 2, no
traceback, no hang, nothing in the output folder (issue 16).

Inputs that used to hang or exhaust memory run `python -m localmotion …` in a subprocess whose
timeout allows the time a trivial command takes to start (measured once, so a loaded machine
does not make the tests flaky) plus HANG_TIMEOUT_S for the bad input itself. The others call
the same entry point, `localmotion.cli.main.main`, in this process (no interpreter start-up
per case) and check the same things.
"""

from __future__ import annotations

import io
import json
import os
import shutil
import subprocess
import sys
import time
from collections.abc import Callable
from contextlib import redirect_stderr, redirect_stdout
from pathlib import Path
from typing import Literal

import pytest

from localmotion import hookimpl
from localmotion.cli.main import main
from localmotion.interfaces import ScenarioConfig
from localmotion.plugins import register_plugin
from localmotion.plugins.manager import unregister_plugin

REPO = Path(__file__).resolve().parents[2]
RING = REPO / "sumo_scenarios" / "ring"
HANG_TIMEOUT_S = 5.0  # what a rejected input may cost beyond starting the program [s]

# 2 KB of YAML whose aliases expand to 9^7 lists.
ALIAS_BOMB = (
    "a: &a [x, x, x, x, x, x, x, x, x]\n"
    + "".join(
        f"{b}: &{b} [{', '.join([f'*{a}'] * 9)}]\n" for a, b in zip("abcdef", "bcdefg", strict=True)
    )
    + "scenario: {type: kinematic, path: {type: waypoints, points: [*g, *g, *g, *g]}}\n"
)


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env.pop("LOCALMOTION_BLOCK_PLUGINS", None)
    env["COLUMNS"] = "100"  # click boxes would be drawn at this width
    return env


@pytest.fixture(scope="module")
def startup_s() -> float:
    """Wall time of a trivial command on this machine now [s]."""
    start = time.perf_counter()
    subprocess.run(
        [sys.executable, "-m", "localmotion", "scenarios"],
        capture_output=True,
        check=True,
        env=_env(),
        timeout=120,
    )
    return time.perf_counter() - start


def fails(cwd: Path, startup_s: float, *args: str) -> str:
    """Run the CLI; check it failed as a user error should, and return its one stderr line."""
    done = subprocess.run(
        [sys.executable, "-m", "localmotion", *args],
        capture_output=True,
        text=True,
        cwd=cwd,
        env=_env(),
        timeout=startup_s + HANG_TIMEOUT_S,
    )
    assert "Traceback" not in done.stderr + done.stdout
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1, done.stderr
    assert lines[0].startswith("error: "), lines[0]
    assert done.returncode == 2, done.stderr
    return lines[0]


def fails_here(cwd: Path, *args: str) -> str:
    """`fails` for an input that cannot hang: the CLI's `main()` in this process."""
    previous = Path.cwd()
    os.chdir(cwd)
    try:
        with (
            pytest.MonkeyPatch.context() as patch,
            pytest.raises(SystemExit) as exit_info,
            redirect_stderr(io.StringIO()) as stderr,
            redirect_stdout(io.StringIO()) as stdout,
        ):
            patch.setattr(sys, "argv", ["localmotion", *args])
            patch.setenv("COLUMNS", "100")
            main()
    finally:
        os.chdir(previous)
    lines = stderr.getvalue().strip().splitlines()
    assert "Traceback" not in stderr.getvalue() + stdout.getvalue()
    assert len(lines) == 1, stderr.getvalue()
    assert lines[0].startswith("error: "), lines[0]
    assert exit_info.value.code == 2, stderr.getvalue()
    return lines[0]


def _write(folder: Path, files: dict[str, str | bytes]) -> None:
    for name, content in files.items():
        path = folder / name
        path.parent.mkdir(parents=True, exist_ok=True)
        if isinstance(content, bytes):
            path.write_bytes(content)
        else:
            path.write_text(content)


def _kinematic(**fields: str) -> str:
    """A kinematic run file setting `fields` (YAML values) on the scenario."""
    body = "".join(f"  {key}: {value}\n" for key, value in fields.items())
    return f"scenario:\n  type: kinematic\n{body}"


# (run file contents and other files, message the error line must hold)
RUN_CASES: dict[str, tuple[dict[str, str | bytes], str]] = {
    "json_without_waypoints_key": (
        {
            "run.yaml": _kinematic(path="{type: waypoints, file: wp.json}"),
            "wp.json": '{"points": [[0, 0], [4, 0]]}',
        },
        "wp.json: no 'waypoints' key (keys: points)",
    ),
    "truncated_json": (
        {
            "run.yaml": _kinematic(path="{type: waypoints, file: wp.json}"),
            "wp.json": '{"waypoints": [[0, 0], [4,',
        },
        "wp.json: not valid JSON: Expecting value: line 1 column 27",
    ),
    "empty_csv": (
        {"run.yaml": _kinematic(path="{type: waypoints, file: wp.csv}"), "wp.csv": ""},
        "wp.csv: no waypoints",
    ),
    "csv_header_without_x_and_y": (
        {
            "run.yaml": _kinematic(path="{type: waypoints, file: wp.csv}"),
            "wp.csv": "time,lat,lon\n0,49.61,6.13\n1,49.62,6.13\n",
        },
        "wp.csv: line 1: the header names no x and y columns (got 'time, lat, lon'); name them x "
        "and y, in metres, or leave the header out to use the first two columns",
    ),
    "csv_with_a_nan": (
        {
            "run.yaml": _kinematic(path="{type: waypoints, file: wp.csv}"),
            "wp.csv": "x,y\n0,0\nnan,1\n2,2\n",
        },
        "wp.csv: line 3: x and y must be finite (got nan, 1.0)",
    ),
    "non_utf8_csv": (
        {
            "run.yaml": _kinematic(path="{type: waypoints, file: wp.csv}"),
            "wp.csv": b"x,y\n0,0\n4,0\n\xe9\n",
        },
        "wp.csv: not UTF-8 text (byte b'\\xe9' at line 4)",
    ),
    "non_utf8_run_file": (
        {"run.yaml": b"scenario:\n  type: kinematic  # caf\xe9\n"},
        "run.yaml: not UTF-8 text (byte b'\\xe9' at line 2)",
    ),
    "misspelt_top_level_key": (
        {"run.yaml": "scenaro:\n  type: kinematic\n"},
        "scenaro: unknown key. Did you mean 'scenario'?",
    ),
    "endless_time_limit": (
        {"run.yaml": _kinematic(time_limit_s=".inf")},
        "scenario.time_limit_s: Input should be a finite number (got inf)",
    ),
    "reversing_start_on_a_forward_only_vehicle": (
        {"run.yaml": _kinematic(initial_speed_mps="-3")},
        "scenario.initial_speed_mps: -3 m/s is reversing faster than "
        "vehicle.max_reverse_speed_mps allows (the vehicle cannot reverse)",
    ),
    "start_faster_than_the_vehicle": (
        {"run.yaml": _kinematic(initial_speed_mps="50")},
        "scenario.initial_speed_mps: 50 m/s is above vehicle.max_speed_mps (5 m/s)",
    ),
    "controller_faster_than_the_vehicle": (
        {"run.yaml": _kinematic() + "controller: {type: pure_pursuit, target_speed_mps: 50}\n"},
        "controller.target_speed_mps: 50 m/s is above the vehicle's top speed "
        "(scenario.vehicle.max_speed_mps = 5 m/s)",
    ),
    "nan_initial_speed": (
        {"run.yaml": _kinematic(initial_speed_mps=".nan")},
        "scenario.initial_speed_mps: Input should be a finite number (got nan)",
    ),
    "inf_initial_offset": (
        {"run.yaml": _kinematic(initial_offset="{lateral_m: .inf}")},
        "scenario.initial_offset.lateral_m: Input should be a finite number (got inf)",
    ),
    "nan_initial_offset_yaw": (
        {"run.yaml": _kinematic(initial_offset="{yaw_rad: .nan}")},
        "scenario.initial_offset.yaw_rad: Input should be a finite number (got nan)",
    ),
    "nan_initial_pose": (
        {"run.yaml": _kinematic(initial_pose="{x_m: .nan, y_m: 0}")},
        "scenario.initial_pose.x_m: Input should be a finite number (got nan)",
    ),
    "inf_perturbation": (
        {"run.yaml": _kinematic(perturbation="{lateral_std_m: .inf}")},
        "scenario.perturbation.lateral_std_m: Input should be a finite number (got inf)",
    ),
    "inf_goal_tolerance": (
        {"run.yaml": _kinematic() + "controller: {type: pure_pursuit, goal_tolerance_m: .inf}\n"},
        "controller.goal_tolerance_m: Input should be a finite number (got inf)",
    ),
    "seed_in_the_file_below_zero": (
        {"run.yaml": _kinematic() + "seed: -1\n"},
        "seed: Input should be greater than or equal to 0 (got -1)",
    ),
    "a_csv_field_over_the_csv_limit": (
        {
            "run.yaml": _kinematic(path="{type: waypoints, file: wp.csv}"),
            "wp.csv": "x,y\n0,0\n1," + "2" * 140_000 + "\n",
        },
        "wp.csv: line 3: not CSV (field larger than field limit (131072))",
    ),
    "json_nested_200k_deep": (
        {
            "run.yaml": _kinematic(path="{type: waypoints, file: wp.json}"),
            "wp.json": '{"waypoints": ' + "[" * 200_000 + "]" * 200_000 + "}",
        },
        "wp.json: not usable JSON: nested too deeply",
    ),
    "json_with_a_5001_digit_integer": (
        {
            "run.yaml": _kinematic(path="{type: waypoints, file: wp.json}"),
            "wp.json": '{"waypoints": [[0, 0], [' + "9" * 5001 + ", 0]]}",
        },
        "wp.json: not usable JSON: Exceeds the limit (4300 digits) for integer string "
        "conversion: value has 5001 digits",
    ),
    "a_key_given_twice": (
        {"run.yaml": _kinematic(dt_s="0.05", time_limit_s="20", **{"dt_s ": "0.1"})},
        "run.yaml: line 5: key 'dt_s' is given twice in one mapping (YAML would keep the last "
        "silently); keep one",
    ),
    "a_boolean_for_a_number": (
        {"run.yaml": _kinematic() + "controller: {type: pure_pursuit, lookahead_m: true}\n"},
        "controller.lookahead_m: expected a number, got the boolean true",
    ),
    "a_boolean_for_a_scenario_number": (
        {"run.yaml": _kinematic(time_limit_s="true")},
        "scenario.time_limit_s: expected a number, got the boolean true",
    ),
    "an_absurd_wheelbase": (
        {"run.yaml": _kinematic(vehicle="{type: bicycle, wheelbase_m: 1.0e+308}")},
        "scenario.vehicle.wheelbase_m: Input should be less than or equal to 100 (got 1e+308)",
    ),
    "a_path_within_the_goal_tolerance": (
        {"run.yaml": _kinematic(path="{type: waypoints, points: [[0, 0], [0.1, 0]]}")},
        "scenario.path: 0.1 m long, within goal_tolerance_m (0.2 m) of its end from the start",
    ),
}


@pytest.mark.parametrize("case", list(RUN_CASES))
def test_a_bad_run_file_is_one_line_naming_it(tmp_path: Path, case: str) -> None:
    files, message = RUN_CASES[case]
    _write(tmp_path, files)
    line = fails_here(tmp_path, "run", "run.yaml", "-o", "out")
    assert message in line
    assert not (tmp_path / "out").exists()


def test_a_yaml_alias_bomb_is_refused_before_it_expands(tmp_path: Path, startup_s: float) -> None:
    (tmp_path / "run.yaml").write_text(ALIAS_BOMB)
    assert len(ALIAS_BOMB) < 2500
    line = fails(tmp_path, startup_s, "run", "run.yaml", "-o", "out")
    assert "run.yaml: expands to more than 200,000 values (YAML aliases" in line
    assert not (tmp_path / "out").exists()


def test_a_50_mb_run_file_is_refused_unread(tmp_path: Path, startup_s: float) -> None:
    file = tmp_path / "big.yaml"
    file.write_text("scenario: {type: kinematic}\n" + "# padding padding padding\n" * 2_000_000)
    assert file.stat().st_size > 50_000_000
    line = fails(tmp_path, startup_s, "run", "big.yaml", "-o", "out")
    assert "big.yaml: 52,000,028 bytes is larger than the limit of 1,048,576 bytes" in line
    assert not (tmp_path / "out").exists()


# Every backend knows its control period, so an episode too long to run is refused up front.
SUMO_RUN = f"scenario:\n  type: sumo\n  net_file: {RING / 'ring.net.xml'}\n  route_edges: [e0]\n"
TICK_CASES = {
    "kinematic": (_kinematic(dt_s="1e-9"), "raise dt_s"),
    "sumo": (SUMO_RUN + "  sumo: {step_length_s: 1e-9}\n", "raise sumo.step_length_s"),
    "highway": (
        "scenario:\n  type: highway\n  env: {id: highway-v0, frequency_hz: 200}\n"
        "  time_limit_s: 1e5\n",
        "raise env.frequency_hz",
    ),
    "highway_default_frequency": (
        "scenario:\n  type: highway\n  env: racetrack-v0\n  time_limit_s: 1e6\n",
        "1e+06 s at a control period of 0.0666667 s",
    ),
}


@pytest.mark.parametrize("backend", list(TICK_CASES))
def test_too_many_ticks_are_refused_for_every_backend(
    tmp_path: Path, startup_s: float, backend: str
) -> None:
    text, message = TICK_CASES[backend]
    (tmp_path / "run.yaml").write_text(text)
    line = fails(tmp_path, startup_s, "run", "run.yaml", "-o", "out")
    assert "scenario.time_limit_s:" in line and "at most 1,000,000 are allowed" in line
    assert message in line
    assert not (tmp_path / "out").exists()


SUMO_CASES = {
    "depart_speed_above_the_ego_maximum": (
        "  depart_speed_mps: 100\n",
        "scenario.depart_speed_mps: 100 m/s is above ego.max_speed_mps (36 m/s)",
    ),
    "depart_pos_beyond_the_first_edge": (
        "  depart_pos_m: 1e5\n",
        "scenario.depart_pos_m: 100000.0 is beyond the end of the first edge 'e0' (161.9 m long",
    ),
    "controller_faster_than_the_ego": (
        "controller: {type: stanley, target_speed_mps: 100}\n",
        "controller.target_speed_mps: 100 m/s is above the vehicle's top speed "
        "(scenario.ego.max_speed_mps = 36 m/s)",
    ),
    "infinite_goal_tolerance": (
        "  goal_tolerance_m: .inf\n",
        "scenario.goal_tolerance_m: Input should be a finite number (got inf)",
    ),
}


@pytest.mark.parametrize("case", list(SUMO_CASES))
def test_a_sumo_scenario_out_of_its_ranges(tmp_path: Path, case: str) -> None:
    extra, message = SUMO_CASES[case]
    (tmp_path / "run.yaml").write_text(SUMO_RUN + extra)
    line = fails_here(tmp_path, "run", "run.yaml", "-o", "out")
    assert message in line
    assert not (tmp_path / "out").exists()


def test_a_corrupt_network_is_named(tmp_path: Path) -> None:
    net = tmp_path / "ring.net.xml"
    net.write_bytes((RING / "ring.net.xml").read_bytes()[:5000])  # cut mid-file
    (tmp_path / "run.yaml").write_text(
        "scenario:\n  type: sumo\n  net_file: ring.net.xml\n  route_edges: [e0]\n"
    )
    line = fails_here(tmp_path, "run", "run.yaml", "-o", "out")
    assert f"scenario.net_file: '{net}' is not a readable network" in line
    assert not (tmp_path / "out").exists()


OPTION_CASES = [
    (["bench", "-o", "out", "--workers", "0"], "--workers must be at least 1 (got 0)"),
    (
        ["bench", "-o", "out", "--executor", "inline", "--workers", "0"],
        "--workers must be at least 1 (got 0)",
    ),
    (["bench", "-o", "out", "--workers", "abc"], "Invalid value for '--workers' / '-w'"),
    (["bench", "-o", "out", "--wrokers", "2"], "No such option: --wrokers"),
    (["run", "-o", "out", "--seed", "-1"], "Invalid value for '--seed'"),
    (
        ["run", "-o", "out", "--set", "scenario.path=5"],
        "scenario.path: expected a mapping with a 'type' key (got 5)",
    ),
    (
        ["bench", "-o", "out", "--executor", "dask", "--scheduler", "not a url"],
        "Invalid value for '--scheduler': 'not a url' is not a scheduler address",
    ),
    (["run", "-o", "out", "--bogus"], "No such option: --bogus"),
    (["frobnicate"], "No such command 'frobnicate'"),
    (
        ["bench", "-o", "out", "--scheduler", "tcp://10.0.0.5:8786"],
        "--scheduler is for --executor dask only (got --executor process)",
    ),
    (["run", "-o", "out", "--episode-timeout", "0"], "0 is not a positive number of seconds"),
]


@pytest.mark.parametrize(
    ("args", "message"), OPTION_CASES, ids=[" ".join(a[3:] or a) for a, _ in OPTION_CASES]
)
def test_a_bad_option_is_one_line_naming_it(tmp_path: Path, args: list[str], message: str) -> None:
    line = fails_here(tmp_path, *args)
    assert message in line
    assert not (tmp_path / "out").exists() and not (tmp_path / "localmotion-out").exists()


def test_benchmark_speeds_above_a_vehicle_top_speed_are_refused(tmp_path: Path) -> None:
    (tmp_path / "bench.yaml").write_text(
        "controllers: [pure_pursuit]\nscenarios: [lesson]\nspeeds_mps: [1, 7]\n"
    )
    line = fails_here(tmp_path, "bench", "bench.yaml", "-o", "out")
    assert (
        "bench.yaml: pure_pursuit(target_speed_mps=7) on lesson: controller.target_speed_mps: "
        in line
    )
    assert "7 m/s is above the vehicle's top speed (scenario.vehicle.max_speed_mps = 5 m/s)" in line
    assert not (tmp_path / "out").exists()


def test_a_non_utf8_benchmark_file_is_named(tmp_path: Path) -> None:
    (tmp_path / "bench.yaml").write_bytes(
        b"controllers: [pure_pursuit]  # \xff\nscenarios: [lesson]\n"
    )
    line = fails_here(tmp_path, "bench", "bench.yaml", "-o", "out")
    assert "bench.yaml: not UTF-8 text (byte b'\\xff' at line 1)" in line
    assert not (tmp_path / "out").exists()


def _ring_copy(folder: Path, net: bytes | None = None) -> Path:
    """A copy of the bundled ring scenario in `folder` (optionally with another network)."""
    for name in ("ring.yaml", "ring.rou.xml", "ring.net.xml"):
        shutil.copy(RING / name, folder / name)
    if net is not None:
        (folder / "ring.net.xml").write_bytes(net)
    return folder / "ring.yaml"


BAD_SCENARIO_FILES: dict[str, tuple[dict[str, str | bytes], str, str]] = {
    # (files, the benchmark's scenario entry, what the error line must hold)
    "path_nan": (
        {"path_nan.csv": "x,y\n0,0\n1,nan\n2,0\n"},
        "{type: kinematic, path: {type: waypoints, file: path_nan.csv}}",
        "path_nan.csv: line 3: x and y must be finite (got 1.0, nan)",
    ),
    "path_truncated": (
        {"path_truncated.csv": "x,y\n0,0\n1,0\n2,"},
        "{type: kinematic, path: {type: waypoints, file: path_truncated.csv}}",
        "path_truncated.csv: line 4: expected numeric x and y (got '2,')",
    ),
    "json_without_key": (
        {"wp.json": '{"path": [[0, 0], [1, 0]]}'},
        "{type: kinematic, path: {type: waypoints, file: wp.json}}",
        "wp.json: no 'waypoints' key (keys: path)",
    ),
    "corrupt_net": ({}, "road/ring.yaml", "ring.net.xml' is not a readable network"),
}


@pytest.mark.parametrize("case", list(BAD_SCENARIO_FILES))
def test_a_benchmark_checks_every_scenario_file_before_any_episode(
    tmp_path: Path, case: str
) -> None:
    files, entry, message = BAD_SCENARIO_FILES[case]
    _write(tmp_path, files)
    (tmp_path / "road").mkdir()
    _ring_copy(tmp_path / "road", net=(RING / "ring.net.xml").read_bytes()[:4000])
    (tmp_path / "bench.yaml").write_text(
        f"controllers: [pure_pursuit]\nscenarios:\n  - lesson\n  - {entry}\n  - s_curve\n"
    )
    line = fails_here(tmp_path, "bench", "bench.yaml", "-o", "out")
    assert "bench.yaml: scenarios[1]" in line and message in line
    assert not (tmp_path / "out").exists()


def test_a_bad_benchmark_fails_the_same_in_a_process_of_its_own(
    tmp_path: Path, startup_s: float
) -> None:
    _write(tmp_path, BAD_SCENARIO_FILES["path_nan"][0])
    (tmp_path / "bench.yaml").write_text(
        f"controllers: [pure_pursuit]\nscenarios: [lesson, {BAD_SCENARIO_FILES['path_nan'][1]}]\n"
    )
    line = fails(tmp_path, startup_s, "bench", "bench.yaml", "-o", "out", "--workers", "2")
    assert BAD_SCENARIO_FILES["path_nan"][2] in line
    assert not (tmp_path / "out").exists()


class _NoPeriodSim:
    """A third-party backend whose Scenario forgets `control_period_s` (test only)."""

    class Scenario(ScenarioConfig):
        type: Literal["no_period_sim"] = "no_period_sim"


class _NoPeriodPlugin:
    @hookimpl
    def localmotion_register_backends(self, register: Callable[[type], None]) -> None:
        register(_NoPeriodSim)


def test_a_backend_scenario_without_a_control_period_is_one_line(tmp_path: Path) -> None:
    (tmp_path / "run.yaml").write_text("scenario:\n  type: no_period_sim\n")
    register_plugin(_NoPeriodPlugin(), "test-no-period")
    try:
        line = fails_here(tmp_path, "run", "run.yaml", "-o", "out")
    finally:
        unregister_plugin("test-no-period")
    assert "_NoPeriodSim.Scenario does not define control_period_s" in line
    assert not (tmp_path / "out").exists()


def test_a_40_to_the_5_grid_is_refused_at_once_in_little_memory(
    tmp_path: Path, startup_s: float
) -> None:
    values = ", ".join(f"{0.5 + 0.01 * k:.2f}" for k in range(40))
    fields = ("lookahead_m", "lookahead_gain_s", "goal_decel_mps2", "max_lookahead_m")
    grid = "".join(f"    {name}: [{values}]\n" for name in (*fields, "cusp_stop_speed_mps"))
    (tmp_path / "bench.yaml").write_text(
        f"controllers:\n  - type: pure_pursuit\n{grid}scenarios: [lesson]\n"
    )
    assert (tmp_path / "bench.yaml").stat().st_size < 2500
    line = fails(tmp_path, startup_s, "bench", "bench.yaml", "-o", "out")
    assert "bench.yaml: controllers: 102,400,000 controllers is more than the limit of" in line
    assert not (tmp_path / "out").exists()
    # the same command under a parent of its own, which reads its peak memory [KiB]
    measure = (
        "import resource, subprocess, sys\n"
        "subprocess.run([sys.executable, '-m', 'localmotion', 'bench', 'bench.yaml'],"
        " capture_output=True)\n"
        "print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", measure], capture_output=True, text=True, cwd=tmp_path, check=True
    )
    assert int(done.stdout) < 200 * 1024


# (what to change in a copy of the ring's routes file, what the error line must hold)
ROUTES_CASES: dict[str, tuple[Callable[[str], str], str]] = {
    "a_vehicle_id_twice": (
        lambda text: text.replace('id="ring1"', 'id="ring0"'),
        "defines vehicle 'ring0' twice (SUMO would stop at the second); give each vehicle "
        "an id of its own",
    ),
    "a_person_id_twice": (
        lambda text: text.replace(
            "</routes>",
            '<person id="p" depart="0"><walk edges="e0"/></person>\n'
            '<person id="p" depart="1"><walk edges="e1"/></person>\n</routes>',
        ),
        "defines person 'p' twice (SUMO would stop at the second); give each person an id of "
        "its own",
    ),
    "the_ego_route_name": (
        lambda text: text.replace('"from_e3"', '"ego@localmotion"'),
        "defines a route 'ego@localmotion', the name the ego's own takes; rename it, or "
        "choose another ego_id",
    ),
    "the_ego_type_name": (
        lambda text: text.replace('vType id="car"', 'vType id="ego@localmotion"').replace(
            'type="car"', 'type="ego@localmotion"'
        ),
        "defines a vType 'ego@localmotion', the name the ego's own takes",
    ),
    "an_unknown_edge": (
        lambda text: text.replace('edges="e1 e2 e3 e0"', 'edges="e1 e2 e9 e0"'),
        "names edge 'e9' (in <route id='from_e1'>), which the network ring.net.xml does not "
        "have; use the network's edge ids",
    ),
    "a_network_as_routes": (
        lambda text: (RING / "ring.net.xml").read_text(),
        "is a <net> file, not routes_files",
    ),
}


@pytest.mark.parametrize("case", list(ROUTES_CASES))
def test_a_routes_file_sumo_would_refuse_is_one_line(tmp_path: Path, case: str) -> None:
    change, message = ROUTES_CASES[case]
    (tmp_path / "r.rou.xml").write_text(change((RING / "ring.rou.xml").read_text()))
    (tmp_path / "run.yaml").write_text(
        f"scenario:\n  type: sumo\n  net_file: {RING / 'ring.net.xml'}\n"
        "  routes_files: [r.rou.xml]\n  route_edges: [e0, e1]\n"
    )
    line = fails_here(tmp_path, "run", "run.yaml", "-o", "out")
    assert f"scenario.routes_files: '{tmp_path / 'r.rou.xml'}' {message}" in line
    assert not (tmp_path / "out").exists()


def test_a_benchmark_that_lists_itself_as_a_scenario_is_one_line(tmp_path: Path) -> None:
    (tmp_path / "bench.yaml").write_text("controllers: [pure_pursuit]\nscenarios: [bench.yaml]\n")
    line = fails_here(tmp_path, "bench", "bench.yaml", "-o", "out")
    assert line.endswith(
        "bench.yaml: scenarios[0]: 'bench.yaml' is not a scenario or run file (no 'scenario' "
        "section; its keys: controllers, scenarios)"
    )
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("field", ["status", "key"])
def test_a_stored_record_without_a_field_every_record_has_is_one_line(
    tmp_path: Path, field: str
) -> None:
    (tmp_path / "bench.yaml").write_text("controllers: [pure_pursuit]\nscenarios: [lesson]\n")
    record = {"key": "k", "status": "goal", "scenario_label": "lesson", "seed": 0}
    del record[field]
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / "results.jsonl").write_text(
        json.dumps(record) + "\n" + json.dumps({"key": "j", "status": "goal"}) + "\n"
    )
    line = fails_here(tmp_path, "bench", "bench.yaml", "-o", "out")
    assert line == "error: out/results.jsonl:1: not a JSON record; fix or remove the line"
