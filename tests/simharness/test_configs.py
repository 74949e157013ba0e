"""Config files merged onto configs: every value checked against its field's type, each level replaced
once (so fields checked together are checked as the file gives them), errors naming the file and the
key path."""

import pytest

from scenes.spec import ApartmentSpec
from simharness.configs import merge, read_config_file
from simharness.errors import ConfigError
from simharness.sim.robot import RobotConfig


def test_merge_checks_values_against_the_field_types():
    spec = merge(ApartmentSpec(), {"program": ["kitchen", "bedroom"], "footprint": [12, 9]}, "f.json")
    assert spec.program == ("kitchen", "bedroom") and spec.footprint == (12.0, 9.0)
    with pytest.raises(ConfigError, match=r"f.json: footprint = \[12\]: must be a list of 2"):
        merge(ApartmentSpec(), {"footprint": [12]}, "f.json")
    with pytest.raises(ConfigError, match="f.json: clutter = null: must be set"):
        merge(ApartmentSpec(), {"clutter": None}, "f.json")
    with pytest.raises(ConfigError, match="f.json: floors = true: must be a whole number"):
        merge(ApartmentSpec(), {"floors": True}, "f.json")
    with pytest.raises(ConfigError, match="f.json: unknown key 'roms'. Did you mean 'rooms'?"):
        merge(ApartmentSpec(), {"roms": 3}, "f.json")


def test_fields_checked_together_are_set_together():
    # One at a time, a lower robot would first hold its camera above itself and be refused.
    robot = merge(RobotConfig(), {"height": 1.0, "camera_height": 0.9}, "f.toml")
    assert (robot.height, robot.camera_height) == (1.0, 0.9)
    # A spec's rooms and program are exclusive: the file that swaps one for the other is taken as a whole.
    spec = merge(ApartmentSpec(rooms=6), {"rooms": None, "program": ["kitchen"]}, "f.toml")
    assert (spec.rooms, spec.program) == (None, ("kitchen",))
    with pytest.raises(ConfigError, match="f.toml: settings: spec field 'rooms' = 6: give either rooms or program"):
        merge(ApartmentSpec(rooms=6), {"program": ["kitchen"]}, "f.toml")


def test_a_config_file_is_json_or_toml_by_its_name(tmp_path):
    (tmp_path / "a.toml").write_text("seed = 3\n[render]\nnoise = 'drift'\n")
    assert read_config_file(tmp_path / "a.toml") == {"seed": 3, "render": {"noise": "drift"}}
    (tmp_path / "a.json").write_text('{"seed": 3}')
    assert read_config_file(tmp_path / "a.json") == {"seed": 3}
    (tmp_path / "b.json").write_text("seed = 3")
    with pytest.raises(ConfigError, match="b.json: is not JSON"):
        read_config_file(tmp_path / "b.json")
    (tmp_path / "c.json").write_text("[1, 2]")
    with pytest.raises(ConfigError, match="c.json: holds a list, not a table of settings"):
        read_config_file(tmp_path / "c.json")


def test_the_command_line_sets_fields_checked_together_in_any_order():
    from simharness.cli import build_parser
    from simharness.cli.common import base_config, run_config_from

    for argv in (["--robot-height", "1.0", "--robot-camera-height", "0.9"],
                 ["--robot-camera-height", "0.9", "--robot-height", "1.0"]):
        args = build_parser().parse_args(["run", *argv, "--out", "x"])
        robot = run_config_from(args, base_config(args)).render.robot
        assert (robot.height, robot.camera_height) == (1.0, 0.9), argv
