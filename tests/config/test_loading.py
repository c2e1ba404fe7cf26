"""Run files: YAML/TOML, overrides, and one-line errors with the field path."""

from __future__ import annotations

from pathlib import Path

import pytest

from localmotion.backends.kinematic import KinematicScenario
from localmotion.config import ConfigError, apply_overrides, load_run, read_config_file
from localmotion.config.loading import Retyped, with_overrides

RUN_YAML = """
seed: 3
scenario:
  type: kinematic
  path: {type: circle, radius_m: 6}
  vehicle: {type: unicycle, max_speed_mps: 2}
  dt_s: 0.05
controller:
  type: adaptive_pure_pursuit
  lookahead_m: 1.2
"""

RUN_TOML = """
seed = 3
[scenario]
type = "kinematic"
dt_s = 0.05
[scenario.path]
type = "circle"
radius_m = 6
[scenario.vehicle]
type = "unicycle"
max_speed_mps = 2
[controller]
type = "adaptive_pure_pursuit"
lookahead_m = 1.2
"""


def test_yaml_and_toml_give_the_same_run(tmp_path: Path) -> None:
    (tmp_path / "run.yaml").write_text(RUN_YAML)
    (tmp_path / "run.toml").write_text(RUN_TOML)
    runs = [load_run(read_config_file(tmp_path / name)) for name in ("run.yaml", "run.toml")]
    assert runs[0] == runs[1]
    assert isinstance(runs[0].scenario, KinematicScenario)
    assert runs[0].scenario.path.radius_m == 6
    assert runs[0].controller.lookahead_m == 1.2
    assert runs[0].seed == 3


def test_overrides_address_nested_fields_and_default_to_the_controller() -> None:
    data = apply_overrides(
        {"scenario": {"type": "kinematic"}},
        ["lookahead_m=2.5", "scenario.path.type=hairpin", "scenario.dt_s=0.01", "seed=7"],
    )
    run = load_run(data)
    assert run.controller.lookahead_m == 2.5
    assert run.scenario.path.type == "hairpin"
    assert run.scenario.dt_s == 0.01
    assert run.seed == 7


@pytest.mark.parametrize(
    ("data", "message"),
    [
        (
            {"scenario": {"type": "kinematic"}, "controller": {"type": "stanly"}},
            "controller.type: Unknown controller 'stanly'.",
        ),
        (
            {"scenario": {"type": "kinematic"}, "controller": {"lookahed_m": 2}},
            "controller.lookahed_m: unknown key. Did you mean 'lookahead_m'?",
        ),
        (
            {"scenario": {"type": "kinematic"}, "controller": {"lookahead_m": -1}},
            "controller.lookahead_m: Input should be greater than 0 (got -1)",
        ),
        (
            {"scenario": {"type": "kinematic", "path": {"type": "circle", "radus_m": 3}}},
            "scenario.path.radus_m: unknown key. Did you mean 'radius_m'? Allowed: radius_m, type",
        ),
        (
            {"scenario": {"type": "kinematc"}},
            "scenario.type: Unknown backend 'kinematc'. Did you mean 'kinematic'?",
        ),
        (
            {"scenario": {"type": "kinematic"}, "controler": {}},
            "controler: unknown key. Did you mean 'controller'?",
        ),
        (
            {
                "scenario": {"type": "kinematic"},
                "controller": {"max_lookahead_m": 0.5, "lookahead_m": 1},
            },
            "max_lookahead_m (0.5) must be >= lookahead_m (1.0)",
        ),
        (
            {
                "scenario": {
                    "type": "kinematic",
                    "path": {"type": "waypoints", "points": [[0, 0], [0, 0]]},
                }
            },
            None,
        ),
    ],
)
def test_bad_values_are_one_line_errors_with_the_field_path(data, message) -> None:
    if message is None:  # validates; the path itself is rejected when built
        load_run(data)
        return
    with pytest.raises(ConfigError) as err:
        load_run(data)
    assert message in str(err.value)
    assert "\n" not in str(err.value)


def test_unreadable_files(tmp_path: Path) -> None:
    (tmp_path / "bad.yaml").write_text("scenario: [unclosed")
    with pytest.raises(ConfigError, match="not valid YAML"):
        read_config_file(tmp_path / "bad.yaml")
    with pytest.raises(ConfigError, match="no such file"):
        read_config_file(tmp_path / "missing.yaml")
    (tmp_path / "list.yaml").write_text("- 1\n- 2\n")
    with pytest.raises(ConfigError, match="expected a mapping"):
        read_config_file(tmp_path / "list.yaml")


