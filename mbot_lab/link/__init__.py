"""The real robot's links: the Pi ↔ Pico serial protocol and the RPLidar A1.

* `frames` — the rosserial-style framing of the MBot firmware and an incremental decoder that
  resynchronises on anything the wire can do to it.
* `topics` — the topic ids and packed little-endian struct layouts of the MBot Classic firmware
  (`CLASSIC`, default) and of the older Pico firmware (`LEGACY`), and their stack messages.
* `ports` — ``auto`` discovery and opening, with one clear sentence for each failure.
* `pico` — `PicoLink`, the host side: TIMESYNC, commands, decoded messages, reconnects.
* `rplidar` — `RplidarDriver`, the lidar's standard scan, one `LidarScan` per revolution.
* `emulator` — the Pico firmware and the RPLidar played on pseudo-terminals, for tests and for
  ``mbot-lab serial emulate``.

`mbot_lab.sources.serial.SerialSource` puts them together as a source of the stack.
"""
