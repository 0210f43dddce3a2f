"""The whole stack over the emulated serial link: Pico and RPLidar emulators on ptys."""

import time

import pytest

from mbot_lab import messages as m
from mbot_lab.bus import Bus
from mbot_lab.config import RobotConfig
from mbot_lab.link.emulator import EmulatedRobot
from mbot_lab.sources.serial import SerialSource


@pytest.mark.reference
def test_slam_runs_end_to_end_over_the_serial_link():
    from mbot_lab.stack import Stack

    robot = RobotConfig()
    with EmulatedRobot(robot) as emu:
        bus = Bus()
        source = SerialSource(emu.serial_path, emu.lidar_path, robot=robot)
        try:
            source.attach(bus)
            stack = Stack(bus, robot, mode="slam", particles=100)
            faults = []
            stack.on_event = lambda text, level="info": faults.append(text) if level == "error" else None
            stack.teleop_nudge(0.2, 0.0)
            end = time.monotonic() + 2.0
            while time.monotonic() < end:
                source.step()
                stack.tick(source.utime)
            truth = emu.pico.true_pose
            assert truth.x > 0.25                               # teleop reached the Pico
            assert bus.counts[m.LIDAR] >= 6                     # ~5.5 scans/s
            assert bus.counts[m.ODOMETRY] >= 40                 # the Pico's odometry, 25 Hz
            assert bus.counts[m.SLAM_POSE] >= 5
            assert stack.pose is not None
            assert stack.pose.x == pytest.approx(truth.x, abs=0.08)
            assert abs(stack.pose.y) < 0.08
            assert not faults
        finally:
            source.close()


@pytest.mark.reference
def test_tui_session_opens_the_emulated_ports():
    from mbot_lab.cli import build_parser
    from mbot_lab.commands.tui import build_session

    with EmulatedRobot() as emu:
        args = build_parser().parse_args(["tui", "--serial", emu.serial_path,
                                          "--lidar", emu.lidar_path])
        runner = build_session(args)
        try:
            assert isinstance(runner.source, SerialSource)
            assert runner.source.name == f"serial:{emu.serial_path}"
            runner.stack.teleop_nudge(0.2, 0.0)
            end = time.monotonic() + 1.0
            while time.monotonic() < end:
                runner.step_once()
            assert emu.pico.true_pose.x > 0.05
            assert runner.bus.counts[m.MBOT_ENCODERS] > 10
        finally:
            runner.stop()


def test_the_lidar_sees_a_simulator_world():
    from mbot_lab.link.rplidar import RplidarDriver

    with EmulatedRobot(world="square") as emu:
        world = emu.world
        assert emu.pico.true_pose.x == world.start.x and emu.pico.true_pose.y == world.start.y
        driver = RplidarDriver(emu.lidar_path)
        driver.start()
        try:
            scans = []
            end = time.monotonic() + 1.5
            while time.monotonic() < end and len(scans) < 2:
                scans += driver.poll(0.01)
            scan = scans[-1]
            hits = scan.ranges[scan.ranges > 0]
            assert len(hits) > 300
            # The nearest return is the nearest wall (to within a cell of the world's grid).
            assert hits.min() == pytest.approx(world.clearance(world.start.x, world.start.y),
                                               abs=world.cell)
        finally:
            driver.stop()