@pytest.mark.parametrize("header", ["x,y", "X,Y", "x_m,y_m", "x [m],y [m]"])
def test_a_waypoint_file_s_header_names_its_columns(tmp_path: Path, header: str) -> None:
    """The columns a header names are read, in any order and beside others; a header that
    names no x and y is refused (`test_bad_inputs`), not read as its first two columns."""
    x_name, y_name = header.split(",")
    (tmp_path / "wp.csv").write_text(f"t,{y_name},speed,{x_name}\n0,0,1,0\n1,0,1,4\n2,3,1,8\n")
    data = {"scenario": {"type": "kinematic", "path": {"type": "waypoints", "file": "wp.csv"}}}
    run = load_run(data, base_dir=tmp_path)
    assert run.scenario.path.build().points.tolist() == [[0, 0], [4, 0], [8, 3]]


def test_waypoint_files_resolve_relative_to_the_scenario(tmp_path: Path) -> None:
    (tmp_path / "wp.csv").write_text("x,y\n0,0\n4,0\n8,3\n")
    (tmp_path / "wp.json").write_text('{"waypoints": [[0, 0], [4, 0], [8, 3]]}')
    for name in ("wp.csv", "wp.json"):
        data = {"scenario": {"type": "kinematic", "path": {"type": "waypoints", "file": name}}}
        run = load_run(data, base_dir=tmp_path)
        assert run.scenario.path.build().points.tolist() == [[0, 0], [4, 0], [8, 3]]
    with pytest.raises(ConfigError, match=r"waypoint file 'nope\.csv' does not exist"):
        load_run(
            {"scenario": {"type": "kinematic", "path": {"type": "waypoints", "file": "nope.csv"}}},
            base_dir=tmp_path,
        )


def test_overrides_on_a_bare_scenario_go_to_the_controller() -> None:
    run = load_run(apply_overrides({"type": "kinematic", "dt_s": 0.05}, ["lookahead_m=3"]))
    assert run.scenario.dt_s == 0.05
    assert run.controller.lookahead_m == 3


def test_switching_controller_keeps_only_the_keys_it_has() -> None:
    data = {
        "scenario": {"type": "kinematic"},
        "controller": {"type": "pure_pursuit", "target_speed_mps": 2.0, "lookahead_gain_s": 0.5},
    }
    switched, retyped = with_overrides(data, ["controller.type=stanley"])
    run = load_run(switched)
    assert run.controller.type == "stanley"
    assert run.controller.target_speed_mps == 2.0
    kept = ("target_speed_mps",)
    assert retyped == [Retyped("controller", "stanley", kept, ("lookahead_gain_s",))]
    same, none = with_overrides(data, ["controller.type=pure_pursuit"])
    assert load_run(same).controller.lookahead_gain_s == 0.5 and none == []


def test_a_vehicle_given_another_type_keeps_the_keys_it_has_whatever_the_order() -> None:
    lesson = {
        "type": "kinematic",
        "vehicle": {"type": "bicycle", "wheelbase_m": 0.33, "max_steer_rad": 0.5},
    }
    sets = ["scenario.vehicle.parameters=bmw_320i", "scenario.vehicle.type=single_track"]
    for order in (sets, sets[::-1]):
        vehicle = load_run(apply_overrides(lesson, order)).scenario.vehicle
        assert vehicle.type == "single_track" and vehicle.max_steer_rad == 0.5
        assert vehicle.parameters == "bmw_320i"
    _, retyped = with_overrides(lesson, sets)
    assert retyped == [
        Retyped("scenario.vehicle", "single_track", ("max_steer_rad",), ("wheelbase_m",))
    ]
    assert retyped[0].note() == (
        "scenario.vehicle is now single_track: it keeps max_steer_rad; "
        "single_track has no wheelbase_m, not used"
    )
    kept = apply_overrides(lesson, ["scenario.vehicle.type=bicycle"])  # the same type
    assert kept["scenario"]["vehicle"]["wheelbase_m"] == 0.33
    with pytest.raises(ConfigError) as err:
        load_run(apply_overrides(lesson, ["scenario.vehicle.type=single_trak"]))
    assert str(err.value).startswith("scenario.vehicle.type: unknown type 'single_trak'")


def test_nested_sections_default_their_type_and_typos_in_it_are_caught() -> None:
    run = load_run(apply_overrides({"type": "kinematic"}, ["scenario.vehicle.max_steer_rad=0.3"]))
    assert run.scenario.vehicle.type == "bicycle" and run.scenario.vehicle.max_steer_rad == 0.3
    with pytest.raises(ConfigError) as err:
        load_run(apply_overrides({"type": "kinematic"}, ["scenario.path.type=circl"]))
    assert str(err.value).startswith(
        "scenario.path.type: unknown type 'circl'. Did you mean 'circle'? Allowed: sinusoid, straight"
    )
