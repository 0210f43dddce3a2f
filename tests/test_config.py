"""Robot presets and TOML robot descriptions."""

import math

import pytest

from mbot_lab.config import PRESETS, load_robot_config, preset
from mbot_lab.errors import ConfigError


def test_presets_match_the_robots_they_name():
    classic = preset("mbot-classic")
    assert (classic.gear_ratio, classic.encoder_cpr, classic.wheelbase) == (78, 48, 0.1557)
    assert classic.wheel_radius_left * 2 == pytest.approx(0.0837)
    report = preset("report")
    assert (report.wheel_radius_left, report.wheel_radius_right) == (0.04185, 0.041925)
    assert (report.encoder_cpr, report.wheelbase) == (20, 0.163)
    w18 = preset("botlab-w18")
    assert (w18.gear_ratio, w18.encoder_cpr, w18.wheelbase, w18.lidar.angle_sign) == (34, 48, 0.15, -1)
    # The W18 log's odometry implies 6491 ticks/m (PROTOCOLS.md); 34·48/(π·0.08) = 6494.
    assert w18.ticks_per_meter() == pytest.approx(34 * 48 / (math.pi * 0.08))


def test_toml_overrides_a_preset(tmp_path):
    path = tmp_path / "robot.toml"
    path.write_text('preset = "report"\nwheelbase = 0.16\nencoder_cpr = 48\n[lidar]\nrate_hz = 8\n')
    robot = load_robot_config(path)
    assert robot.wheelbase == 0.16 and robot.encoder_cpr == 48
    assert robot.wheel_radius_right == PRESETS["report"].wheel_radius_right
    assert robot.lidar.rate_hz == 8.0 and isinstance(robot.lidar.rate_hz, float)


@pytest.mark.parametrize("text, message", [
    ("wheel_base = 0.15\n", "unknown key 'wheel_base'"),
    ('wheelbase = "15 cm"\n', "'wheelbase' must be a float"),
    ("encoder_cpr = 20.5\n", "'encoder_cpr' must be a int"),
    ("[lidar]\nbeam_count = 3\n", "unknown key 'lidar.beam_count'"),
    ('preset = "roomba"\n', "unknown robot preset 'roomba'"),
    ("wheelbase = \n", "not valid TOML"),
])
def test_bad_robot_file_names_the_key(tmp_path, text, message):
    path = tmp_path / "robot.toml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=message):
        load_robot_config(path)


def test_every_preset_is_within_the_declared_ranges():
    from mbot_lab.config import check_ranges

    for name, robot in PRESETS.items():
        assert check_ranges(robot, name) is robot


@pytest.mark.parametrize("text, message", [
    ("wheelbase = 0\n", "robot.toml: 'wheelbase' must be a finite number > 0 (got 0)"),
    ("wheelbase = -0.15\n", "robot.toml: 'wheelbase' must be a finite number > 0 (got -0.15)"),
    ("wheelbase = nan\n", "robot.toml: 'wheelbase' must be a finite number > 0 (got nan)"),
    ("robot_radius = -0.1\n", "robot.toml: 'robot_radius' must be a finite number > 0 (got -0.1)"),
    ("robot_radius = nan\n", "robot.toml: 'robot_radius' must be a finite number > 0 (got nan)"),
    ("encoder_cpr = 0\n", "robot.toml: 'encoder_cpr' must be an integer ≥ 1 (got 0)"),
    ("encoder_polarity_left = 0\n", "robot.toml: 'encoder_polarity_left' must be -1 or 1 (got 0)"),
    ("max_wheel_speed = inf\n", "robot.toml: 'max_wheel_speed' must be a finite number > 0 (got inf)"),
    ('gyro_units = "rpm"\n', "robot.toml: 'gyro_units' must be 'deg/s' or 'rad/s' (got 'rpm')"),
    ("[lidar]\nrate_hz = 0\n", "robot.toml: 'lidar.rate_hz' must be a number in [1, 20] (got 0)"),
    ("[lidar]\ndropout = 1.5\n", "robot.toml: 'lidar.dropout' must be a number in [0, 1] (got 1.5)"),
    ("[lidar]\nbeams = 0\n", "robot.toml: 'lidar.beams' must be an integer in [1, 100000] (got 0)"),
    ("[lidar]\nmin_range = 13.0\n",
     "robot.toml: 'lidar.min_range' must be smaller than 'lidar.max_range' (got 13 and 12)"),
])
def test_a_value_out_of_its_declared_range_is_named(tmp_path, text, message):
    path = tmp_path / "robot.toml"
    path.write_text(text)
    with pytest.raises(ConfigError) as error:
        load_robot_config(path)
    assert str(error.value) == f"{path.parent}/{message}"


def test_the_command_says_which_key_is_out_of_range(tmp_path, capsys):
    from mbot_lab.cli import main

    path = tmp_path / "robot.toml"
    path.write_text("wheelbase = 0\n")
    assert main(["sim", "--duration", "0.1", "--robot-config", str(path)]) == 2
    assert capsys.readouterr().err == f"mbot-lab: {path}: 'wheelbase' must be a finite number > 0 (got 0)\n"
