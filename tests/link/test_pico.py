"""The Pico link through its real code against the emulated firmware on a pty."""

import errno
import os
import time
import warnings
from types import SimpleNamespace

import pytest
import serial

from mbot_lab import messages as m
from mbot_lab.bus import Bus
from mbot_lab.config import RobotConfig
from mbot_lab.link import ports
from mbot_lab.link.emulator import PicoEmulator
from mbot_lab.link.pico import PicoLink
from mbot_lab.link.ports import (LinkLost, PortBusy, PortNotFound, PortPermission,
                                 SerialPortError, find_pico_port, find_lidar_port)
from mbot_lab.sources import Source
from mbot_lab.sources.serial import SerialSource


def run(source, seconds):
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        source.step()


def until(predicate, poll, timeout=3.0):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        poll()
        if predicate():
            return True
    return False


@pytest.fixture
def pico():
    # The ideal kinematic robot, so the link's effect can be checked to the number.
    with PicoEmulator(RobotConfig(), dynamics="kinematic") as emu:
        yield emu


@pytest.fixture
def source(pico):
    src = SerialSource(pico.path, robot=RobotConfig())
    bus = Bus()
    src.attach(bus)
    src.bus = bus
    yield src
    src.close()


def test_serial_source_is_a_source(source):
    assert isinstance(source, Source)
    assert source.name.startswith("serial:")
    assert abs(source.utime - time.time() * 1e6) < 1e6


def test_teleop_moves_the_emulated_robot(pico, source):
    seen = {m.MBOT_ENCODERS: [], m.ODOMETRY: [], m.MBOT_IMU: []}
    for ch, lst in seen.items():
        source.bus.subscribe(ch, lst.append)
    source.bus.publish(m.MBOT_MOTOR_COMMAND, m.MotorCommand(0, 0.3, 0.0))
    run(source, 0.6)
    pose = pico.true_pose
    assert 0.08 < pose.x < 0.3 and abs(pose.y) < 1e-6
    assert len(seen[m.MBOT_ENCODERS]) >= 8           # 25 Hz
    last = seen[m.MBOT_ENCODERS][-1]
    assert last.left_ticks > 100 and last.right_ticks > 100
    assert sum(e.left_delta for e in seen[m.MBOT_ENCODERS]) == last.left_ticks
    odo = seen[m.ODOMETRY][-1]
    assert isinstance(odo, m.Pose2D) and odo.x == pytest.approx(pose.x, abs=0.03)
    assert abs(odo.utime - time.time() * 1e6) < 0.5e6     # stamped with the host's clock
    source.bus.publish(m.MBOT_MOTOR_COMMAND, m.MotorCommand(0, 0.0, 1.5))
    run(source, 0.5)
    assert pico.true_pose.theta > 0.3
    assert seen[m.MBOT_IMU][-1].gyro[2] == pytest.approx(1.5, rel=0.05)  # rad/s on the bus


def test_wheel_pwm_commands_and_dead_band(pico, source):
    source.bus.publish(m.MBOT_MOTOR_PWM_CMD, m.WheelDuty(0, 0.5, -0.5))
    assert until(lambda: pico.wheel_speeds[0] > 0, source.step)
    left, right = pico.wheel_speeds
    assert left == pytest.approx(0.5 * 0.662) and right == pytest.approx(-0.5 * 0.662)
    source.bus.publish(m.MBOT_MOTOR_PWM_CMD, m.WheelDuty(0, 0.05, 0.05))  # 0.033 m/s < 0.065
    assert until(lambda: pico.wheel_speeds == (0.0, 0.0), source.step)


def test_watchdog_stops_the_robot_when_timesync_stops(pico, source):
    source.bus.publish(m.MBOT_MOTOR_COMMAND, m.MotorCommand(0, 0.2, 0.0))
    assert until(lambda: pico.wheel_speeds[0] > 0, source.step)
    source.link.timesync_enabled = False
    t0 = time.monotonic()
    assert until(lambda: pico.wheel_speeds == (0.0, 0.0), source.step, timeout=2.5)
    assert 0.6 < time.monotonic() - t0 < 2.0          # ~1 s after the last TIMESYNC
    assert not pico.comms_ok
    x = pico.true_pose.x
    counts = dict(source.bus.counts)
    run(source, 0.3)
    assert pico.true_pose.x == x                        # stopped
    assert source.bus.counts[m.MBOT_ENCODERS] == counts.get(m.MBOT_ENCODERS, 0)  # and quiet
    # Like the firmware, the Pico keeps its last command: TIMESYNC alone makes it drive again.
    source.link.timesync_enabled = True
    assert until(lambda: pico.wheel_speeds[0] > 0, source.step)


