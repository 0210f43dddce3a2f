"""Emulators of the Pico firmware and of the RPLidar A1, for tests and for a robot-free TUI.

Each emulator plays its device on one end of a pseudo-terminal (``os.openpty``) in a thread of its
own; the host opens the other end by path, exactly as it would open ``/dev/mbot_lcm`` or
``/dev/ttyUSB0``. The path is a symlink in a private temporary directory (like the udev names on
the robot), so `unplug()` / `replug()` can pull and re-insert the "cable": the pty disappears, the
host's reads fail, and a new pty appears under the same name.

`PicoEmulator` behaves like the firmware's main loop: nothing is sent until a TIMESYNC arrives;
then, at the control rate (25 Hz, the F24 firmware), it integrates the robot from the latest
command and writes ENCODERS, ODOMETRY, IMU (and, for the MBot Classic firmware, VEL, MOTOR_VEL,
MOTOR_PWM). After 1 s without TIMESYNC it stops the motors and goes quiet — keeping the last
command, as the firmware does, which is why the host sends a stop when it reconnects.

The robot is a differential-drive kinematic model with the `RobotConfig`'s wheel radii, wheelbase,
encoder resolution and speed limits: wheel speed = duty · max_wheel_speed (zero inside the dead
band of min_wheel_speed) for PWM commands, v ∓ ω·b/2 for body commands; pose by midpoint
integration, Δs = (ΔsR + ΔsL)/2, Δθ = (ΔsR − ΔsL)/b.

`RplidarEmulator` answers STOP, RESET, SCAN, GET_INFO, GET_HEALTH and SET_MOTOR_PWM and streams
standard-scan nodes at ``rate_hz · beams`` samples per second, with ranges ray-cast from a pose
(normally the Pico emulator's true pose) against line-segment walls.

Both take ``garble`` (probability that a byte they write is replaced by a random one, seeded) to
test the host's resynchronisation.
"""

from __future__ import annotations

import math
import os
import select
import shutil
import tempfile
import threading
import time
import tty
from collections import Counter
from typing import Callable

import numpy as np

from mbot_lab.config import RobotConfig
from mbot_lab.control.kinematics import wheel_travel
from mbot_lab.geometry import Pose2D, wrap_angle
from mbot_lab.link import rplidar as rp
from mbot_lab.link.topics import MessageDecoder, encode_message, table

# --- the "cable": a pty with a stable name -----------------------------------------------------


class PtyCable:
    """One end for the device (``master`` fd), one path for the host (a symlink to the slave)."""

    def __init__(self, name: str) -> None:
        self._dir = tempfile.mkdtemp(prefix=f"mbot-lab-emu-{os.getpid()}-")
        self.path = os.path.join(self._dir, name)
        self.master: int | None = None
        self._slave: int | None = None
        self.plug()

    @property
    def plugged(self) -> bool:
        return self.master is not None

    def plug(self) -> None:
        if self.master is not None:
            return
        master, slave = os.openpty()
        tty.setraw(slave)  # binary clean: no echo, no CR/LF translation
        os.set_blocking(master, False)
        self.master, self._slave = master, slave
        os.symlink(os.ttyname(slave), self.path)

    def unplug(self) -> None:
        if self.master is None:
            return
        try:
            os.unlink(self.path)
        except FileNotFoundError:
            pass
        for fd in (self.master, self._slave):
            try:
                os.close(fd)
            except OSError:
                pass
        self.master = self._slave = None

    def close(self) -> None:
        self.unplug()
        shutil.rmtree(self._dir, ignore_errors=True)

    def write(self, data: bytes) -> int:
        """Write what fits (a device whose host does not read drops data); bytes written."""
        if self.master is None or not data:
            return 0
        try:
            return os.write(self.master, data)
        except (BlockingIOError, OSError):
            return 0

    def read(self) -> bytes:
        if self.master is None:
            return b""
        try:
            return os.read(self.master, 65536)
        except (BlockingIOError, OSError):
            return b""


