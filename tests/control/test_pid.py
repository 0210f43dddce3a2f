import pytest

from mbot_lab.control.pid import PID, PIDGains


def test_proportional_integral_and_limits():
    pid = PID(PIDGains(kp=2.0, ki=1.0, out_min=-1.0, out_max=1.0, integral_limit=0.05))
    assert pid.update(0.1, 0.1) == pytest.approx(2.0 * 0.1 + 1.0 * 0.01)
    for _ in range(100):
        out = pid.update(0.1, 0.1)
    assert pid.integral == pytest.approx(0.05)                 # clamped
    assert out == pytest.approx(0.2 + 0.05)
    assert pid.update(10.0, 0.1) == 1.0                         # output clamp
    pid.reset()
    assert pid.integral == 0.0 and pid.update(0.0, 0.1) == 0.0


def test_derivative_has_no_kick_and_is_filtered():
    raw = PID(PIDGains(kd=1.0))
    filtered = PID(PIDGains(kd=1.0, tf=0.1))
    assert raw.update(1.0, 0.01) == 0.0 and filtered.update(1.0, 0.01) == 0.0
    assert raw.update(2.0, 0.01) == pytest.approx(100.0)
    assert filtered.update(2.0, 0.01) == pytest.approx(100.0 * 0.01 / 0.11)


def test_integral_band_stops_windup_far_from_the_setpoint():
    pid = PID(PIDGains(ki=1.0, integral_band=0.1))
    pid.update(0.5, 0.1)
    assert pid.integral == 0.0
    pid.update(0.05, 0.1)
    assert pid.integral == pytest.approx(0.005)


def test_bad_step_is_refused():
    with pytest.raises(ValueError):
        PID(PIDGains(kp=1.0)).update(1.0, 0.0)
