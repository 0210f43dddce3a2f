import numpy as np
import pytest

from mbot_lab.control.calibration import (Calibration, LinearFit, fit_calibration, fit_line,
                                          load_calibration, save_calibration)
from mbot_lab.errors import ConfigError
from mbot_lab.experiments.calibration import calibration_sweep
from mbot_lab.sim.motors import MotorPair


def test_fit_recovers_a_noisy_line():
    rng = np.random.default_rng(3)
    v = np.linspace(0.07, 0.66, 30)
    d = 1.4 * v + 0.06 + rng.normal(0, 0.002, v.size)
    fit = fit_line(v, d)
    assert fit.slope == pytest.approx(1.4, abs=0.02)
    assert fit.intercept == pytest.approx(0.06, abs=0.01)
    assert 0.999 < fit.r2 <= 1.0
    with pytest.raises(ConfigError):
        fit_line([0.1, 0.1], [0.2, 0.3])


def test_dead_band_points_are_left_out_and_directions_are_separate():
    duties = np.array([-0.8, -0.5, -0.1, 0.1, 0.5, 0.8])
    left = np.array([-0.5, -0.3, 0.0, 0.0, 0.32, 0.52])
    cal = fit_calibration(duties, left, left * 0.9)
    assert cal.left_forward.slope == pytest.approx(0.3 / 0.2)
    assert cal.left_backward.slope == pytest.approx(0.3 / 0.2)
    assert cal.left_forward.intercept != cal.left_backward.intercept
    assert cal.duty("left", 0.0) == 0.0
    assert cal.duty("right", -0.3) < 0


def test_file_round_trip_and_errors(tmp_path):
    cal = Calibration(LinearFit(1.3, 0.05, 0.99), LinearFit(1.31, -0.05, 0.98),
                      LinearFit(1.4, 0.06, 0.97), LinearFit(1.41, -0.06, 0.96))
    save_calibration(tmp_path / "c.toml", cal)
    assert load_calibration(tmp_path / "c.toml") == cal
    with pytest.raises(ConfigError, match="no such calibration file"):
        load_calibration(tmp_path / "missing.toml")
    (tmp_path / "bad.toml").write_text("[left.forward]\nslope = 1\n")
    with pytest.raises(ConfigError, match="left.forward"):
        load_calibration(tmp_path / "bad.toml")


def test_sweep_on_the_simulator_finds_the_motor_model():
    """The sweep recovers each simulated motor's line (d = (v/k) + d_off) and the report's limits."""
    result = calibration_sweep(seed=0, duty_step=0.1, hold_s=0.6)
    cal, pair = result["calibration"], MotorPair()
    assert result["max_wheel_speed"] == pytest.approx(0.662, abs=0.01)
    assert 0.06 <= result["min_wheel_speed"] < 0.12
    for fit, motor in ((cal.left_forward, pair.left), (cal.right_forward, pair.right)):
        assert fit.r2 > 0.99
        assert fit.slope == pytest.approx(1.0 / motor.k_forward, rel=0.05)
    assert cal.right_forward.intercept > cal.left_forward.intercept   # the right motor's dead band


def test_a_non_finite_line_is_refused_by_the_command(tmp_path):
    """slope = nan is valid TOML; it would reach the motors as a NaN duty."""
    import subprocess
    import sys

    cal = Calibration(*(LinearFit(1.3, 0.05, 0.99),) * 4)
    save_calibration(tmp_path / "c.toml", cal)
    text = (tmp_path / "c.toml").read_text().replace("slope = 1.3", "slope = nan", 1)
    (tmp_path / "c.toml").write_text(text)
    result = subprocess.run([sys.executable, "-m", "mbot_lab.cli", "drive-square", "--loops", "1",
                             "--calibration", str(tmp_path / "c.toml")], capture_output=True, text=True,
                            timeout=60)
    assert result.returncode == 2
    assert result.stderr == (f"mbot-lab: {tmp_path / 'c.toml'}: [left.forward] slope must be a finite "
                             "number (got nan)\n")
