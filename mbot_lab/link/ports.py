"""Opening the robot's serial ports, with one clear sentence for every way it can fail.

`--serial auto` looks for the udev name the MBot image creates (``/dev/mbot_lcm``), then for the
Pico among the USB CDC devices (``/dev/ttyACM*``, Raspberry Pi vendor id 0x2E8A preferred; the MBot
firmware's data interface is the second CDC interface of the Pico). `--lidar auto` looks for
``/dev/rplidar``, then a CP210x USB-UART (the RPLidar A1's adapter), then ``/dev/ttyUSB*``.
Anything else is a path (a device, a pty, a symlink) or a pyserial URL such as ``loop://``.
"""

from __future__ import annotations

import errno
import glob
import os
from typing import Callable, Iterable

import serial
from serial.tools import list_ports

from mbot_lab.errors import MbotLabError

PICO_UDEV_NAME = "/dev/mbot_lcm"
LIDAR_UDEV_NAME = "/dev/rplidar"
PICO_VID = 0x2E8A      # Raspberry Pi (the Pico's USB vendor id)
CP210X_VID = 0x10C4    # Silicon Labs CP210x, the RPLidar A1 USB adapter


class SerialPortError(MbotLabError):
    """A serial port that cannot be used."""


class PortNotFound(SerialPortError):
    """No such device, or auto-discovery found none."""


class PortBusy(SerialPortError):
    """Another program holds the port."""


class PortPermission(SerialPortError):
    """The user may not open the port (not in the `dialout` group)."""


class LinkLost(SerialPortError):
    """The device went away (cable pulled) and did not come back."""


class Reconnect:
    """When to try again to open a port that went away, and when to give up — the one policy of
    the Pico link and the lidar driver.

    Args:
        interval: [s] between attempts.
        timeout: [s] after which the loss is final (None: retry for ever).
    """

    def __init__(self, interval: float, timeout: float | None):
        self.interval = interval
        self.timeout = timeout
        self.lost_at: float | None = None
        """monotonic time the port went away, None while it is open."""
        self._next_attempt = 0.0

    def lost(self, now: float) -> None:
        self.lost_at = now
        self._next_attempt = now + self.interval

    def recovered(self) -> None:
        self.lost_at = None

    def due(self, now: float) -> bool:
        """True, and the next attempt scheduled, when a lost port should be tried again now."""
        if self.lost_at is None or now < self._next_attempt:
            return False
        self._next_attempt = now + self.interval
        return True

    def expired(self, now: float) -> float | None:
        """Seconds since the loss once the timeout has passed (the loss is then forgotten)."""
        if self.timeout is None or self.lost_at is None or now - self.lost_at <= self.timeout:
            return None
        lost, self.lost_at = self.lost_at, None
        return now - lost


def find_pico_port(*, udev_name: str = PICO_UDEV_NAME,
                   comports: Callable[[], Iterable] = list_ports.comports,
                   exists: Callable[[str], bool] = os.path.exists) -> str:
    """The Pico's serial device, or PortNotFound."""
    if exists(udev_name):
        return udev_name
    ports = [p for p in comports() if "ttyACM" in (p.device or "")]
    picos = sorted((p for p in ports if p.vid == PICO_VID), key=lambda p: p.device)
    if len(picos) >= 2:
        return picos[1].device  # interface 0 prints debug text, interface 1 carries the frames
    if picos:
        return picos[0].device
    if ports:
        return sorted(p.device for p in ports)[0]
    raise PortNotFound(f"no MBot Pico found: {udev_name} does not exist and no USB serial device "
                       "(/dev/ttyACM*) is connected; check the Pico's USB cable or pass "
                       "--serial PATH")


def find_lidar_port(*, udev_name: str = LIDAR_UDEV_NAME,
                    comports: Callable[[], Iterable] = list_ports.comports,
                    exists: Callable[[str], bool] = os.path.exists) -> str:
    """The RPLidar's serial device, or PortNotFound."""
    if exists(udev_name):
        return udev_name
    ports = list(comports())
    for p in sorted(ports, key=lambda p: p.device):
        if p.vid == CP210X_VID:
            return p.device
    usb = sorted(p.device for p in ports if "ttyUSB" in (p.device or ""))
    if usb:
        return usb[0]
    raise PortNotFound(f"no RPLidar found: {udev_name} does not exist and no USB serial adapter "
                       "(/dev/ttyUSB*) is connected; check the lidar's USB cable or pass "
                       "--lidar PATH")


def open_port(path: str, *, baudrate: int = 115200, what: str = "serial device",
              opener: Callable[..., serial.SerialBase] = serial.serial_for_url) -> serial.SerialBase:
    """Open `path` (device, pty, symlink or pyserial URL) non-blocking and exclusively.

    Every failure a user can cause is a `SerialPortError` with one sentence.
    """
    is_url = "://" in path
    if not is_url and not os.path.exists(path):
        hint = ""
        similar = sorted(glob.glob("/dev/ttyACM*") + glob.glob("/dev/ttyUSB*"))
        if similar:
            hint = f" (present: {', '.join(similar)})"
        raise PortNotFound(f"{what} {path} does not exist; is it plugged in?{hint}")
    try:
        kwargs = {} if is_url else {"exclusive": True}
        return opener(path, baudrate=baudrate, timeout=0, write_timeout=1.0, **kwargs)
    except serial.SerialException as exc:
        raise classify(exc, path, what) from None
    except OSError as exc:
        raise classify(exc, path, what) from None


def classify(exc: BaseException, path: str, what: str) -> SerialPortError:
    """Turn an OSError/SerialException from opening `path` into one clear sentence."""
    code = getattr(exc, "errno", None)
    text = str(exc)
    if code in (errno.EACCES, errno.EPERM) or "Permission denied" in text:
        return PortPermission(
            f"permission denied opening {what} {path}: add yourself to the 'dialout' group "
            "(sudo usermod -aG dialout $USER) and log in again")
    if code in (errno.EBUSY, errno.EAGAIN, errno.EWOULDBLOCK) or "exclusively lock" in text:
        return PortBusy(f"{what} {path} is busy: another program holds it (is a second "
                        "mbot-lab, the mbot_lcm_serial service or a serial terminal running?)")
    if code in (errno.ENOENT, errno.ENODEV, errno.ENXIO) or "No such file" in text:
        return PortNotFound(f"{what} {path} does not exist; is it plugged in?")
    if code == errno.EIO:
        return LinkLost(f"{what} {path} stopped answering (input/output error); was the cable "
                        "pulled?")
    return SerialPortError(f"cannot open {what} {path}: {text}")