@pytest.mark.reference
def test_the_simulators_robot_behind_the_link():
    """Default dynamics: the simulator's firmware loop, mismatched motors with lag, encoders."""
    with PicoEmulator(RobotConfig()) as pico:
        assert pico.dynamics == "sim"
        src = SerialSource(pico.path)
        bus = Bus()
        src.attach(bus)
        try:
            bus.publish(m.MBOT_MOTOR_COMMAND, m.MotorCommand(0, 0.3, 0.0))
            run(src, 1.0)
            left, right = pico.wheel_speeds
            assert 0.2 < left < 0.4 and 0.2 < right < 0.4     # the sim's PIDs track 0.3 m/s
            assert 0.15 < pico.true_pose.x < 0.35
            bus.publish(m.MBOT_MOTOR_PWM_CMD, m.WheelDuty(0, 0.5, 0.5))
            run(src, 0.5)
            left, right = pico.wheel_speeds
            assert left > right > 0.2          # the default motor pair is mismatched on purpose
            src.link.timesync_enabled = False
            assert until(lambda: max(map(abs, pico.wheel_speeds)) < 0.01, src.step, timeout=2.5)
        finally:
            src.close()


def test_garbled_byte_stream_does_not_stop_the_link():
    with PicoEmulator(garble=0.003, seed=3, dynamics="kinematic") as pico:
        link = PicoLink(pico.path)
        try:
            got = []
            end = time.monotonic() + 1.2
            while time.monotonic() < end:
                got += link.poll(0.01)
                pico.inject(b"\xff\xfe\x30\x00\xcf" + os.urandom(5))  # headers of nothing
            assert link.connected
            assert len(got) > 60                 # ~25 Hz × 6 topics, most of them intact
            assert link.errors["bad_checksum"] + link.errors["bad_length_checksum"] > 0
            assert link.errors["garbage_bytes"] > 0
            assert pico.stats["garbled_bytes"] > 0
        finally:
            link.close()


def test_pulled_cable_is_reopened_with_a_stop(pico):
    link = PicoLink(pico.path, reconnect_interval=0.05)
    try:
        link.send_velocity(0.2, 0.0)
        assert until(lambda: pico.wheel_speeds[0] > 0, lambda: link.poll(0.01))
        pico.unplug()
        with pytest.warns(UserWarning, match="lost the Pico"):
            assert until(lambda: not link.connected, lambda: link.poll(0.01), timeout=1.0)
        assert not link.send_velocity(0.3, 0.0)      # dropped while the link is down
        assert link.stats["commands_dropped"] >= 1
        time.sleep(0.1)
        pico.replug()
        with pytest.warns(UserWarning, match="reconnected"):
            assert until(lambda: link.connected, lambda: link.poll(0.01), timeout=2.0)
        assert link.stats["reconnects"] == 1
        # The first thing the Pico hears after the reconnect is a stop, so it does not resume
        # the forward command it still holds.
        assert until(lambda: pico.wheel_speeds == (0.0, 0.0), lambda: link.poll(0.01))
        assert pico.command == (0.0, 0.0)
        assert pico.comms_ok
    finally:
        link.close()


def test_pulled_cable_that_stays_out_is_one_sentence(pico):
    link = PicoLink(pico.path, reconnect_interval=0.05, reconnect_timeout=0.3)
    pico.unplug()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        with pytest.raises(LinkLost) as info:
            until(lambda: False, lambda: link.poll(0.01), timeout=2.0)
    text = str(info.value)
    assert "went away" in text and "\n" not in text and pico.path in text
    link.close()


def test_missing_port_is_one_sentence(tmp_path):
    with pytest.raises(PortNotFound, match="does not exist"):
        PicoLink(str(tmp_path / "ttyACM7"))


def test_busy_port_is_one_sentence(pico):
    first = PicoLink(pico.path)
    try:
        with pytest.raises(PortBusy, match="busy"):
            PicoLink(pico.path)
    finally:
        first.close()