class _Device:
    """A thread that serves one pty: `_on_bytes` for input, `_on_tick` every `period` seconds."""

    period = 0.01

    def __init__(self, name: str, *, garble: float = 0.0, seed: int = 0) -> None:
        self.cable = PtyCable(name)
        self.garble = garble
        self.rng = np.random.default_rng(seed)
        self.lock = threading.RLock()
        self.stats: Counter[str] = Counter()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    @property
    def path(self) -> str:
        return self.cable.path

    def start(self) -> "_Device":
        self._thread = threading.Thread(target=self._run, name=type(self).__name__, daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
            self._thread = None
        self.cable.close()

    close = stop

    def __enter__(self):
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()

    def unplug(self) -> None:
        with self.lock:
            self.cable.unplug()
            self._on_unplug()

    def replug(self) -> None:
        with self.lock:
            self.cable.plug()

    def inject(self, data: bytes) -> None:
        """Write raw bytes into the stream (garbage, half frames)."""
        with self.lock:
            self.cable.write(data)

    def send(self, data: bytes) -> None:
        if self.garble > 0 and data:
            arr = np.frombuffer(data, dtype=np.uint8).copy()
            hit = self.rng.random(arr.size) < self.garble
            arr[hit] = self.rng.integers(0, 256, int(hit.sum()), dtype=np.uint8)
            self.stats["garbled_bytes"] += int(hit.sum())
            data = arr.tobytes()
        written = self.cable.write(data)
        if written < len(data):
            self.stats["dropped_bytes"] += len(data) - written

    def _run(self) -> None:
        next_tick = time.monotonic()
        while not self._stop.is_set():
            wait = max(0.0, next_tick - time.monotonic())
            fd = self.cable.master
            if fd is None:
                self._stop.wait(min(wait, 0.01) or 0.001)
            else:
                try:
                    ready, _, _ = select.select([fd], [], [], wait)
                except (OSError, ValueError):  # unplugged under our feet
                    ready = []
                if ready:
                    with self.lock:
                        data = self.cable.read()
                    if data:
                        self._on_bytes(data)
            now = time.monotonic()
            if now >= next_tick:
                with self.lock:
                    self._on_tick(now)
                next_tick += self.period
                if next_tick < now:
                    next_tick = now + self.period

    def _on_bytes(self, data: bytes) -> None:
        raise NotImplementedError

    def _on_tick(self, now: float) -> None:
        raise NotImplementedError

    def _on_unplug(self) -> None:
        pass


# --- the Pico ----------------------------------------------------------------------------------


class DiffDriveModel:
    """Ideal differential drive: wheel speeds [m/s] in, pose and encoder ticks out."""

    def __init__(self, robot: RobotConfig, pose: Pose2D = Pose2D(0.0, 0.0, 0.0)) -> None:
        self.robot = robot
        self.x, self.y, self.theta = pose.x, pose.y, pose.theta
        self.v_left = self.v_right = 0.0
        self._ticks = np.zeros(2)  # fractional counts, left and right

    def set_wheels(self, v_left: float, v_right: float) -> None:
        vmax = self.robot.max_wheel_speed
        self.v_left = float(np.clip(v_left, -vmax, vmax))
        self.v_right = float(np.clip(v_right, -vmax, vmax))

    def step(self, dt: float) -> tuple[int, int]:
        """Integrate `dt` [s]; returns the encoder tick deltas (left, right)."""
        r = self.robot
        ds_l, ds_r = self.v_left * dt, self.v_right * dt
        ds, dtheta = (ds_r + ds_l) / 2.0, (ds_r - ds_l) / r.wheelbase
        heading = self.theta + dtheta / 2.0
        self.x += ds * math.cos(heading)
        self.y += ds * math.sin(heading)
        self.theta = float(wrap_angle(self.theta + dtheta))
        before = np.floor(self._ticks)
        self._ticks += (ds_l * r.ticks_per_meter("left") * r.encoder_polarity_left,
                        ds_r * r.ticks_per_meter("right") * r.encoder_polarity_right)
        delta = np.floor(self._ticks) - before
        return int(delta[0]), int(delta[1])

    @property
    def ticks(self) -> tuple[int, int]:
        t = np.floor(self._ticks)
        return int(t[0]), int(t[1])

    def set_ticks(self, left: int, right: int) -> None:
        self._ticks[:] = (left, right)

    @property
    def pose(self) -> Pose2D:
        return Pose2D(self.x, self.y, self.theta)


class SimDynamics:
    """The simulator's robot: its firmware loop (`mbot_lab.sim.pico.SimPico`, with the reference
    controllers and odometry from the registry), its motor models (dead band, saturation, lag,
    left/right mismatch: `mbot_lab.sim.motors`) and its encoders (`mbot_lab.sim.sensors`).

    The pose is integrated from the motors' surface speeds like `DiffDriveModel` (no walls).
    """

    def __init__(self, robot: RobotConfig, pose: Pose2D, *, registry=None, motors=None) -> None:
        from mbot_lab.components import REFERENCE
        from mbot_lab.sim.motors import Motor, MotorPair
        from mbot_lab.sim.pico import SimPico
        from mbot_lab.sim.sensors import Encoders

        self.robot = robot
        self.outbox: list[tuple[str, object]] = []
        self.pico = SimPico(robot, lambda channel, msg: self.outbox.append((channel, msg)),
                            registry=registry or REFERENCE)
        pair = motors or MotorPair()
        self.left, self.right = Motor(pair.left), Motor(pair.right)
        self.encoders = Encoders(robot)
        self.kinematics = DiffDriveModel(robot, pose)

    def command(self, mode: str, value: tuple[float, float], pico_us: int) -> None:
        from mbot_lab import messages as m

        a, b = float(value[0]), float(value[1])
        if mode == "vel":
            self.pico.command_velocity(m.MotorCommand(pico_us, a, b), pico_us)
        elif mode == "pwm":
            self.pico.command_pwm(m.WheelDuty(pico_us, a, b), pico_us)
        else:
            self.pico.command_wheel_speeds(m.WheelSpeeds(pico_us, a, b), pico_us)

    def step(self, dt: float, pico_us: int, motors_on: bool) -> list[tuple[str, object]]:
        """One control tick; the firmware loop's messages (stamped with Pico time)."""
        from mbot_lab import messages as m

        r = self.robot
        v_left, v_right = self.left.step(dt), self.right.step(dt)
        self.encoders.turn(v_left / r.wheel_radius_left, v_right / r.wheel_radius_right, dt)
        self.kinematics.v_left, self.kinematics.v_right = v_left, v_right
        self.kinematics.step(dt)
        omega = (v_right - v_left) / r.wheelbase
        imu = m.Imu(pico_us, np.array([0.0, 0.0, omega]), np.array([0.0, 0.0, 9.80665]),
                    np.array([0.0, 0.0, self.kinematics.theta]))
        self.outbox.clear()
        duties = self.pico.tick(pico_us, self.encoders.read(), imu)
        self.left.duty, self.right.duty = duties if motors_on else (0.0, 0.0)
        return list(self.outbox)

    @property
    def wheel_speeds(self) -> tuple[float, float]:
        return self.left.speed, self.right.speed


class PicoEmulator(_Device):
    """The Pico firmware on a pty.

    Args:
        robot: geometry, encoder resolution, speed limits, control rate, gyro units.
        legacy: play the F22–W23 firmware (its topics) instead of the MBot Classic firmware.
        watchdog: [s] without TIMESYNC after which the motors stop (MBOT_TIMEOUT_US = 1 s).
        garble: probability that an outgoing byte is replaced by a random one.
        pose: the robot's start pose.
        dynamics: ``"sim"`` — the simulator's firmware loop, motors and encoders (`SimDynamics`);
            ``"kinematic"`` — the ideal `DiffDriveModel` (exact, for tests of the link itself).
    """

    def __init__(self, robot: RobotConfig | None = None, *, legacy: bool = False,
                 watchdog: float = 1.0, garble: float = 0.0, seed: int = 0,
                 pose: Pose2D = Pose2D(0.0, 0.0, 0.0), name: str = "mbot_lcm",
                 dynamics: str = "sim", registry=None) -> None:
        super().__init__(name, garble=garble, seed=seed)
        self.robot = robot or RobotConfig()
        self.legacy = legacy
        self.topics = table(legacy)
        self.period = 1.0 / self.robot.control_rate_hz
        self.watchdog = watchdog
        if dynamics not in ("sim", "kinematic"):
            raise ValueError(f"unknown dynamics {dynamics!r}: 'sim' or 'kinematic'")
        self.dynamics = dynamics
        self.sim = SimDynamics(self.robot, pose, registry=registry) if dynamics == "sim" else None
        self.model = self.sim.kinematics if self.sim is not None else DiffDriveModel(self.robot, pose)
        self.decoder = MessageDecoder(self.topics)
        self.received: Counter[str] = Counter()
        """Messages received from the host, by topic name."""
        self.mode = "vel"
        self.command = (0.0, 0.0)   # (vx, wz), (pwm_l, pwm_r) or (ω_l, ω_r) by mode
        self.comms_ok = False
        self.odometry = Pose2D(0.0, 0.0, 0.0)
        self._t0 = time.monotonic()
        self._offset = 0
        self._last_sync = -math.inf
        self._last_utime = 0
        self._last_tick = 0.0

    # What tests look at.
    @property
    def true_pose(self) -> Pose2D:
        with self.lock:
            return self.model.pose

    @property
    def wheel_speeds(self) -> tuple[float, float]:
        """Surface speeds of the wheels [m/s]."""
        with self.lock:
            if self.sim is not None:
                return self.sim.wheel_speeds
            return self.model.v_left, self.model.v_right

    def _pico_us(self) -> int:
        return int((time.monotonic() - self._t0) * 1e6)

    def _on_bytes(self, data: bytes) -> None:
        for msg in self.decoder.feed(data):
            with self.lock:
                self._handle(msg)

    def _handle(self, msg) -> None:
        f = msg.fields
        name = msg.name
        self.received[name] += 1
        if name == "MBOT_TIMESYNC":
            self._offset = int(f["utime"]) - self._pico_us()
            self._last_sync = time.monotonic()
            self.comms_ok = True
        elif name in ("MBOT_VEL_CMD", "MBOT_MOTOR_COMMAND"):
            self.mode = "vel"
            self.command = ((f["vx"], f["wz"]) if "vx" in f else (f["trans_v"], f["angular_v"]))
        elif name == "MBOT_MOTOR_PWM_CMD":
            self.mode = "pwm"
            self.command = (f["pwm"][0], f["pwm"][1])
        elif name == "MBOT_MOTOR_VEL_CMD":
            self.mode = "wheel_vel"
            self.command = (f["velocity"][0], f["velocity"][1])
        elif name in ("MBOT_ODOMETRY_RESET", "RESET_ODOMETRY"):
            self.odometry = Pose2D(f["x"], f["y"], f["theta"])
        elif name in ("MBOT_ENCODERS_RESET", "RESET_ENCODERS"):
            ticks = f["ticks"][:2] if "ticks" in f else (f["leftticks"], f["rightticks"])
            self.model.set_ticks(*ticks)

    def _wheel_targets(self) -> tuple[float, float]:
        r = self.robot
        a, b = self.command
        if self.mode == "vel":
            return a - b * r.wheelbase / 2.0, a + b * r.wheelbase / 2.0
        if self.mode == "wheel_vel":
            return a * r.wheel_radius_left, b * r.wheel_radius_right
        speeds = []
        for duty in (a, b):
            v = float(np.clip(duty, -1.0, 1.0)) * r.max_wheel_speed
            speeds.append(0.0 if abs(v) < r.min_wheel_speed else v)
        return speeds[0], speeds[1]

    def _on_tick(self, now: float) -> None:
        if now - self._last_sync > self.watchdog:
            self.comms_ok = False
        # Integrate over the time that really passed (a loaded machine delays ticks), so the
        # emulated robot keeps up with the wall clock the host runs on.
        dt = min(max(now - self._last_tick, 0.0), 0.2) if self._last_tick else self.period
        self._last_tick = now
        if self.sim is not None:
            self._sim_tick(dt)
            return
        self.model.set_wheels(*(self._wheel_targets() if self.comms_ok else (0.0, 0.0)))
        d_left, d_right = self.model.step(dt)
        self._integrate_odometry(d_left, d_right)
        if not self.comms_ok:
            return
        utime = self._pico_us() + self._offset
        delta_time = utime - self._last_utime if self._last_utime else int(dt * 1e6)
        self._last_utime = utime
        self.send(b"".join(self._frames(utime, d_left, d_right, delta_time)))

    # Channel of the simulated firmware loop → topic name on the wire.
    _SIM_TOPICS = {"MBOT_ENCODERS": "MBOT_ENCODERS", "ODOMETRY": "MBOT_ODOMETRY",
                   "MBOT_IMU": "MBOT_IMU", "MBOT_VEL": "MBOT_VEL", "MBOT_MOTOR_VEL": "MBOT_MOTOR_VEL",
                   "MBOT_MOTOR_PWM": "MBOT_MOTOR_PWM"}
    _SIM_TOPICS_LEGACY = {"MBOT_ENCODERS": "MBOT_ENCODERS", "ODOMETRY": "ODOMETRY",
                          "MBOT_IMU": "MBOT_IMU"}

    def _sim_tick(self, dt: float) -> None:
        import dataclasses

        pico_us = self._pico_us()
        # The firmware holds its last command for as long as TIMESYNC keeps coming (and across
        # a watchdog stop); the simulated loop expects it repeated, so repeat it.
        self.sim.command(self.mode, self.command, pico_us)
        out = self.sim.step(dt, pico_us, self.comms_ok)
        if not self.comms_ok:
            return
        names = self._SIM_TOPICS_LEGACY if self.legacy else self._SIM_TOPICS
        frames = []
        for channel, msg in out:
            name = names.get(channel)
            if name is None:
                continue
            topic = self.topics[name]
            msg = dataclasses.replace(msg, utime=pico_us + self._offset)
            frames.append(encode_message(topic, topic.from_message(msg, self.robot)))
        self.send(b"".join(frames))

    def _integrate_odometry(self, d_left: int, d_right: int) -> None:
        r = self.robot
        ds_l, ds_r = wheel_travel(d_left, d_right, r)
        ds, dtheta = (ds_r + ds_l) / 2.0, (ds_r - ds_l) / r.wheelbase
        o = self.odometry
        heading = o.theta + dtheta / 2.0
        self.odometry = Pose2D(o.x + ds * math.cos(heading), o.y + ds * math.sin(heading),
                               float(wrap_angle(o.theta + dtheta)))

    def _frames(self, utime: int, d_left: int, d_right: int, delta_time: int):
        from mbot_lab import messages as m

        t, r, model = self.topics, self.robot, self.model
        left, right = model.ticks
        enc = m.Encoders(utime, left, right, d_left, d_right, delta_time)
        odo = Pose2D(self.odometry.x, self.odometry.y, self.odometry.theta, utime)
        omega = (model.v_right - model.v_left) / r.wheelbase
        imu = m.Imu(utime, np.array([0.0, 0.0, omega]), np.array([0.0, 0.0, 9.81]),
                    np.array([0.0, 0.0, model.theta]))
        if self.legacy:
            yield encode_message(t["MBOT_ENCODERS"], t["MBOT_ENCODERS"].from_message(enc, r))
            yield encode_message(t["ODOMETRY"], t["ODOMETRY"].from_message(odo, r))
            yield encode_message(t["MBOT_IMU"], t["MBOT_IMU"].from_message(imu, r))
            return
        vel = m.MotorCommand(utime, (model.v_left + model.v_right) / 2.0, omega)
        wheel = m.WheelSpeeds(utime, model.v_left / r.wheel_radius_left,
                              model.v_right / r.wheel_radius_right)
        duty = m.WheelDuty(utime, model.v_left / r.max_wheel_speed,
                           model.v_right / r.max_wheel_speed)
        for name, msg in (("MBOT_ENCODERS", enc), ("MBOT_ODOMETRY", odo), ("MBOT_IMU", imu),
                          ("MBOT_VEL", vel), ("MBOT_MOTOR_VEL", wheel), ("MBOT_MOTOR_PWM", duty)):
            yield encode_message(t[name], t[name].from_message(msg, r))

    def _on_unplug(self) -> None:
        self.decoder.reset()


# --- the RPLidar -------------------------------------------------------------------------------


def box_world(width: float = 4.0, height: float = 3.0) -> np.ndarray:
    """Walls of a width × height room centred on the origin, plus a 0.4 m box: (M, 4) x0 y0 x1 y1."""
    w, h = width / 2.0, height / 2.0
    walls = [(-w, -h, w, -h), (w, -h, w, h), (w, h, -w, h), (-w, h, -w, -h)]
    bx, by, s = 0.8, 0.5, 0.2
    walls += [(bx - s, by - s, bx + s, by - s), (bx + s, by - s, bx + s, by + s),
              (bx + s, by + s, bx - s, by + s), (bx - s, by + s, bx - s, by - s)]
    return np.asarray(walls, dtype=float)


def world_walls(world) -> np.ndarray:
    """The edges of a simulator world's wall rectangles (`mbot_lab.sim.worlds.World`), (4K, 4)."""
    rects = world.rectangles()
    x0, y0, x1, y1 = rects.T
    return np.concatenate([np.stack(edge, axis=1) for edge in (
        (x0, y0, x1, y0), (x1, y0, x1, y1), (x1, y1, x0, y1), (x0, y1, x0, y0))])


def raycast(origin_x: float, origin_y: float, directions: np.ndarray, walls: np.ndarray,
            max_range: float) -> np.ndarray:
    """Distance [m] along each direction (N,) [rad] to the nearest wall; inf beyond max_range."""
    d = np.stack([np.cos(directions), np.sin(directions)], axis=1)[:, None, :]   # (N, 1, 2)
    a = walls[None, :, 0:2]
    e = (walls[:, 2:4] - walls[:, 0:2])[None, :, :]                              # (1, M, 2)
    o = np.array([origin_x, origin_y])[None, None, :]
    denom = d[..., 0] * e[..., 1] - d[..., 1] * e[..., 0]                          # (N, M)
    ao = a - o
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (ao[..., 0] * e[..., 1] - ao[..., 1] * e[..., 0]) / denom
        u = (ao[..., 0] * d[..., 1] - ao[..., 1] * d[..., 0]) / denom
    hit = (np.abs(denom) > 1e-12) & (t > 0) & (u >= 0) & (u <= 1)
    dist = np.where(hit, t, np.inf).min(axis=1)
    return np.where(dist <= max_range, dist, np.inf)


class RplidarEmulator(_Device):
    """An RPLidar A1 on a pty.

    Args:
        pose: callable returning the lidar's world pose (e.g. ``pico.true_pose`` via a lambda).
        walls: (M, 4) wall segments [m]; default `box_world()`.
        rate_hz, beams: revolutions per second and samples per revolution.
        bad_descriptors: how many scan requests to answer with a descriptor preceded by stale
            node bytes (the A1's behaviour after an unclean stop).
        garble: probability that an outgoing byte is replaced by a random one.
    """

    period = 0.01

    def __init__(self, pose: Callable[[], Pose2D] | None = None, *, walls: np.ndarray | None = None,
                 rate_hz: float = 5.5, beams: int = 360, max_range: float = 12.0,
                 bad_descriptors: int = 0, garble: float = 0.0, seed: int = 1,
                 name: str = "rplidar") -> None:
        super().__init__(name, garble=garble, seed=seed)
        self.pose = pose or (lambda: Pose2D(0.0, 0.0, 0.0))
        self.walls = box_world() if walls is None else np.asarray(walls, dtype=float)
        self.rate_hz = rate_hz
        self.beams = beams
        self.max_range = max_range
        self.bad_descriptors = bad_descriptors
        self.scanning = False
        self.motor_pwm = 0
        self.requests: Counter[str] = Counter()
        self._cmd = bytearray()
        self._index = 0
        self._last = time.monotonic()

    def _on_bytes(self, data: bytes) -> None:
        with self.lock:
            self._cmd += data
            self._parse_requests()

    def _parse_requests(self) -> None:
        buf = self._cmd
        while True:
            start = buf.find(rp.SYNC)
            if start < 0:
                buf.clear()
                return
            del buf[:start]
            if len(buf) < 2:
                return
            cmd = buf[1]
            if cmd & 0x80:  # has a payload: size, payload, checksum
                if len(buf) < 3 or len(buf) < 4 + buf[2]:
                    return
                size = buf[2]
                packet = bytes(buf[:4 + size])
                del buf[:4 + size]
                if rp.request(cmd, packet[3:3 + size]) != packet:
                    self.requests["bad_checksum"] += 1
                    continue
                if cmd == rp.CMD_SET_MOTOR_PWM and size == 2:
                    self.motor_pwm = int.from_bytes(packet[3:5], "little")
                    self.requests["SET_MOTOR_PWM"] += 1
                continue
            del buf[:2]
            self._request(cmd)

    def _request(self, cmd: int) -> None:
        if cmd == rp.CMD_STOP:
            self.requests["STOP"] += 1
            self.scanning = False
        elif cmd == rp.CMD_RESET:
            self.requests["RESET"] += 1
            self.scanning = False
        elif cmd in (rp.CMD_SCAN, rp.CMD_FORCE_SCAN):
            self.requests["SCAN"] += 1
            stale = b""
            if self.bad_descriptors > 0:
                self.bad_descriptors -= 1
                stale = b"".join(rp.encode_node(10.0 * i, 1000.0, 40, False) for i in range(3))
            self.send(stale + rp.SCAN_DESCRIPTOR)
            self.scanning = True
            self._index = 0
            self._last = time.monotonic()
        elif cmd == rp.CMD_GET_HEALTH:
            self.requests["GET_HEALTH"] += 1
            self.send(bytes((0xA5, 0x5A, 0x03, 0, 0, 0, 0x06, 0, 0, 0)))
        elif cmd == rp.CMD_GET_INFO:
            self.requests["GET_INFO"] += 1
            self.send(bytes((0xA5, 0x5A, 0x14, 0, 0, 0, 0x04, 0x18, 0x1D, 0x01, 0x07))
                      + bytes(range(16)))

    def _on_tick(self, now: float) -> None:
        if not self.scanning:
            self._last = now
            return
        n = int((now - self._last) * self.rate_hz * self.beams)
        if n <= 0:
            return
        self._last += n / (self.rate_hz * self.beams)
        index = self._index + np.arange(n)
        self._index += n
        step = 360.0 / self.beams
        angles = (index % self.beams) * step          # clockwise sensor angle [deg]
        pose = self.pose()
        directions = pose.theta + (2.0 * math.pi - np.radians(angles))
        ranges = raycast(pose.x, pose.y, directions, self.walls, self.max_range)
        nodes = []
        for k, angle, rng in zip(index, angles, ranges):
            ok = math.isfinite(rng)
            nodes.append(rp.encode_node(angle, rng * 1000.0 if ok else 0.0, 47 if ok else 0,
                                        start=(k % self.beams == 0)))
        self.send(b"".join(nodes))

    def _on_unplug(self) -> None:
        self.scanning = False
        self._cmd.clear()


class EmulatedRobot:
    """A Pico emulator and an RPLidar emulator that sees the Pico's robot: ``with EmulatedRobot()
    as robot: SerialSource(robot.serial_path, robot.lidar_path)``.

    Args:
        world: a simulator world (name or path, `mbot_lab.sim.worlds.load_world`): the lidar sees
            its walls and the robot starts at its start pose. Default: `box_world()` at the origin.
        walls: explicit (M, 4) wall segments instead.
        pico_options: passed to `PicoEmulator` (dynamics, garble, watchdog, ...).
    """

    def __init__(self, robot: RobotConfig | None = None, *, legacy: bool = False,
                 lidar: bool = True, world: str | None = None, walls: np.ndarray | None = None,
                 **pico_options) -> None:
        self.robot = robot or RobotConfig()
        self.world = None
        if world is not None:
            from mbot_lab.sim.worlds import load_world

            self.world = load_world(world)
            walls = world_walls(self.world) if walls is None else walls
            pico_options.setdefault("pose", self.world.start)
        self.pico = PicoEmulator(self.robot, legacy=legacy, **pico_options)
        self.lidar = (RplidarEmulator(lambda: self.pico.true_pose, walls=walls,
                                      rate_hz=self.robot.lidar.rate_hz,
                                      beams=self.robot.lidar.beams,
                                      max_range=self.robot.lidar.max_range) if lidar else None)

    @property
    def serial_path(self) -> str:
        return self.pico.path

    @property
    def lidar_path(self) -> str | None:
        return self.lidar.path if self.lidar is not None else None

    def start(self) -> "EmulatedRobot":
        self.pico.start()
        if self.lidar is not None:
            self.lidar.start()
        return self

    def stop(self) -> None:
        if self.lidar is not None:
            self.lidar.stop()
        self.pico.stop()

    def __enter__(self) -> "EmulatedRobot":
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()