def test_permission_error_names_dialout(tmp_path):
    device = tmp_path / "ttyACM0"
    device.write_text("")

    def denied(*args, **kwargs):
        raise serial.SerialException(errno.EACCES, f"could not open port {device}: "
                                     "[Errno 13] Permission denied")

    with pytest.raises(PortPermission, match="dialout") as info:
        PicoLink(str(device), opener=denied)
    assert "\n" not in str(info.value)


def test_auto_discovery(monkeypatch):
    def port(device, vid):
        return SimpleNamespace(device=device, vid=vid)

    assert find_pico_port(exists=lambda p: p == "/dev/mbot_lcm", comports=lambda: []) == \
        "/dev/mbot_lcm"
    picos = [port("/dev/ttyACM1", 0x2E8A), port("/dev/ttyACM0", 0x2E8A), port("/dev/ttyS0", None)]
    assert find_pico_port(exists=lambda p: False, comports=lambda: picos) == "/dev/ttyACM1"
    other = [port("/dev/ttyACM3", 0x1234)]
    assert find_pico_port(exists=lambda p: False, comports=lambda: other) == "/dev/ttyACM3"
    with pytest.raises(PortNotFound, match="no MBot Pico found"):
        find_pico_port(exists=lambda p: False, comports=lambda: [port("/dev/ttyS0", None)])
    lidar = [port("/dev/ttyUSB1", 0x10C4), port("/dev/ttyUSB0", 0x0403)]
    assert find_lidar_port(exists=lambda p: False, comports=lambda: lidar) == "/dev/ttyUSB1"
    with pytest.raises(PortNotFound, match="no RPLidar found"):
        find_lidar_port(exists=lambda p: False, comports=lambda: [])
    monkeypatch.setattr(ports, "find_pico_port", lambda: (_ for _ in ()).throw(
        PortNotFound("no MBot Pico found")))
    import mbot_lab.link.pico as pico_module
    monkeypatch.setattr(pico_module, "find_pico_port", ports.find_pico_port)
    with pytest.raises(PortNotFound):
        PicoLink("auto")


def test_loopback_url_reads_back_our_own_frames_and_does_not_republish_them():
    src = SerialSource("loop://", robot=RobotConfig())
    bus = Bus()
    src.attach(bus)
    seen = []
    bus.subscribe_all(lambda ch, msg: seen.append(ch))
    bus.publish(m.MBOT_MOTOR_COMMAND, m.MotorCommand(0, 0.1, 0.2))
    echoed = src.link.poll()
    names = [w.name for w in echoed]
    assert names[:3] == ["MBOT_VEL_CMD", "MBOT_MOTOR_PWM_CMD", "MBOT_TIMESYNC"]  # stop, then sync
    assert echoed[-1].name == "MBOT_VEL_CMD" and echoed[-1].fields["wz"] == pytest.approx(0.2)
    src.link.send_velocity(0.0, 0.0)
    src.step()
    assert seen == [m.MBOT_MOTOR_COMMAND]       # host topics are never put back on the bus
    src.close()


@pytest.mark.reference
def test_legacy_firmware(tmp_path):
    with PicoEmulator(legacy=True) as pico:
        src = SerialSource(pico.path, legacy=True)
        bus = Bus()
        src.attach(bus)
        enc = []
        bus.subscribe(m.MBOT_ENCODERS, enc.append)
        bus.publish(m.MBOT_MOTOR_COMMAND, m.MotorCommand(0, 0.25, 0.0))
        run(src, 0.5)
        assert pico.received["MBOT_MOTOR_COMMAND"] >= 1 and pico.received["MBOT_TIMESYNC"] >= 1
        assert pico.true_pose.x > 0.05
        assert enc and enc[-1].left_ticks > 0 and enc[-1].delta_time == 0
        with pytest.raises(SerialPortError, match="no wheel PWM"):
            bus.publish(m.MBOT_MOTOR_PWM_CMD, m.WheelDuty(0, 0.1, 0.1))
        src.close()


def test_close_commands_a_stop_and_releases_the_port(pico, source):
    source.bus.publish(m.MBOT_MOTOR_COMMAND, m.MotorCommand(0, 0.2, 0.0))
    assert until(lambda: pico.wheel_speeds[0] > 0, source.step)
    source.close()
    assert until(lambda: pico.wheel_speeds == (0.0, 0.0), lambda: time.sleep(0.01))
    assert not source.step()
    again = PicoLink(pico.path)          # the port is free again (not busy)
    again.close()
